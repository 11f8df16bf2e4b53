// DEM-Kin against analytic cases and against the simulator's independent
// contact solver on rigid ground sampled on the grid.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <functional>
#include <random>
#include <vector>

#include "core/config.hpp"
#include "core/kinematics/dem_kin.hpp"
#include "core/kinematics/kin_gp_ve.hpp"
#include "core/mapping/elevation_grid.hpp"
#include "sim/contact_solver.hpp"
#include "sim/height_grid.hpp"
#include "sim/noise.hpp"
#include "support/default_config.hpp"

using r2d::DemKin;
using r2d::ElevationGrid;

namespace {

constexpr auto& cfg = r2d::test::default_config;

// A 5 cm grid around the origin holding f at each cell centre.
ElevationGrid grid_of(const std::function<double(double, double)>& f) {
  ElevationGrid g(0.05, 128);
  g.recenter(0, 0);
  for (int64_t gy = g.origin_gy(); gy < g.origin_gy() + g.size(); ++gy) {
    for (int64_t gx = g.origin_gx(); gx < g.origin_gx() + g.size(); ++gx) {
      const double x = (static_cast<double>(gx) + 0.5) * 0.05,
                   y = (static_cast<double>(gy) + 0.5) * 0.05;
      g.fuse(g.index(gx, gy), static_cast<float>(f(x, y)), 1e-6f, 1, 3, 3, 1e-8f);
    }
  }
  return g;
}

}  // namespace

TEST(DemKin, FlatGroundIsLevel) {
  const ElevationGrid g = grid_of([](double, double) { return 0.3; });
  const DemKin k(cfg().rover, 0.05);
  for (double yaw : {0.0, 1.0, -2.0}) {
    const auto r = k.at(g, 0.1, -0.2, yaw);
    ASSERT_TRUE(r.valid);
    EXPECT_NEAR(r.roll, 0, 1e-9);
    EXPECT_NEAR(r.pitch, 0, 1e-9);
    EXPECT_NEAR(r.bogie_left, 0, 1e-9);
    EXPECT_NEAR(r.bogie_right, 0, 1e-9);
    EXPECT_NEAR(r.body_z, 0.3 + cfg().rover.wheel_radius - cfg().rover.axle_z, 1e-6);  // float grid
    EXPECT_DOUBLE_EQ(r.known_fraction, 1.0);
    EXPECT_GT(r.belly_clearance, 0.1);
  }
}

TEST(DemKin, SlopeAlongAndAcrossTheHeading) {
  // Slopes in the plane: pitch follows the slope along the heading, roll the
  // one across it (to within the grid's and the footprint's discretisation).
  const double a = 0.12, b = 0.0;
  const ElevationGrid g = grid_of([&](double x, double y) { return a * x + b * y; });
  const DemKin k(cfg().rover, 0.05);
  const auto along = k.at(g, 0, 0, 0);
  ASSERT_TRUE(along.valid);
  EXPECT_NEAR(along.pitch, -std::atan(a), 0.01);
  EXPECT_NEAR(along.roll, 0, 1e-6);
  const auto across = k.at(g, 0, 0, -M_PI / 2);  // +x is to the rover's left
  ASSERT_TRUE(across.valid);
  EXPECT_NEAR(across.roll, std::atan(a), 0.01);
  EXPECT_NEAR(across.pitch, 0, 0.01);
  EXPECT_NEAR(across.bogie_left, 0, 0.01);
}

