#include "status_log.hpp"

#include <lcm/eventlog.h>

namespace r2d::test {

std::vector<status_t> read_status_log(const std::string& path, const std::string& channel,
                                      int* undecodable) {
  std::vector<status_t> out;
  int bad = 0;
  lcm_eventlog_t* log = lcm_eventlog_create(path.c_str(), "r");
  if (log == nullptr) return out;
  while (lcm_eventlog_event_t* ev = lcm_eventlog_read_next_event(log)) {
    if (channel == ev->channel) {
      status_t s;
      if (s.decode(ev->data, 0, ev->datalen) == ev->datalen) {
        out.push_back(s);
      } else {
        ++bad;
      }
    }
    lcm_eventlog_free_event(ev);
  }
  lcm_eventlog_destroy(log);
  if (undecodable) *undecodable = bad;
  return out;
}

}  // namespace r2d::test
