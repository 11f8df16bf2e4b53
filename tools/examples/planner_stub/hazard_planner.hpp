// hazard_planner: a path over r2d's hazard layer, the way a rover's local
// planner would use it. A* over the published lattice of poses (node x,
// y, heading bin) of one traversability_map_t: a pose may be entered only
// where its verdict is VERDICT_SAFE (unknown ground is not safe); from a
// pose the rover drives one lattice step along its heading (the nearest of
// the 16 king and knight moves; a knight move also needs the pose it passes
// over) or turns in place by one heading bin. A step costs its length (a
// turn: turn_cost) times 1 + slack_weight * (1 - slack), slack the binding
// limit's share left there (clamped to [0, 1]): of two safe ways the one
// farther from the limits. The heuristic, the straight distance to the goal
// disc, never overestimates, so the path is the cheapest on the lattice.
// A goal outside the map is replaced by the map's node nearest to it (the
// path is then partial: re-plan as maps arrive). The ground the rover
// stands on is the one place unknown may be entered: its camera cannot see
// under and just ahead of itself, and it is already there - poses within
// start_free_radius of the start whose verdict is unknown (never unsafe).
//
// Header-only, consumer side: it reads traversability_map_t and nothing of
// r2d's internals.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <queue>
#include <string>
#include <vector>

#include "r2d/traversability_map_t.hpp"