// Across a steep flank the roll is the cross slope's angle, not the
// arcsine of its rise (which read a 37 deg flank as 50 deg: the tip-over
// scenario's finding), up to the tilt limits a rover meets and beyond. At a
// cell-centred pose (the region's nodes) to within 0.5 deg; anywhere, the
// cells under each wheel's width put its contact up to a cell off its
// mid-plane, so the slope's tangent is read to within a cell over the track.
TEST(DemKin, RollOnASteepCrossSlopeIsTheSlopesAngle) {
  const DemKin k(cfg().rover, 0.05);
  const double track = 2 * cfg().rover.half_track;
  for (double a : {0.3, 0.58, 0.75, 1.0}) {
    const ElevationGrid g = grid_of([&](double x, double) { return a * x; });
    const auto r = k.at(g, 0.025, 0.025, -M_PI / 2);  // +x is to the rover's left
    ASSERT_TRUE(r.valid) << a;
    EXPECT_NEAR(r.roll, std::atan(a), 0.01) << a;
    EXPECT_NEAR(r.bogie_left, 0, 0.01) << a;
    EXPECT_NEAR(r.bogie_right, 0, 0.01) << a;
    for (double p : {0.0, 0.0125, 0.031, 0.04}) {
      const auto q = k.at(g, p, 0.01, -M_PI / 2);
      ASSERT_TRUE(q.valid) << a << " " << p;
      EXPECT_NEAR(std::tan(q.roll) / a, 1.0, 0.05 / track + 1e-3) << a << " " << p;
    }
  }
}

TEST(DemKin, StepUnderBothMiddleWheelsGivesTheBogieAngle) {
  const r2d::RoverGeometry& rg = cfg().rover;
  const double h = 0.04;
  const ElevationGrid g =
      grid_of([&](double x, double) { return std::fabs(x - rg.middle_wheel_x) < 0.06 ? h : 0.0; });
  const DemKin k(rg, 0.05);
  const auto r = k.at(g, 0, 0, 0);
  ASSERT_TRUE(r.valid);
  const double L = rg.middle_wheel_x - rg.rear_wheel_x;
  EXPECT_NEAR(r.bogie_left - r.pitch, std::asin(h / L), 1e-6);
  EXPECT_NEAR(r.bogie_right, r.bogie_left, 1e-12);
  EXPECT_NEAR(r.roll, 0, 1e-12);
}

TEST(DemKin, MirrorSymmetricTerrainGivesEqualBogies) {
  const ElevationGrid g =
      grid_of([](double x, double y) { return 0.03 * std::sin(6 * x) + 0.02 * std::cos(4 * y); });
  const DemKin k(cfg().rover, 0.05);
  const auto r = k.at(g, 0.0, 0.0, 0.0);  // the terrain is even in y about y = 0
  ASSERT_TRUE(r.valid);
  EXPECT_NEAR(r.bogie_left, r.bogie_right, 1e-9);
  EXPECT_NEAR(r.roll, 0, 1e-9);
  EXPECT_NEAR(r.rocker, 0, 1e-9);
}

TEST(DemKin, UnknownGroundIsNeverFilledIn) {
  ElevationGrid g(0.05, 128);
  g.recenter(0, 0);
  const DemKin k(cfg().rover, 0.05);
  EXPECT_FALSE(k.at(g, 0, 0, 0).valid);
  // Known everywhere but under the left front wheel.
  const r2d::RoverGeometry& rg = cfg().rover;
  for (int64_t gy = g.origin_gy(); gy < g.origin_gy() + g.size(); ++gy) {
    for (int64_t gx = g.origin_gx(); gx < g.origin_gx() + g.size(); ++gx) {
      const double x = (static_cast<double>(gx) + 0.5) * 0.05,
                   y = (static_cast<double>(gy) + 0.5) * 0.05;
      if (std::hypot(x - rg.front_wheel_x, y - rg.half_track) < 0.1) continue;
      g.fuse(g.index(gx, gy), 0.f, 1e-6f, 1, 3, 3, 1e-8f);
    }
  }
  const auto r = k.at(g, 0, 0, 0);
  EXPECT_FALSE(r.valid);
  EXPECT_GT(r.known_fraction, 0.7);
  EXPECT_LT(r.known_fraction, 1.0);
}

