// The example planner's search over the hazard layer
// (tools/examples/planner_stub/hazard_planner.hpp) on hand-made maps: a
// straight path where everything is safe, every pose of a path safe and
// every step a lattice move or a turn, its cost that of an exhaustive
// Dijkstra search over the same moves (the A* heuristic loses nothing), a
// wall passed through its gap, a blocked map refused with its refusals
// counted, a goal outside the map planned to its nearest node, and of two
// ways the one farther from the limits.
#include <gtest/gtest.h>

#include <cmath>
#include <queue>
#include <random>
#include <vector>

#include "../tools/examples/planner_stub/hazard_planner.hpp"

namespace {

using Map = r2d::traversability_map_t;

Map open_map(int rows, int cols, int headings, double res) {
  Map m{};
  m.origin_x = 0;
  m.origin_y = 0;
  m.resolution = res;
  m.rows = rows;
  m.cols = cols;
  m.nheadings = headings;
  m.nvalues = rows * cols * headings;
  m.verdict.assign(m.nvalues, Map::VERDICT_SAFE);
  m.binding.assign(m.nvalues, Map::LIMIT_TILT);
  m.slack.assign(m.nvalues, 1000);
  return m;
}

size_t at(const Map& m, int h, int r, int c) {
  return (static_cast<size_t>(h) * m.rows + r) * m.cols + c;
}

// Every heading of cell (r, c).
void set_cell(Map* m, int r, int c, int8_t verdict, int16_t slack = 1000) {
  for (int h = 0; h < m->nheadings; ++h) {
    m->verdict[at(*m, h, r, c)] = verdict;
    m->slack[at(*m, h, r, c)] = slack;
  }
}

// An exhaustive Dijkstra over the planner's moves: the optimal cost.
double dijkstra_cost(const Map& m, int sh, int sr, int sc, double gx, double gy,
                     const r2d_example::PlanOptions& o) {
  const int R = m.rows, C = m.cols, H = m.nheadings;
  const double bin = 2 * M_PI / H;
  std::vector<double> d(m.nvalues, INFINITY);
  using Item = std::pair<double, size_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q;
  const size_t s = at(m, sh, sr, sc);
  d[s] = 0;
  q.push({0, s});
  auto safe = [&](size_t k) { return m.verdict[k] == Map::VERDICT_SAFE; };
  auto w = [&](size_t k) {
    return 1 + o.slack_weight * (1 - std::clamp(m.slack[k] * 1e-3, 0.0, 1.0));
  };
  double best = INFINITY;
  while (!q.empty()) {
    auto [dk, k] = q.top();
    q.pop();
    if (dk > d[k]) continue;
    const int h = static_cast<int>(k / (static_cast<size_t>(R) * C));
    const int r = static_cast<int>((k / C) % R), c = static_cast<int>(k % C);
    if (std::hypot(c * m.resolution - gx, r * m.resolution - gy) <= o.goal_tolerance + 1e-9)
      best = std::min(best, dk);
    auto go = [&](size_t n, double step) {
      if (!safe(n)) return;
      const double v = dk + step * w(n);
      if (v < d[n]) {
        d[n] = v;
        q.push({v, n});
      }
    };
    for (int dh : {-1, 1}) go(at(m, ((h + dh) % H + H) % H, r, c), o.turn_cost);
    int dx = 0, dy = 0;
    r2d_example::detail::move_of(h * bin, &dx, &dy);
    const int nr = r + dy, nc = c + dx;
    if (nr < 0 || nc < 0 || nr >= R || nc >= C) continue;
    if (std::abs(dx) + std::abs(dy) == 3) {
      const int mr = r + (std::abs(dy) == 2 ? dy / 2 : 0),
                mc = c + (std::abs(dx) == 2 ? dx / 2 : 0);
      if (!safe(at(m, h, mr, mc))) continue;
    }
    go(at(m, h, nr, nc), m.resolution * std::hypot(dx, dy));
  }
  return best;
}

// Each step of a path: a lattice move along the heading, or a turn by one bin.
void expect_lattice_steps(const Map& m, const r2d_example::PlanResult& p) {
  const double bin = 2 * M_PI / m.nheadings;
  for (size_t i = 1; i < p.path.size(); ++i) {
    const auto &a = p.path[i - 1], &b = p.path[i];
    const double d = std::hypot(b.x - a.x, b.y - a.y);
    if (d < 1e-9) {
      EXPECT_NEAR(std::fabs(std::remainder(b.heading - a.heading, 2 * M_PI)), bin, 1e-9) << i;
      continue;
    }
    EXPECT_NEAR(std::remainder(b.heading - a.heading, 2 * M_PI), 0, 1e-9) << i;
    int dx = 0, dy = 0;
    r2d_example::detail::move_of(a.heading, &dx, &dy);
    EXPECT_NEAR(b.x - a.x, dx * m.resolution, 1e-9) << i;
    EXPECT_NEAR(b.y - a.y, dy * m.resolution, 1e-9) << i;
    const int r = static_cast<int>(std::lround(b.y / m.resolution)),
              c = static_cast<int>(std::lround(b.x / m.resolution));
    const int h =
        (static_cast<int>(std::lround(b.heading / bin)) % m.nheadings + m.nheadings) % m.nheadings;
    EXPECT_EQ(m.verdict[at(m, h, r, c)], Map::VERDICT_SAFE) << i;
  }
}

}  // namespace

