// planner_stub: what a planner does with r2d. It reads the channel names
// from r2d's configuration, waits for a traversability map, asks
// r2d-onboard about three poses (the map's centre at two headings, and one
// far outside the map) and prints the answer; then, with --maps N, it plans
// a path over the hazard layer (hazard_planner.hpp) from the rover's latest
// pose to a goal --goal-ahead metres ahead of where it first stood, again
// on each of N maps as they arrive, checks each path pose by pose with
// r2d's exact-at-pose verdicts, and - when the simulator's truth is on the
// bus - reports the worst static tip-over margin the rover actually had.
//
//   planner_stub [--config /etc/r2d/r2d.yaml] [--lcm-url URL] [--timeout S]
//                [--maps N] [--goal-ahead M] [--idle S] [--follow] [--plans-out FILE]
//
// --idle S: after the first plan, stop when no new map came for S seconds
// (a replay ended) instead of waiting out the timeout. --follow: the goal
// moves with the rover, --goal-ahead metres ahead of its latest pose at
// each plan (a look-ahead along a traverse) instead of staying put.
// --plans-out FILE: every path found, pose by pose, as CSV (written
// atomically at the end, never over an existing file): what r2d-train report
// --plans draws over the hazard layer.
//
// Exit: 0 answered (status OK), 1 usage or configuration, 2 no map or no
// reply within the timeout, 3 r2d refused the query.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <string>

#include "core/config.hpp"  // r2d::core: the configuration r2d-onboard runs with
#include "core/file_output.hpp"
#include "core/kinematics/tip_over.hpp"
#include "core/verdict.hpp"  // the limits' names, by LIMIT_*
#include "hazard_planner.hpp"
#include "r2d/pose_query_t.hpp"
#include "r2d/pose_reply_t.hpp"
#include "r2d/pose_t.hpp"
#include "r2d/sim_truth_t.hpp"
#include "r2d/traversability_map_t.hpp"

namespace {

struct Planner {
  bool have_map = false;
  long long maps = 0;  // received with a utime of their own
  r2d::traversability_map_t map;
  bool have_pose = false;
  r2d::pose_t pose;
  // The simulator's truth, when it is on the bus: the worst static tip-over
  // margin of the configuration the rover really had.
  const r2d::RoverGeometry* rover = nullptr;
  long long truths = 0;
  double worst_truth_margin = INFINITY;
  bool have_reply = false;
  r2d::pose_reply_t reply;
  int64_t request_id = 0;

  void on_map(const lcm::ReceiveBuffer*, const std::string&, const r2d::traversability_map_t* m) {
    // r2d-onboard publishes its latest map at its refresh rate even when
    // nothing new came in (the map's age says so): a new map is a new utime.
    if (m->nvalues > 0 && (!have_map || m->utime != map.utime)) {
      map = *m;
      have_map = true;
      ++maps;
    }
  }
  void on_pose(const lcm::ReceiveBuffer*, const std::string&, const r2d::pose_t* p) {
    pose = *p;
    have_pose = true;
  }
  void on_truth(const lcm::ReceiveBuffer*, const std::string&, const r2d::sim_truth_t* t) {
    if (rover == nullptr) return;
    const r2d::TipOverEstimate e =
        r2d::tip_over_estimate(*rover, {t->roll, t->pitch, t->bogie_left, t->bogie_right},
                               {0, 0, 0, 0}, 0.5 * t->rocker_diff);
    worst_truth_margin = std::min(worst_truth_margin, e.margin.angle);
    ++truths;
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

double yaw_of(const r2d::pose_t& p) {
  const double w = p.orientation[0], x = p.orientation[1], y = p.orientation[2],
               z = p.orientation[3];
  return std::atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z));
}

const char* limit_name(int8_t l) {
  return l >= 0 && l < r2d::kLimits ? r2d::kLimitNames[l] : "none";
}

}  // namespace