namespace {

// A fine field as the map would hold it if it were exact: a 5 cm grid of
// the means of the 1 cm heights in each cell.
ElevationGrid cell_means(const r2d::sim::HeightGrid& fine) {
  const r2d::sim::GridSpec& s = fine.spec();
  ElevationGrid g(0.05, 128);
  g.recenter(0, 0);
  for (int64_t gy = g.origin_gy(); gy < g.origin_gy() + g.size(); ++gy) {
    for (int64_t gx = g.origin_gx(); gx < g.origin_gx() + g.size(); ++gx) {
      double sum = 0;
      int n = 0;
      for (int dj = 0; dj < 5; ++dj) {
        for (int di = 0; di < 5; ++di) {
          const int i = s.i_of(static_cast<double>(gx) * 0.05 + 0.005 + di * 0.01);
          const int j = s.j_of(static_cast<double>(gy) * 0.05 + 0.005 + dj * 0.01);
          if (!s.inside(i, j)) continue;
          sum += fine.at(i, j);
          ++n;
        }
      }
      if (n) g.fuse(g.index(gx, gy), static_cast<float>(sum / n), 1e-6f, 1, 3, 3, 1e-8f);
    }
  }
  return g;
}

// Per-angle RMSE (degrees) of DEM-Kin on the cell means against the
// simulator's contact solver on the fine field, over a lattice of poses
// and eight headings.
std::array<double, 4> rmse_against_solver(const r2d::RoverGeometry& rover,
                                          const r2d::sim::HeightGrid& fine, int* poses) {
  const ElevationGrid g = cell_means(fine);
  const DemKin k(rover, 0.05);
  const r2d::sim::ContactSolver solver(rover);
  std::array<double, 4> e2{};
  int n = 0;
  for (double x = -1.5; x <= 1.5; x += 0.37) {
    for (double y = -1.5; y <= 1.5; y += 0.41) {
      for (double yaw = 0; yaw < 2 * M_PI; yaw += M_PI / 4) {
        const auto d = k.at(g, x, y, yaw);
        EXPECT_TRUE(d.valid);
        const auto t = solver.solve(fine, x, y, yaw);
        const double e[4] = {d.roll - t.state.roll, d.pitch - t.state.pitch,
                             d.bogie_left - t.state.joints.bogie_left,
                             d.bogie_right - t.state.joints.bogie_right};
        for (int a = 0; a < 4; ++a) e2[a] += e[a] * e[a];
        ++n;
      }
    }
  }
  for (double& v : e2) v = std::sqrt(v / n) * 180 / M_PI;
  *poses = n;
  return e2;
}

r2d::sim::HeightGrid fine_field(const std::function<double(double, double)>& f) {
  r2d::sim::GridSpec s;
  s.resolution = 0.01;
  s.nx = s.ny = 601;
  s.origin_x = s.origin_y = -3.0;
  r2d::sim::HeightGrid fine(s);
  for (int j = 0; j < s.ny; ++j) {
    for (int i = 0; i < s.nx; ++i) fine.at(i, j) = static_cast<float>(f(s.x_of(i), s.y_of(j)));
  }
  return fine;
}

const char* const kNames[4] = {"roll", "pitch", "bogie_left", "bogie_right"};

}  // namespace

TEST(DemKin, AgreesWithTheSimulatorsContactSolverOnRigidGround) {
  // Rigid rolling terrain with embedded bumps at 1 cm; DEM-Kin sees it as a
  // 5 cm grid of cell means, the simulator's solver works on the 1 cm field.
  // Per-angle RMSE over many poses and headings <= 1 degree.
  const auto fine = fine_field([](double x, double y) {
    return 0.04 * r2d::sim::fractal_noise(7, x, y, 1.5, 3) + 0.02 * std::sin(2.1 * x + 0.5 * y);
  });
  int n = 0;
  const std::array<double, 4> rmse = rmse_against_solver(cfg().rover, fine, &n);
  ASSERT_GT(n, 500);
  for (int a = 0; a < 4; ++a) {
    EXPECT_LE(rmse[a], 1.0) << kNames[a];
    std::printf("DEM-Kin vs contact solver, %s RMSE %.3f deg over %d poses\n", kNames[a], rmse[a],
                n);
  }
}

