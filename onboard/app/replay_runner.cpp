#include <cstdio>
#include <cstring>
#include <memory>
#include <stdexcept>

#include "io/log_reader.hpp"
#include "io/log_writer.hpp"
#include "io/onboard_process.hpp"
#include "io/status_report.hpp"
#include "runners.hpp"

namespace r2d {

namespace {

struct ReplayResult {
  long long events = 0, ignored = 0;
};

// Feeds every event of `in` through the process, writing status reports on
// the log's own clock. Returns what was read.
ReplayResult replay_events(LogReader& in, OnboardProcess& proc, LogWriter& out,
                           const Channels& channels, status_t* final_status) {
  const std::string& status_channel = channels.status;
  ReplayResult res;
  ReplayClock clock;
  int64_t now = 0;
  LogEvent ev;
  while (in.next(&ev)) {
    now = clock.advance(proc, ev.timestamp);
    if (proc.status_due(now)) {
      const EncodedMessage m = proc.encode_status(now, false);
      out.write_raw(status_channel, now, m.data, m.size);
    }
    if (proc.map_due(now)) {
      const EncodedMessage m = proc.encode_map(now);
      out.write_raw(channels.elevation, now, m.data, m.size);
    }
    if (proc.traversability_due(now)) {
      const EncodedMessage m = proc.encode_traversability(now);
      out.write_raw(channels.traversability, now, m.data, m.size);
    }
    if (!proc.handle(ev.channel, ev.data, ev.size, now)) ++res.ignored;
    if (proc.reply_pending()) {
      const EncodedMessage m = proc.take_reply();
      out.write_raw(channels.reply, now, m.data, m.size);
    }
    ++res.events;
  }
  const EncodedMessage m = proc.encode_status(now, true);
  out.write_raw(status_channel, now, m.data, m.size);
  final_status->decode(m.data, 0, static_cast<int>(m.size));
  return res;
}

}  // namespace

int run_replay(const Config& cfg, const ReplayOptions& opt) {
  std::unique_ptr<LogReader> reader;
  try {
    // A log written by r2d or lcm-logger never holds an event larger than
    // the largest image (a colour frame); a bigger record is corruption.
    reader = std::make_unique<LogReader>(opt.input_log,
                                         static_cast<size_t>(cfg.max_image_bytes()) + 4096);
  } catch (const std::runtime_error& e) {
    std::fprintf(stderr, "r2d-onboard: cannot read log %s\n", e.what());
    return 2;
  }
  LogReader& in = *reader;
  OnboardProcess proc(cfg, status_t::MODE_REPLAY, opt.quiet ? nullptr : stderr, opt.model);
  if (!within_memory_budget(proc, cfg)) return 2;
  if (proc.experience() != nullptr && !opt.quiet)
    std::fprintf(stderr, "r2d-onboard: experience: %zu bytes held (of the preallocated)\n",
                 proc.experience()->bytes());
  std::string note;
  if (proc.experience() != nullptr) proc.experience()->restore(&note);
  if (!note.empty() && !opt.quiet)
    std::fprintf(stderr, "r2d-onboard: experience: %s\n", note.c_str());
  status_t final_status;
  ReplayResult res;
  try {
    LogWriter out(opt.output_log, opt.force);
    res = replay_events(in, proc, out, cfg.channels, &final_status);
    out.commit();
  } catch (const std::runtime_error& e) {
    std::fprintf(stderr, "r2d-onboard: %s\n", e.what());
    return 2;
  }
  std::string err;
  if (proc.experience() != nullptr && !proc.experience()->save(&err) && !err.empty()) {
    std::fprintf(stderr, "r2d-onboard: experience not saved: %s\n", err.c_str());
    return 2;
  }

  if (!opt.quiet) {
    std::printf("r2d-onboard replay: %lld events from %s (%lld on other channels) -> %s\n",
                res.events, opt.input_log.c_str(), res.ignored, opt.output_log.c_str());
    print_status_table(final_status, stdout);
  }
  // Say where a corrupt or truncated record stopped the replay rather than
  // pretend the whole log was replayed.
  if (in.ended_early()) {
    std::fprintf(stderr, "r2d-onboard: input log ended early after %lld events: %s\n", res.events,
                 in.error().c_str());
    return 3;
  }
  if (in.skipped_bytes() > 0) {
    std::fprintf(stderr,
                 "r2d-onboard: input log damaged: %lld bytes between records were skipped (a "
                 "record lost its sync word)\n",
                 static_cast<long long>(in.skipped_bytes()));
    return 3;
  }
  return 0;
}

}  // namespace r2d