int main(int argc, char** argv) {
  std::string config_path = "/etc/r2d/r2d.yaml", url, plans_out;
  double timeout_s = 30.0, goal_ahead = 4.0, idle_s = -1;
  long long plans = 0;
  bool follow = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--config" && has_value) {
      config_path = argv[++i];
    } else if (a == "--lcm-url" && has_value) {
      url = argv[++i];
    } else if (a == "--timeout" && has_value) {
      timeout_s = std::atof(argv[++i]);
    } else if (a == "--maps" && has_value) {
      plans = std::atoll(argv[++i]);
    } else if (a == "--goal-ahead" && has_value) {
      goal_ahead = std::atof(argv[++i]);
    } else if (a == "--follow") {
      follow = true;
    } else if (a == "--idle" && has_value) {
      idle_s = std::atof(argv[++i]);
    } else if (a == "--plans-out" && has_value) {
      plans_out = argv[++i];
    } else {
      std::fprintf(stderr,
                   "usage: planner_stub [--config FILE] [--lcm-url URL] [--timeout S] [--maps N] "
                   "[--goal-ahead M] [--idle S] [--follow] [--plans-out FILE]\n");
      return 1;
    }
  }

  if (!plans_out.empty() && std::ifstream(plans_out).good()) {
    std::fprintf(stderr, "planner_stub: %s exists: not replaced\n", plans_out.c_str());
    return 1;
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
  lcm.subscribe(cfg.channels.pose, &Planner::on_pose, &planner);
  planner.rover = &cfg.rover;
  if (!cfg.channels.truth.empty()) lcm.subscribe(cfg.channels.truth, &Planner::on_truth, &planner);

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
  if (plans <= 0) return 0;

  // Plan on this map and on each one after it, from the rover's latest pose
  // to the goal ahead of where it first stood.
  if (!wait_for(lcm, deadline, [&] { return planner.have_pose; })) {
    std::fprintf(stderr, "planner_stub: no pose on %s within %.0f s\n", cfg.channels.pose.c_str(),
                 timeout_s);
    return 2;
  }
  const double yaw0 = yaw_of(planner.pose);
  double goal_x = planner.pose.position[0] + goal_ahead * std::cos(yaw0);
  double goal_y = planner.pose.position[1] + goal_ahead * std::sin(yaw0);
  if (follow)
    std::printf("goal: %.1f m ahead of the latest pose at each plan\n", goal_ahead);
  else
    std::printf("goal (%.2f, %.2f): %.1f m ahead of the first pose\n", goal_x, goal_y, goal_ahead);
  // A path pose by pose, as r2d-onboard answers it at each pose (the
  // exact-at-pose verdicts, against the same map while it is fresh).
  long long checked[3] = {0, 0, 0};
  auto check_path = [&](const r2d_example::PlanResult& p) {
    r2d::pose_query_t check;
    check.utime = planner.map.utime;
    check.request_id = planner.request_id = 7 + (planner.request_id & 0xffff) + 1;
    const size_t n = std::min<size_t>(p.path.size(), cfg.onboard.max_query_poses);
    for (size_t i = 1; i < n; ++i)  // the start is where the rover already stands
      check.poses.push_back({p.path[i].x, p.path[i].y, p.path[i].heading});
    check.nposes = static_cast<int32_t>(check.poses.size());
    planner.have_reply = false;
    lcm.publish(cfg.channels.query, &check);
    const auto until =
        std::min(deadline, std::chrono::steady_clock::now() + std::chrono::seconds(2));
    if (!wait_for(lcm, until, [&] { return planner.have_reply; }) ||
        planner.reply.status != r2d::pose_reply_t::STATUS_OK)
      return;
    for (int i = 0; i < planner.reply.nposes; ++i) {
      const int8_t v = planner.reply.verdict[i];
      if (v >= 0 && v < 3) ++checked[v];
    }
  };
  r2d_example::PlanResult last;
  long long done = 0, found = 0;
  // The paths found, in the format r2d-train report --plans reads.
  std::string plan_rows =
      "# r2d planned paths, format 1: each path planner_stub found, pose by pose in driving "
      "order; plan counts the plans made, map_utime is the map it was planned on (us), x and y "
      "in m, heading in rad\nplan,map_utime,x,y,heading\n";
  long long seen = planner.maps;
  while (done < plans) {
    const r2d::traversability_map_t& mp = planner.map;
    const r2d_example::PlanPose start{planner.pose.position[0], planner.pose.position[1],
                                      yaw_of(planner.pose)};
    if (follow) {
      goal_x = start.x + goal_ahead * std::cos(start.heading);
      goal_y = start.y + goal_ahead * std::sin(start.heading);
    }
    last = r2d_example::plan_path(mp, start, goal_x, goal_y);
    ++done;
    // What the hazard layer says overall, and which limits make it unsafe.
    long long verdicts[3] = {0, 0, 0}, binds[r2d::kLimits] = {};
    for (size_t k = 0; k < mp.verdict.size(); ++k) {
      const int8_t v = mp.verdict[k];
      if (v >= 0 && v < 3) ++verdicts[v];
      if (v == r2d::traversability_map_t::VERDICT_UNSAFE && mp.binding[k] >= 0 && mp.binding[k] < 6)
        ++binds[mp.binding[k]];
    }
    std::printf("map %lld: %lld safe, %lld unsafe (", static_cast<long long>(mp.utime), verdicts[0],
                verdicts[1]);
    for (int l = 0; l < r2d::kLimits; ++l)
      std::printf("%s%s %lld", l ? ", " : "", limit_name(static_cast<int8_t>(l)), binds[l]);
    std::printf("), %lld unknown poses\n", verdicts[2]);
    found += last.found;
    if (last.found) check_path(last);
    for (size_t i = 0; last.found && i < last.path.size(); ++i) {
      char row[160];
      std::snprintf(row, sizeof row, "%lld,%lld,%.4f,%.4f,%.5f\n", done,
                    static_cast<long long>(mp.utime), last.path[i].x, last.path[i].y,
                    last.path[i].heading);
      plan_rows += row;
    }
    if (last.found)
      std::printf(
          "plan %lld (map %lld): %s path %.2f m, %zu poses, %d turns, least slack %.2f; refused "
          "%lld "
          "unsafe and %lld unknown poses; %lld expanded\n",
          done, static_cast<long long>(mp.utime), last.partial ? "partial" : "full", last.length,
          last.path.size(), last.turns, last.min_slack, last.refused_unsafe, last.refused_unknown,
          last.expanded);
    else
      std::printf("plan %lld (map %lld): none - %s; refused %lld unsafe and %lld unknown poses\n",
                  done, static_cast<long long>(mp.utime), last.why.c_str(), last.refused_unsafe,
                  last.refused_unknown);
    if (done == plans) break;
    const auto next =
        idle_s > 0
            ? std::min(deadline, std::chrono::steady_clock::now() +
                                     std::chrono::milliseconds(static_cast<int64_t>(idle_s * 1e3)))
            : deadline;
    if (!wait_for(lcm, next, [&] { return planner.maps > seen; })) {
      std::printf("planner_stub: no further map after %lld plans\n", done);
      break;
    }
    seen = planner.maps;
  }
  std::printf("re-planned %lld times on %lld maps, %lld paths found\n", done - 1, done, found);
  if (!plans_out.empty()) {
    try {
      r2d::write_file_atomically(plans_out, plan_rows, false);
      std::printf("paths written to %s\n", plans_out.c_str());
    } catch (const std::exception& e) {
      std::fprintf(stderr, "planner_stub: %s\n", e.what());
      return 1;
    }
  }
  std::printf(
      "paths checked pose by pose with r2d's exact-at-pose verdicts: %lld safe, %lld unsafe, %lld "
      "unknown\n",
      checked[0], checked[1], checked[2]);
  if (planner.truths > 0)
    std::printf(
        "the simulator's truth: worst static tip-over margin driven %.1f deg over %lld "
        "states\n",
        deg(planner.worst_truth_margin), planner.truths);
  return 0;
}
