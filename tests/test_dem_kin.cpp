// DEM-Kin against analytic cases and against the simulator's independent
// contact solver on rigid ground sampled on the grid.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "core/config.hpp"
#include "core/kinematics/dem_kin.hpp"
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

TEST(DemKin, AgreesWithTheSimulatorsContactSolverOnRigidGround) {
  // Rigid rolling terrain with embedded bumps at 1 cm; DEM-Kin sees it as a
  // 5 cm grid of cell means, the simulator's solver works on the 1 cm field.
  // Per-angle RMSE over many poses and headings <= 1 degree.
  r2d::sim::GridSpec s;
  s.resolution = 0.01;
  s.nx = s.ny = 601;
  s.origin_x = s.origin_y = -3.0;
  r2d::sim::HeightGrid fine(s);
  auto f = [](double x, double y) {
    return 0.04 * r2d::sim::fractal_noise(7, x, y, 1.5, 3) + 0.02 * std::sin(2.1 * x + 0.5 * y);
  };
  for (int j = 0; j < s.ny; ++j) {
    for (int i = 0; i < s.nx; ++i) fine.at(i, j) = static_cast<float>(f(s.x_of(i), s.y_of(j)));
  }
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
  const DemKin k(cfg().rover, 0.05);
  const r2d::sim::ContactSolver solver(cfg().rover);
  double e2[4] = {};
  int n = 0;
  for (double x = -1.5; x <= 1.5; x += 0.37) {
    for (double y = -1.5; y <= 1.5; y += 0.41) {
      for (double yaw = 0; yaw < 2 * M_PI; yaw += M_PI / 4) {
        const auto d = k.at(g, x, y, yaw);
        ASSERT_TRUE(d.valid);
        const auto t = solver.solve(fine, x, y, yaw);
        const double e[4] = {d.roll - t.state.roll, d.pitch - t.state.pitch,
                             d.bogie_left - t.state.joints.bogie_left,
                             d.bogie_right - t.state.joints.bogie_right};
        for (int a = 0; a < 4; ++a) e2[a] += e[a] * e[a];
        ++n;
      }
    }
  }
  ASSERT_GT(n, 500);
  const char* names[4] = {"roll", "pitch", "bogie_left", "bogie_right"};
  for (int a = 0; a < 4; ++a) {
    const double rmse_deg = std::sqrt(e2[a] / n) * 180 / M_PI;
    EXPECT_LE(rmse_deg, 1.0) << names[a];
    std::printf("DEM-Kin vs contact solver, %s RMSE %.3f deg over %d poses\n", names[a], rmse_deg,
                n);
  }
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