namespace r2d_example {

struct PlanPose {
  double x = 0, y = 0, heading = 0;  // m, m, rad
};

struct PlanOptions {
  double slack_weight = 1.0;
  double turn_cost = 0.05;         // m-equivalent of one heading bin's turn
  double goal_tolerance = 0.15;    // m
  double start_free_radius = 0.6;  // m: the rover's own footprint, unseen but stood on
};

struct PlanResult {
  bool found = false;
  bool partial = false;  // the goal was outside the map: planned to its nearest node
  std::vector<PlanPose> path;
  double length = 0;  // m driven (turns in place add none)
  double cost = 0;
  int turns = 0;
  long long expanded = 0;
  long long refused_unsafe = 0, refused_unknown = 0;  // distinct poses the search could not enter
  double min_slack = 1;                               // the smallest slack of the path's safe poses
  std::string why;                                    // when not found
};

namespace detail {

inline int wrap(int h, int n) { return ((h % n) + n) % n; }

// The lattice move nearest to heading angle a: one of the 16 king and
// knight steps.
inline void move_of(double a, int* dx, int* dy) {
  static const int kMoves[16][2] = {{1, 0},  {2, 1},  {1, 1},  {1, 2},   {0, 1},   {-1, 2},
                                    {-1, 1}, {-2, 1}, {-1, 0}, {-2, -1}, {-1, -1}, {-1, -2},
                                    {0, -1}, {1, -2}, {1, -1}, {2, -1}};
  double best = 1e9;
  for (const auto& m : kMoves) {
    const double d = std::fabs(std::remainder(std::atan2(m[1], m[0]) - a, 2 * M_PI));
    if (d < best) {
      best = d;
      *dx = m[0];
      *dy = m[1];
    }
  }
}

}  // namespace detail

inline PlanResult plan_path(const r2d::traversability_map_t& m, const PlanPose& start,
                            double goal_x, double goal_y, const PlanOptions& o = {}) {
  PlanResult out;
  const int R = m.rows, C = m.cols, H = m.nheadings;
  if (R <= 0 || C <= 0 || H <= 0 || m.nvalues != R * C * H ||
      static_cast<int>(m.verdict.size()) != m.nvalues) {
    out.why = "the map has no hazard layer";
    return out;
  }
  const double res = m.resolution, bin = 2 * M_PI / H;
  auto col_of = [&](double x) { return static_cast<int>(std::lround((x - m.origin_x) / res)); };
  auto row_of = [&](double y) { return static_cast<int>(std::lround((y - m.origin_y) / res)); };
  auto index = [&](int h, int r, int c) {
    return (static_cast<size_t>(h) * R + static_cast<size_t>(r)) * C + static_cast<size_t>(c);
  };
  auto inside = [&](int r, int c) { return r >= 0 && c >= 0 && r < R && c < C; };
  const int sr = row_of(start.y), sc = col_of(start.x);
  const int sh = detail::wrap(static_cast<int>(std::lround(start.heading / bin)), H);
  if (!inside(sr, sc)) {
    out.why = "the start is outside the map";
    return out;
  }
  // The goal, or the map's node nearest to it.
  int gr = row_of(goal_y), gc = col_of(goal_x);
  if (!inside(gr, gc)) {
    out.partial = true;
    gr = std::clamp(gr, 0, R - 1);
    gc = std::clamp(gc, 0, C - 1);
  }
  const double gx = m.origin_x + gc * res, gy = m.origin_y + gr * res;
  auto heuristic = [&](int r, int c) {
    const double d = std::hypot(m.origin_x + c * res - gx, m.origin_y + r * res - gy);
    return std::max(0.0, d - o.goal_tolerance);
  };
  const size_t N = static_cast<size_t>(m.nvalues);
  std::vector<double> g(N, INFINITY);
  std::vector<int64_t> parent(N, -1);
  std::vector<uint8_t> closed(N, 0), refused(N, 0);
  auto slack_at = [&](size_t k) {
    return std::clamp(static_cast<double>(m.slack[k]) * 1e-3, 0.0, 1.0);
  };
  // Whether pose k may be entered; counts each refused pose once.
  auto enterable = [&](size_t k) {
    if (m.verdict[k] == r2d::traversability_map_t::VERDICT_SAFE) return true;
    if (m.verdict[k] == r2d::traversability_map_t::VERDICT_UNKNOWN) {
      const int r = static_cast<int>((k / C) % R), c = static_cast<int>(k % C);
      if (std::hypot(m.origin_x + c * res - start.x, m.origin_y + r * res - start.y) <=
          o.start_free_radius)
        return true;
    }
    if (!refused[k]) {
      refused[k] = 1;
      (m.verdict[k] == r2d::traversability_map_t::VERDICT_UNSAFE ? out.refused_unsafe
                                                                 : out.refused_unknown)++;
    }
    return false;
  };
  using Item = std::pair<double, size_t>;  // f, pose
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> open;
  const size_t s = index(sh, sr, sc);
  g[s] = 0;  // the rover stands there whatever its verdict
  open.push({heuristic(sr, sc), s});
  int64_t goal = -1;
  while (!open.empty()) {
    const size_t k = open.top().second;
    open.pop();
    if (closed[k]) continue;
    closed[k] = 1;
    ++out.expanded;
    const int h = static_cast<int>(k / (static_cast<size_t>(R) * C));
    const int r = static_cast<int>((k / C) % R), c = static_cast<int>(k % C);
    if (std::hypot(m.origin_x + c * res - gx, m.origin_y + r * res - gy) <=
        o.goal_tolerance + 1e-9) {
      goal = static_cast<int64_t>(k);
      break;
    }
    auto relax = [&](size_t n, double step) {
      const double cost = g[k] + step * (1 + o.slack_weight * (1 - slack_at(n)));
      if (cost < g[n]) {
        g[n] = cost;
        parent[n] = static_cast<int64_t>(k);
        const int nr = static_cast<int>((n / C) % R), nc = static_cast<int>(n % C);
        open.push({cost + heuristic(nr, nc), n});
      }
    };
    for (int dh : {-1, 1}) {
      const size_t n = index(detail::wrap(h + dh, H), r, c);
      if (!closed[n] && enterable(n)) relax(n, o.turn_cost);
    }
    int dx = 0, dy = 0;
    detail::move_of(h * bin, &dx, &dy);
    const int nr = r + dy, nc = c + dx;
    if (!inside(nr, nc)) continue;
    const size_t n = index(h, nr, nc);
    if (closed[n] || !enterable(n)) continue;
    if (std::abs(dx) + std::abs(dy) == 3) {  // a knight move passes over the pose between
      const int mr = r + (std::abs(dy) == 2 ? dy / 2 : 0),
                mc = c + (std::abs(dx) == 2 ? dx / 2 : 0);
      if (!enterable(index(h, mr, mc))) continue;
    }
    relax(n, res * std::hypot(dx, dy));
  }
  if (goal < 0) {
    out.why = "no safe path on this map";
    return out;
  }
  out.found = true;
  out.cost = g[static_cast<size_t>(goal)];
  std::vector<size_t> rev;
  for (int64_t k = goal; k >= 0; k = parent[static_cast<size_t>(k)])
    rev.push_back(static_cast<size_t>(k));
  std::reverse(rev.begin(), rev.end());
  for (size_t i = 0; i < rev.size(); ++i) {
    const size_t k = rev[i];
    const int h = static_cast<int>(k / (static_cast<size_t>(R) * C));
    const int r = static_cast<int>((k / C) % R), c = static_cast<int>(k % C);
    out.path.push_back(
        {m.origin_x + c * res, m.origin_y + r * res, std::remainder(h * bin, 2 * M_PI)});
    if (i > 0) {
      const PlanPose& a = out.path[i - 1];
      const double d = std::hypot(out.path[i].x - a.x, out.path[i].y - a.y);
      out.length += d;
      out.turns += d == 0;
      if (m.verdict[k] == r2d::traversability_map_t::VERDICT_SAFE)
        out.min_slack = std::min(out.min_slack, static_cast<double>(m.slack[k]) * 1e-3);
    }
  }
  return out;
}

}  // namespace r2d_example