TEST(HazardPlanner, AnOpenMapIsCrossedStraight) {
  const Map m = open_map(30, 40, 16, 0.1);
  const auto p = r2d_example::plan_path(m, {0.5, 1.5, 0.0}, 3.5, 1.5);
  ASSERT_TRUE(p.found) << p.why;
  EXPECT_FALSE(p.partial);
  EXPECT_NEAR(p.length, 2.9, 1e-9);  // 29 steps of 0.1 m, stopping within 0.15 m of the goal
  EXPECT_EQ(p.turns, 0);
  EXPECT_NEAR(p.cost, p.length, 1e-9);  // slack 1 everywhere: no penalty
  EXPECT_EQ(p.refused_unsafe + p.refused_unknown, 0);
  expect_lattice_steps(m, p);
}

TEST(HazardPlanner, AWallIsPassedThroughItsGapAtTheOptimalCost) {
  Map m = open_map(30, 40, 16, 0.1);
  for (int r = 0; r < 30; ++r)
    if (r < 20 || r > 22) set_cell(&m, r, 20, Map::VERDICT_UNSAFE);
  for (int r = 5; r < 9; ++r) set_cell(&m, r, 10, Map::VERDICT_UNKNOWN);
  r2d_example::PlanOptions o;
  const auto p = r2d_example::plan_path(m, {0.5, 0.5, 0.0}, 3.5, 0.5, o);
  ASSERT_TRUE(p.found) << p.why;
  expect_lattice_steps(m, p);
  bool through_gap = false;
  for (const auto& q : p.path)
    if (std::lround(q.x / 0.1) == 20) through_gap |= std::lround(q.y / 0.1) >= 20;
  EXPECT_TRUE(through_gap);
  EXPECT_GT(p.turns, 0);
  EXPECT_GT(p.refused_unsafe, 0);
  EXPECT_NEAR(p.cost, dijkstra_cost(m, 0, 5, 5, 3.5, 0.5, o), 1e-9);
  // Random obstacle fields: A* and the exhaustive search agree.
  std::mt19937 rng(4);
  std::uniform_int_distribution<int> row(0, 29), col(3, 36);
  int found = 0;
  for (int trial = 0; trial < 20; ++trial) {
    Map f = open_map(30, 40, 16, 0.1);
    for (int k = 0; k < 120; ++k) set_cell(&f, row(rng), col(rng), Map::VERDICT_UNSAFE, 0);
    for (int k = 0; k < 200; ++k) {
      const int h = static_cast<int>(rng() % 16);
      f.slack[at(f, h, row(rng), col(rng))] = static_cast<int16_t>(rng() % 1000);
    }
    const auto q = r2d_example::plan_path(f, {0.2, 1.5, 0.0}, 3.8, 1.5, o);
    const double best = dijkstra_cost(f, 0, 15, 2, 3.8, 1.5, o);
    ASSERT_EQ(q.found, std::isfinite(best)) << trial;
    if (q.found) {
      ++found;
      EXPECT_NEAR(q.cost, best, 1e-9) << trial;
      expect_lattice_steps(f, q);
    }
  }
  EXPECT_GE(found, 10);
}

