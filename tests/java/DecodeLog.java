// Decodes every event of an LCM log with the r2d Java classes, taking each
// event's channel name as its type name (r2d.<channel>). Exits 0 only if
// every event decoded; prints one line per type. Used by test_java_types.
import java.util.Map;
import java.util.TreeMap;

public class DecodeLog {
  public static void main(String[] args) throws Exception {
    lcm.logging.Log log = new lcm.logging.Log(args[0], "r");
    Map<String, Integer> counts = new TreeMap<>();
    int failures = 0;
    while (true) {
      lcm.logging.Log.Event ev;
      try {
        ev = log.readNext();
      } catch (java.io.EOFException e) {
        break;
      }
      try {
        Class<?> c = Class.forName("r2d." + ev.channel);
        c.getConstructor(byte[].class).newInstance((Object) ev.data);
        counts.merge(ev.channel, 1, Integer::sum);
      } catch (Exception e) {
        System.out.println("FAILED " + ev.channel + ": " + e);
        failures++;
      }
    }
    for (Map.Entry<String, Integer> e : counts.entrySet()) {
      System.out.println("decoded " + e.getKey() + " " + e.getValue());
    }
    System.exit(failures == 0 ? 0 : 1);
  }
}
