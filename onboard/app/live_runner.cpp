#include <lcm/lcm.h>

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

void on_message(const lcm_recv_buf_t* rbuf, const char* channel, void* user) {
  static_cast<OnboardProcess*>(user)->handle(channel, rbuf->data, rbuf->data_size);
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
  OnboardProcess proc(cfg, status_t::MODE_LIVE, stderr);
  for (const std::string* ch : {&cfg.channels.depth, &cfg.channels.pose, &cfg.channels.chassis}) {
    lcm_subscribe(lcm, ch->c_str(), on_message, &proc);
  }
  if (!opt.quiet) {
    std::fprintf(
        stderr, "r2d-onboard: live on %s, inputs %s %s %s, status on %s, %zu bytes preallocated\n",
        opt.lcm_url.c_str(), cfg.channels.depth.c_str(), cfg.channels.pose.c_str(),
        cfg.channels.chassis.c_str(), cfg.channels.status.c_str(), proc.preallocated_bytes());
  }

  proc.start(wall_utime());
  while (!g_stop) {
    const int64_t now = wall_utime();
    if (proc.status_due(now)) publish_status(lcm, proc, cfg.channels.status, false);
    if (proc.map_due(now)) {
      const EncodedMessage m = proc.encode_map(now);
      lcm_publish(lcm, cfg.channels.elevation.c_str(), m.data, static_cast<unsigned>(m.size));
    }
    // Short timeout: status stays on time and a signal is noticed promptly.
    lcm_handle_timeout(lcm, 50);
  }
  // Drain what has already arrived, so the final report counts it.
  while (lcm_handle_timeout(lcm, 0) > 0) {
  }
  publish_status(lcm, proc, cfg.channels.status, true);
  lcm_destroy(lcm);
  if (!opt.quiet) std::fprintf(stderr, "r2d-onboard: stopped by signal\n");
  return 0;
}

}  // namespace r2d
