// planner_stub: what a planner does with r2d, in one file. It reads the
// channel names from r2d's configuration, waits for a traversability map,
// asks r2d-onboard about three poses (the map's centre at two headings, and
// one far outside the map) and prints the answer.
//
//   planner_stub [--config /etc/r2d/r2d.yaml] [--lcm-url URL] [--timeout S]
//
// Exit: 0 answered (status OK), 1 usage or configuration, 2 no map or no
// reply within the timeout, 3 r2d refused the query.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <lcm/lcm-cpp.hpp>
#include <string>

#include "core/config.hpp"  // r2d::core: the configuration r2d-onboard runs with
#include "r2d/pose_query_t.hpp"
#include "r2d/pose_reply_t.hpp"
#include "r2d/traversability_map_t.hpp"

namespace {

struct Planner {
  bool have_map = false;
  r2d::traversability_map_t map;
  bool have_reply = false;
  r2d::pose_reply_t reply;
  int64_t request_id = 0;

  void on_map(const lcm::ReceiveBuffer*, const std::string&, const r2d::traversability_map_t* m) {
    if (m->nvalues > 0) {
      map = *m;
      have_map = true;
    }
  }
  void on_reply(const lcm::ReceiveBuffer*, const std::string&, const r2d::pose_reply_t* r) {
    if (r->request_id == request_id) {
      reply = *r;
      have_reply = true;
    }
  }
};

// Waits until done() or the deadline; false on timeout.
template <class Done>
bool wait_for(lcm::LCM& lcm, std::chrono::steady_clock::time_point deadline, Done done) {
  while (!done()) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    lcm.handleTimeout(100);
  }
  return true;
}

const char* pose_status_name(int8_t s) {
  switch (s) {
    case r2d::pose_reply_t::POSE_OK: return "ok";
    case r2d::pose_reply_t::POSE_UNKNOWN: return "unknown";
    case r2d::pose_reply_t::POSE_STALE: return "stale";
    case r2d::pose_reply_t::POSE_RIGID_ONLY: return "rigid-only";
  }
  return "?";
}

double deg(double rad) { return rad * 180.0 / M_PI; }

}  // namespace

int main(int argc, char** argv) {
  std::string config_path = "/etc/r2d/r2d.yaml", url;
  double timeout_s = 30.0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--config" && has_value) {
      config_path = argv[++i];
    } else if (a == "--lcm-url" && has_value) {
      url = argv[++i];
    } else if (a == "--timeout" && has_value) {
      timeout_s = std::atof(argv[++i]);
    } else {
      std::fprintf(stderr, "usage: planner_stub [--config FILE] [--lcm-url URL] [--timeout S]\n");
      return 1;
    }
  }

  r2d::Config cfg;
  try {
    cfg = r2d::load_config(config_path);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "planner_stub: %s\n", e.what());
    return 1;
  }
  if (url.empty()) url = cfg.onboard.lcm_url;

  lcm::LCM lcm(url);
  if (!lcm.good()) {
    std::fprintf(stderr, "planner_stub: cannot open LCM at %s\n", url.c_str());
    return 1;
  }
  Planner planner;
  lcm.subscribe(cfg.channels.traversability, &Planner::on_map, &planner);
  lcm.subscribe(cfg.channels.reply, &Planner::on_reply, &planner);

  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<int64_t>(timeout_s * 1e3));
  std::printf("planner_stub: waiting for a traversability map on %s\n",
              cfg.channels.traversability.c_str());
  if (!wait_for(lcm, deadline, [&] { return planner.have_map; })) {
    std::fprintf(stderr, "planner_stub: no traversability map within %.0f s\n", timeout_s);
    return 2;
  }
  const r2d::traversability_map_t& m = planner.map;
  int known = 0;
  for (int16_t q : m.roll) known += q != -32768;
  const char* color = m.color == r2d::traversability_map_t::COLOR_USED ? "colour used"
                      : m.color == r2d::traversability_map_t::COLOR_MAPPED
                          ? "colour mapped, not used"
                      : m.color == r2d::traversability_map_t::COLOR_NONE ? "no colour"
                                                                         : "colour unknown";
  std::printf(
      "map: %d x %d nodes x %d headings at %.3f m, %s, model '%s', %.0f%% known, %s (%.0f%% of "
      "known nodes)\n",
      m.rows, m.cols, m.nheadings, m.resolution,
      m.source == r2d::traversability_map_t::SOURCE_R2D ? "R2D-TTE" : "rigid only",
      m.model_id.c_str(), 100.0 * known / m.nvalues, color, 100.0 * m.color_share);

  // The map's centre facing +x and +y, and a pose 1 km away.
  const double cx = m.origin_x + 0.5 * (m.cols - 1) * m.resolution;
  const double cy = m.origin_y + 0.5 * (m.rows - 1) * m.resolution;
  r2d::pose_query_t query;
  query.utime = m.utime;
  query.request_id = planner.request_id = 1 + (m.utime & 0xffff);
  query.poses = {{cx, cy, 0.0}, {cx, cy, M_PI / 2}, {cx + 1000.0, cy, 0.0}};
  query.nposes = static_cast<int32_t>(query.poses.size());
  lcm.publish(cfg.channels.query, &query);
  if (!wait_for(lcm, deadline, [&] { return planner.have_reply; })) {
    std::fprintf(stderr, "planner_stub: no reply on %s within %.0f s\n", cfg.channels.reply.c_str(),
                 timeout_s);
    return 2;
  }
  const r2d::pose_reply_t& r = planner.reply;
  if (r.status != r2d::pose_reply_t::STATUS_OK) {
    std::fprintf(stderr, "planner_stub: query refused (status %d): %s\n", r.status,
                 r.reason.c_str());
    return 3;
  }
  std::printf("reply %lld (map %lld, %.2f s old; bounds at %.0f %%, %s):\n",
              static_cast<long long>(r.request_id), static_cast<long long>(r.map_utime), r.map_age,
              100.0 * r.bound_confidence,
              r.bounds == r2d::pose_reply_t::BOUNDS_CALIBRATED ? "calibrated"
              : r.bounds == r2d::pose_reply_t::BOUNDS_ANGLES   ? "the margin's uncalibrated"
                                                               : "uncalibrated");
  std::printf("  %8s %8s %7s  %-10s  %-17s %-17s %-17s %-17s %-9s %s\n", "x [m]", "y [m]", "hdg",
              "status", "roll [deg]", "pitch [deg]", "rigid roll", "rigid pitch", "P(deform)",
              "tip-over margin [deg], its lower bound");
  for (int i = 0; i < r.nposes; ++i) {
    const auto& d = r.deform[i];
    const auto& g = r.rigid[i];
    std::printf(
        "  %8.2f %8.2f %7.1f  %-10s  %6.2f +- %-7.2f %6.2f +- %-7.2f %6.2f +- %-7.2f %6.2f +- "
        "%-7.2f %-9.2f %6.2f +- %.2f, >= %.2f\n",
        r.poses[i].x, r.poses[i].y, deg(r.poses[i].heading), pose_status_name(r.pose_status[i]),
        deg(d.roll), deg(d.roll_std), deg(d.pitch), deg(d.pitch_std), deg(g.roll), deg(g.roll_std),
        deg(g.pitch), deg(g.pitch_std), r.p_deform[i], deg(r.tip_margin[i]),
        deg(r.tip_margin_std[i]), deg(r.tip_margin_lower[i]));
  }
  return 0;
}
