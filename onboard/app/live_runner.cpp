#include <lcm/lcm.h>
#include <poll.h>

#include <chrono>
#include <csignal>
#include <cstdio>

#include "io/onboard_process.hpp"
#include "io/status_report.hpp"
#include "runners.hpp"

namespace r2d {

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

int64_t wall_utime() {
  using namespace std::chrono;
  return duration_cast<microseconds>(system_clock::now().time_since_epoch()).count();
}

struct Ctx {
  lcm_t* lcm;
  OnboardProcess* proc;
  const Config* cfg;
};

void on_message(const lcm_recv_buf_t* rbuf, const char* channel, void* user) {
  auto* c = static_cast<Ctx*>(user);
  c->proc->handle(channel, rbuf->data, rbuf->data_size, wall_utime());
  if (c->proc->reply_pending()) {
    const EncodedMessage m = c->proc->take_reply();
    lcm_publish(c->lcm, c->cfg->channels.reply.c_str(), m.data, static_cast<unsigned>(m.size));
  }
}

// A subscription's queue in liblcm holds 30 messages by default, past which
// it drops what arrives: at 500 Hz that is 60 ms of poses behind a busy
// handler. The small streams get room for seconds of input (bounded; a
// message of theirs is ~100 bytes); frames keep the default, since an old
// frame queued behind newer ones is worth little.
constexpr int kSmallMessageQueue = 2000;

// With frames on their own provider: waits up to timeout_ms for either,
// handles every small message that has arrived (bounded), then one frame,
// so that a backlog of frames never holds up a pose.
void handle_split(lcm_t* small, lcm_t* frames, int timeout_ms) {
  pollfd fds[2] = {{lcm_get_fileno(small), POLLIN, 0}, {lcm_get_fileno(frames), POLLIN, 0}};
  if (::poll(fds, 2, timeout_ms) <= 0) return;
  if ((fds[0].revents & POLLIN) != 0) {
    for (int k = 0; k < kSmallMessageQueue && lcm_handle_timeout(small, 0) > 0; ++k) {
    }
  }
  if ((fds[1].revents & POLLIN) != 0) lcm_handle_timeout(frames, 0);
}

void publish_status(lcm_t* lcm, OnboardProcess& proc, const std::string& channel, bool final) {
  const EncodedMessage m = proc.encode_status(wall_utime(), final);
  if (lcm_publish(lcm, channel.c_str(), m.data, static_cast<unsigned>(m.size)) != 0) {
    std::fprintf(stderr, "r2d-onboard: publishing status on %s failed\n", channel.c_str());
  }
}

}  // namespace

int run_live(const Config& cfg, const LiveOptions& opt) {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  lcm_t* lcm = lcm_create(opt.lcm_url.c_str());
  if (lcm == nullptr) {
    std::fprintf(stderr, "r2d-onboard: cannot open LCM URL '%s'\n", opt.lcm_url.c_str());
    return 2;
  }
  const bool split = !opt.image_lcm_url.empty() && opt.image_lcm_url != opt.lcm_url;
  lcm_t* frames = split ? lcm_create(opt.image_lcm_url.c_str()) : lcm;
  if (frames == nullptr) {
    std::fprintf(stderr, "r2d-onboard: cannot open the frames' LCM URL '%s'\n",
                 opt.image_lcm_url.c_str());
    lcm_destroy(lcm);
    return 2;
  }
  auto close_lcm = [&] {
    if (split) lcm_destroy(frames);
    lcm_destroy(lcm);
  };
  OnboardProcess proc(cfg, status_t::MODE_LIVE, stderr, opt.model);
  if (!within_memory_budget(proc, cfg)) {
    close_lcm();
    return 2;
  }
  if (proc.experience() != nullptr && !opt.quiet)
    std::fprintf(stderr, "r2d-onboard: experience: %zu bytes held (of the preallocated)\n",
                 proc.experience()->bytes());
  std::string note;
  if (proc.experience() != nullptr) proc.experience()->restore(&note);
  if (!note.empty()) std::fprintf(stderr, "r2d-onboard: experience: %s\n", note.c_str());
  Ctx ctx{lcm, &proc, &cfg};
  for (const std::string* ch : {&cfg.channels.pose, &cfg.channels.chassis, &cfg.channels.query}) {
    lcm_subscription_set_queue_capacity(lcm_subscribe(lcm, ch->c_str(), on_message, &ctx),
                                        kSmallMessageQueue);
  }
  lcm_subscribe(frames, cfg.channels.depth.c_str(), on_message, &ctx);
  if (!cfg.channels.color.empty())
    lcm_subscribe(frames, cfg.channels.color.c_str(), on_message, &ctx);
  if (!opt.quiet) {
    std::fprintf(stderr,
                 "r2d-onboard: live on %s, inputs %s %s %s, frames %s%s%s on %s, status on %s, %zu "
                 "bytes preallocated (budget %d MB)\n",
                 opt.lcm_url.c_str(), cfg.channels.pose.c_str(), cfg.channels.chassis.c_str(),
                 cfg.channels.query.c_str(), cfg.channels.depth.c_str(),
                 cfg.channels.color.empty() ? "" : " ", cfg.channels.color.c_str(),
                 split ? opt.image_lcm_url.c_str() : "the same URL", cfg.channels.status.c_str(),
                 proc.preallocated_bytes(), cfg.onboard.memory_budget_mb);
  }

  proc.start(wall_utime());
  while (!g_stop) {
    const int64_t now = wall_utime();
    if (proc.status_due(now)) publish_status(lcm, proc, cfg.channels.status, false);
    if (proc.map_due(now)) {
      const EncodedMessage m = proc.encode_map(now);
      lcm_publish(lcm, cfg.channels.elevation.c_str(), m.data, static_cast<unsigned>(m.size));
    }
    // The region is refreshed on a worker thread; inputs keep flowing.
    if (proc.traversability_due(now)) proc.start_traversability(now);
    EncodedMessage tm;
    if (proc.traversability_ready(now, &tm) && tm.size > 0) {
      lcm_publish(lcm, cfg.channels.traversability.c_str(), tm.data,
                  static_cast<unsigned>(tm.size));
    }
    // Short timeout: status stays on time and a signal is noticed promptly.
    if (split) {
      handle_split(lcm, frames, 50);
    } else {
      lcm_handle_timeout(lcm, 50);
    }
  }
  // Drain what has already arrived, so the final report counts it; bounded,
  // because under a flood more keeps arriving and the report must still come.
  const int64_t drain_end = wall_utime() + 200'000;
  for (bool more = true; more && wall_utime() < drain_end;) {
    more = lcm_handle_timeout(lcm, 0) > 0;
    if (split) more = lcm_handle_timeout(frames, 0) > 0 || more;
  }
  publish_status(lcm, proc, cfg.channels.status, true);
  close_lcm();
  std::string err;
  const bool saved = proc.experience() != nullptr && proc.experience()->save(&err);
  if (!err.empty()) std::fprintf(stderr, "r2d-onboard: experience not saved: %s\n", err.c_str());
  if (!opt.quiet)
    std::fprintf(stderr, "r2d-onboard: stopped by signal%s\n", saved ? "; experience saved" : "");
  return err.empty() ? 0 : 2;
}

}  // namespace r2d