// A rock a few centimetres ahead of the axle lifts a rigid wheel before the
// axle is over it, by the rock's height less the rim's rise above its lowest
// point at the rock's edge: r - sqrt(r^2 - d^2) at a distance d. A flat
// patch under the axle does not see it until it is under the patch.
TEST(DemKin, TheRimMeetsAStepAheadOfTheAxle) {
  const r2d::RoverGeometry& rg = cfg().rover;
  r2d::RoverGeometry patch = rg;
  patch.contact = r2d::WheelContact::kPatch;
  const double h = 0.03, edge = 0.50, r = rg.wheel_radius;  // the step: x >= 0.50 (a cell edge)
  const ElevationGrid g = grid_of([&](double x, double) { return x >= edge ? h : 0.0; });
  const DemKin rim(rg, 0.05), flat(patch, 0.05);
  for (double d : {0.004, 0.012, 0.021, 0.033, 0.045, 0.057}) {
    const double x = edge - d - rg.front_wheel_x;  // the front axles d behind the edge
    const auto a = rim.at(g, x, 0.0, 0.0), b = flat.at(g, x, 0.0, 0.0);
    ASSERT_TRUE(a.valid && b.valid);
    const double lift = std::max(0.0, h - (r - std::sqrt(r * r - d * d)));
    for (int w : {0, 3}) {  // the front wheels
      EXPECT_NEAR(a.contact_z[w], lift, 1e-6) << d;
      if (d >= r / 3) {
        EXPECT_NEAR(b.contact_z[w], 0.0, 1e-9) << d;
      }
    }
    // Nothing else under the rover changes.
    for (int w : {1, 2, 4, 5}) EXPECT_NEAR(a.contact_z[w], 0.0, 1e-9) << d;
  }
}

// Over rigid rocks (steep-sided, 2-8 cm high, as the simulator's are), the
// rim follows the contact solver more closely than the patch did (measured:
// pitch 1.25 -> 1.03 deg, bogies 3.8 -> 3.0 deg; what is left is the cell
// means' loss of the rocks' shape).
TEST(DemKin, TheRimFollowsTheContactSolverOverRocks) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> pos(-2.2, 2.2), height(0.02, 0.08), radius(0.03, 0.10);
  struct Rock {
    double x, y, h, a;
  };
  std::vector<Rock> rocks;
  for (int i = 0; i < 260; ++i) rocks.push_back({pos(rng), pos(rng), height(rng), radius(rng)});
  const auto fine = fine_field([&](double x, double y) {
    double z = 0.01 * std::sin(1.7 * x + 0.4 * y);
    for (const Rock& k : rocks) {
      const double q = ((x - k.x) * (x - k.x) + (y - k.y) * (y - k.y)) / (k.a * k.a);
      if (q < 1) z = std::max(z, k.h * std::sqrt(1 - q * q * q));  // a flattened dome
    }
    return z;
  });
  r2d::RoverGeometry patch = cfg().rover;
  patch.contact = r2d::WheelContact::kPatch;
  int n = 0;
  const std::array<double, 4> with_rim = rmse_against_solver(cfg().rover, fine, &n);
  const std::array<double, 4> with_patch = rmse_against_solver(patch, fine, &n);
  for (int a = 0; a < 4; ++a) {
    std::printf("over rocks, %s RMSE: patch %.3f, rim %.3f deg (%d poses)\n", kNames[a],
                with_patch[a], with_rim[a], n);
    EXPECT_LE(with_rim[a], with_patch[a] * 1.02) << kNames[a];
  }
  for (int a : {1, 2, 3}) EXPECT_LE(with_rim[a], 0.9 * with_patch[a]) << kNames[a];
}

TEST(DemKin, HeadingLayerEqualsPosePerPose) {
  // The precomputed layer and the pose-by-pose path agree everywhere,
  // including where the footprint runs off the known map.
  const ElevationGrid g = grid_of([](double x, double y) {
    return (x > 1.5 ? std::numeric_limits<double>::quiet_NaN()
                    : 0.05 * std::sin(3 * x) * std::cos(2 * y));
  });
  const DemKin k(cfg().rover, 0.05);
  const int rows = 30, cols = 40;
  std::vector<r2d::DemKinResult> layer(rows * cols);
  for (int h = 0; h < 32; h += 5) {
    const double yaw = 2 * M_PI * h / 32;
    k.layer(g, 0, -15, rows, cols, yaw, layer.data());
    int valid = 0;
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < cols; ++c) {
        const auto& a = layer[static_cast<size_t>(r) * cols + c];
        const auto b = k.at(g, (c + 0.5) * 0.05, (r - 15 + 0.5) * 0.05, yaw);
        ASSERT_EQ(a.valid, b.valid) << r << "," << c;
        EXPECT_NEAR(a.known_fraction, b.known_fraction, 0.15);
        if (!a.valid) continue;
        ++valid;
        EXPECT_NEAR(a.roll, b.roll, 1e-6);
        EXPECT_NEAR(a.pitch, b.pitch, 1e-6);
        EXPECT_NEAR(a.bogie_left, b.bogie_left, 1e-6);
        EXPECT_NEAR(a.bogie_right, b.bogie_right, 1e-6);
        EXPECT_NEAR(a.belly_clearance, b.belly_clearance, 0.02);
      }
    }
    EXPECT_GT(valid, 100);
  }
}

