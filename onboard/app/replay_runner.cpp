#include <lcm/eventlog.h>
#include <sys/stat.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "io/log_writer.hpp"
#include "io/onboard_process.hpp"
#include "io/status_report.hpp"
#include "runners.hpp"

namespace r2d {

namespace {

long long file_size(const std::string& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0 ? static_cast<long long>(st.st_size) : -1;
}

struct ReplayResult {
  long long events = 0, ignored = 0;
  long long read_to = 0;  // byte offset where the reader stopped
};

// Feeds every event of `in` through the process, writing status reports on
// the log's own clock. Returns what was read.
ReplayResult replay_events(lcm_eventlog_t* in, OnboardProcess& proc, LogWriter& out,
                           const Channels& channels, status_t* final_status) {
  const std::string& status_channel = channels.status;
  ReplayResult res;
  int64_t now = 0;
  bool started = false;
  while (lcm_eventlog_event_t* ev = lcm_eventlog_read_next_event(in)) {
    if (!started) {
      proc.start(ev->timestamp);
      started = true;
    }
    now = ev->timestamp > now ? ev->timestamp : now;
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
    if (!proc.handle(ev->channel, ev->data, static_cast<size_t>(ev->datalen), now)) ++res.ignored;
    if (proc.reply_pending()) {
      const EncodedMessage m = proc.take_reply();
      out.write_raw(channels.reply, now, m.data, m.size);
    }
    ++res.events;
    lcm_eventlog_free_event(ev);
  }
  res.read_to = std::ftell(in->f);
  const EncodedMessage m = proc.encode_status(now, true);
  out.write_raw(status_channel, now, m.data, m.size);
  final_status->decode(m.data, 0, static_cast<int>(m.size));
  return res;
}

}  // namespace

int run_replay(const Config& cfg, const ReplayOptions& opt) {
  lcm_eventlog_t* in = lcm_eventlog_create(opt.input_log.c_str(), "r");
  if (in == nullptr) {
    std::fprintf(stderr, "r2d-onboard: cannot read log %s: %s\n", opt.input_log.c_str(),
                 std::strerror(errno));
    return 2;
  }
  OnboardProcess proc(cfg, status_t::MODE_REPLAY, opt.quiet ? nullptr : stderr, opt.model);
  if (!within_memory_budget(proc, cfg)) {
    lcm_eventlog_destroy(in);
    return 2;
  }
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
    lcm_eventlog_destroy(in);
    return 2;
  }
  lcm_eventlog_destroy(in);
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
  // The LCM reader stops quietly at a corrupt record; say so rather than
  // pretend the whole log was replayed.
  const long long size = file_size(opt.input_log);
  if (res.read_to >= 0 && size >= 0 && res.read_to < size) {
    std::fprintf(stderr,
                 "r2d-onboard: input log ended early: stopped at byte %lld of %lld after %lld "
                 "events (corrupt or truncated record)\n",
                 res.read_to, size, res.events);
    return 3;
  }
  return 0;
}

}  // namespace r2d