// The rover's own ground: unknown poses within start_free_radius of the
// start are entered (it stands there, unseen by its camera), unknown ones
// beyond and unsafe ones anywhere are not.
TEST(HazardPlanner, UnknownGroundIsEnteredOnlyUnderTheRoverItself) {
  Map m = open_map(20, 40, 16, 0.1);
  for (int r = 0; r < 20; ++r)
    for (int c = 0; c < 6; ++c) set_cell(&m, r, c, Map::VERDICT_UNKNOWN);
  const auto p = r2d_example::plan_path(m, {0.0, 1.0, 0.0}, 3.0, 1.0);
  ASSERT_TRUE(p.found) << p.why;  // the first 0.5 m unseen, then known
  EXPECT_GE(p.min_slack, 1.0);    // of the safe poses only
  r2d_example::PlanOptions blind;
  blind.start_free_radius = 0.3;  // less than the unseen strip
  EXPECT_FALSE(r2d_example::plan_path(m, {0.0, 1.0, 0.0}, 3.0, 1.0, blind).found);
  Map u = open_map(20, 40, 16, 0.1);
  for (int r = 0; r < 20; ++r) set_cell(&u, r, 3, Map::VERDICT_UNSAFE);
  EXPECT_FALSE(r2d_example::plan_path(u, {0.0, 1.0, 0.0}, 3.0, 1.0).found);
}

TEST(HazardPlanner, ABlockedMapIsRefusedAndAFarGoalPlannedToItsNearestNode) {
  Map m = open_map(20, 20, 16, 0.1);
  for (int r = 0; r < 20; ++r) set_cell(&m, r, 10, Map::VERDICT_UNSAFE);
  const auto p = r2d_example::plan_path(m, {0.2, 1.0, 0.0}, 1.8, 1.0);
  EXPECT_FALSE(p.found);
  EXPECT_FALSE(p.why.empty());
  EXPECT_GE(p.refused_unsafe, 20);
  const Map open = open_map(20, 20, 16, 0.1);
  const auto far = r2d_example::plan_path(open, {0.2, 1.0, 0.0}, 25.0, 1.0);
  ASSERT_TRUE(far.found);
  EXPECT_TRUE(far.partial);
  EXPECT_NEAR(far.path.back().x, 1.9, 0.15 + 1e-9);
  // No hazard layer (a map from an older r2d): said, not guessed.
  Map old = open;
  old.verdict.clear();
  EXPECT_FALSE(r2d_example::plan_path(old, {0.2, 1.0, 0.0}, 1.8, 1.0).found);
}

TEST(HazardPlanner, OfTwoWaysTheOneFartherFromTheLimitsIsTaken) {
  // Two corridors from the start's row to the goal's: straight along y = 1.0
  // with slack 0.05 everywhere, or a detour along y = 0.5 with slack 1.
  Map m = open_map(20, 40, 16, 0.1);
  for (int r = 0; r < 20; ++r)
    for (int c = 0; c < 40; ++c)
      if (r != 10 && r != 5 && c > 2 && c < 37) set_cell(&m, r, c, Map::VERDICT_UNSAFE);
  for (int c = 0; c < 40; ++c)
    for (int r = 5; r <= 10; ++r)
      if (c <= 2 || c >= 37) set_cell(&m, r, c, Map::VERDICT_SAFE);
  for (int c = 3; c < 37; ++c) set_cell(&m, 10, c, Map::VERDICT_SAFE, 50);
  const auto tight = r2d_example::plan_path(m, {0.0, 1.0, 0.0}, 3.9, 1.0);
  ASSERT_TRUE(tight.found);
  double min_y = 9;
  for (const auto& q : tight.path) min_y = std::min(min_y, q.y);
  EXPECT_NEAR(min_y, 0.5, 1e-9) << "the detour with room to spare";
  EXPECT_GE(tight.min_slack, 1.0);
  r2d_example::PlanOptions shortest;
  shortest.slack_weight = 0;
  const auto s = r2d_example::plan_path(m, {0.0, 1.0, 0.0}, 3.9, 1.0, shortest);
  ASSERT_TRUE(s.found);
  EXPECT_LT(s.length, tight.length);
  EXPECT_NEAR(s.min_slack, 0.05, 1e-9);
}