namespace {

// A grid that knows only the given cells (global index -> height, variance).
ElevationGrid cells_of(const std::vector<std::array<double, 4>>& cells) {
  ElevationGrid g(0.05, 64);
  g.recenter(0, 0);
  for (const auto& c : cells)
    g.fuse(g.index(static_cast<int64_t>(c[0]), static_cast<int64_t>(c[1])),
           static_cast<float>(c[2]), static_cast<float>(c[3]), 1, 3, 3, 1e-12f);
  return g;
}

}  // namespace

// The map's uncertainty carried through the closed form: each wheel's
// contact cell gets a variance of its own, the grid is redrawn from those
// variances many times, and the spread of DEM-Kin's angles over the draws
// is what the linearisation says. The cell each wheel stands on sits 2-4 cm
// above the rest of its footprint (over 5 sigma), so the draws never change
// which cell that is and the linearisation is the whole story.
TEST(DemKin, PropagatedMapVarianceMatchesMonteCarlo) {
  const DemKin k(cfg().rover, 0.05);
  const double yaw = 0.3, x = 0.025, y = 0.025;  // cell (0, 0)'s centre
  const r2d::DemKinPlan plan = k.plan(yaw);
  std::vector<std::array<double, 4>> cells;
  std::array<double, 6> bump_var{};
  for (int w = 0; w < 6; ++w) {
    const auto& fp = plan.wheel[w];
    const auto top = fp[fp.size() / 2];
    for (const auto& [dx, dy] : fp) {
      const bool is_top = dx == top.first && dy == top.second;
      const double sd = is_top ? 0.002 * (1 + 0.5 * w) : 0.001;
      cells.push_back({static_cast<double>(dx), static_cast<double>(dy),
                       is_top ? 0.02 + 0.004 * w : 0.0, sd * sd});
      if (is_top) bump_var[w] = sd * sd;
    }
  }
  const ElevationGrid g = cells_of(cells);
  r2d::DemKinResult lin = k.at(g, x, y, yaw);
  ASSERT_TRUE(lin.valid);
  k.propagate(&lin);
  for (int w = 0; w < 6; ++w) {
    EXPECT_NEAR(lin.contact_var[w], bump_var[w], 1e-6 * bump_var[w]);
    // The footprint's spread: the sample variance of its cells, each once.
    double s = 0, s2 = 0;
    for (const auto& c : cells) {
      bool in = false;
      for (const auto& [dx, dy] : plan.wheel[w]) in |= dx == c[0] && dy == c[1];
      if (!in) continue;
      const double h = static_cast<float>(c[2]);
      s += h;
      s2 += h * h;
    }
    const double n = static_cast<double>(plan.wheel[w].size());
    EXPECT_NEAR(lin.footprint_var[w], (s2 - s * s / n) / (n - 1), 1e-12) << w;
  }
  // The derivatives against central differences of the whole path: each
  // wheel's contact cell raised and lowered by 0.2 mm.
  const r2d::DemKinJacobian jac = k.jacobian(lin);
  for (int w = 0; w < 6; ++w) {
    auto moved = [&](double dz) {
      std::vector<std::array<double, 4>> c = cells;
      for (auto& cell : c)
        if (cell[3] == bump_var[w] && cell[2] > 0.01) cell[2] += dz;
      return k.at(cells_of(c), x, y, yaw);
    };
    const r2d::DemKinResult hi = moved(2e-4), lo = moved(-2e-4);
    const double d[4] = {hi.roll - lo.roll, hi.pitch - lo.pitch, hi.bogie_left - lo.bogie_left,
                         hi.bogie_right - lo.bogie_right};
    for (int a = 0; a < 4; ++a) EXPECT_NEAR(jac[a][w], d[a] / 4e-4, 2e-3) << a << "," << w;
  }
  std::mt19937 rng(3);
  std::normal_distribution<double> z(0, 1);
  constexpr int kDraws = 4000;
  std::array<double, 4> sum{}, sum2{};
  for (int d = 0; d < kDraws; ++d) {
    std::vector<std::array<double, 4>> drawn = cells;
    for (auto& c : drawn) c[2] += std::sqrt(c[3]) * z(rng);
    const r2d::DemKinResult r = k.at(cells_of(drawn), x, y, yaw);
    ASSERT_TRUE(r.valid);
    const double a4[4] = {r.roll, r.pitch, r.bogie_left, r.bogie_right};
    for (int a = 0; a < 4; ++a) {
      sum[a] += a4[a];
      sum2[a] += a4[a] * a4[a];
    }
  }
  for (int a = 0; a < 4; ++a) {
    const double var = (sum2[a] - sum[a] * sum[a] / kDraws) / (kDraws - 1);
    ASSERT_GT(lin.map_var[a], 0) << a;
    // 4000 draws: the sample variance is within 2.2 % (one sd) of its mean.
    EXPECT_NEAR(var / lin.map_var[a], 1.0, 0.08) << r2d::kAngleNames[a];
  }
}

// The cell-centre paths (the region's and the layer's) find each wheel the
// same cell, variance and footprint spread as the pose-by-pose path.
TEST(DemKin, EveryPathGivesTheSameUncertaintyUnderTheWheels) {
  ElevationGrid g(0.05, 128);
  g.recenter(0, 0);
  for (int64_t gy = g.origin_gy(); gy < g.origin_gy() + g.size(); ++gy)
    for (int64_t gx = g.origin_gx(); gx < g.origin_gx() + g.size(); ++gx) {
      const double x = (static_cast<double>(gx) + 0.5) * 0.05,
                   y = (static_cast<double>(gy) + 0.5) * 0.05;
      const double sd = 0.002 + 0.001 * std::sin(7 * x + 3 * y);
      g.fuse(g.index(gx, gy), static_cast<float>(0.05 * r2d::sim::fractal_noise(2, x, y, 0.8, 3)),
             static_cast<float>(sd * sd), 1, 3, 3, 1e-12f);
    }
  const DemKin k(cfg().rover, 0.05);
  const int rows = 12, cols = 16;
  std::vector<r2d::DemKinResult> layer(rows * cols);
  for (int h : {0, 7, 19}) {
    const double yaw = 2 * M_PI * h / 32;
    k.layer(g, -5, -6, rows, cols, yaw, layer.data());
    const r2d::DemKinPlan plan = k.plan(yaw);
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) {
        const int gx = c - 5, gy = r - 6;
        const r2d::DemKinResult b = k.at(g, (gx + 0.5) * 0.05, (gy + 0.5) * 0.05, yaw);
        // The region's path: address tables around the pose's cell.
        std::vector<int64_t> row(2 * plan.reach + 1), col(2 * plan.reach + 1);
        for (int d = -plan.reach; d <= plan.reach; ++d) {
          row[d + plan.reach] = static_cast<int64_t>(g.index(0, gy + d));
          col[d + plan.reach] = static_cast<int64_t>(g.index(gx + d, 0));
        }
        r2d::DemKinResult w;
        k.wheels_at_cell(g, plan, row.data() + plan.reach, col.data() + plan.reach, &w);
        const r2d::DemKinResult& a = layer[static_cast<size_t>(r) * cols + c];
        ASSERT_TRUE(a.valid && b.valid && w.valid);
        for (int i = 0; i < 6; ++i) {
          EXPECT_EQ(a.contact_var[i], b.contact_var[i]);
          EXPECT_EQ(w.contact_var[i], b.contact_var[i]);
          EXPECT_NEAR(a.footprint_var[i], b.footprint_var[i], 1e-15);
          EXPECT_NEAR(w.footprint_var[i], b.footprint_var[i], 1e-15);
        }
      }
  }
}
