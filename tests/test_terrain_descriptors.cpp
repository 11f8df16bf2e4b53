// The terrain descriptors against cases with a known answer (a plane, a
// step, a mound) and against a direct transcription on random ground (an
// Eigen least-squares plane, neighbour means written out); unknown ground
// is never filled in.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <functional>
#include <map>
#include <random>

#include "core/kinematics/terrain_descriptors.hpp"
#include "support/default_config.hpp"

namespace {

constexpr auto& cfg = r2d::test::default_config;

// A grid centred on the origin with heights h(x, y) at cell centres,
// each measured `count` times.
r2d::ElevationGrid grid_of(const std::function<double(double, double)>& h, int count = 3,
                           const std::function<bool(int64_t, int64_t)>& known = {}) {
  const double res = cfg().map.resolution;
  r2d::ElevationGrid g(res, 96);
  g.recenter(0, 0);
  for (int64_t gy = g.origin_gy(); gy < g.origin_gy() + g.size(); ++gy) {
    for (int64_t gx = g.origin_gx(); gx < g.origin_gx() + g.size(); ++gx) {
      if (known && !known(gx, gy)) continue;
      const double x = (static_cast<double>(gx) + 0.5) * res,
                   y = (static_cast<double>(gy) + 0.5) * res;
      for (int k = 0; k < count; ++k)
        g.fuse(g.index(gx, gy), static_cast<float>(h(x, y)), 1e-6f, 1000 + k, 1e6f, 3, 1e-8f);
    }
  }
  return g;
}

}  // namespace

TEST(TerrainDescriptors, PlanesAreSmoothAndLevelWithTheirSurroundings) {
  const r2d::TerrainDescriptors td(cfg().rover, cfg().map.resolution);
  EXPECT_EQ(td.half_cells(), 7);  // 0.30 m front axle + 0.06 m wheel, at 5 cm
  double d[r2d::kTerrainDescriptors];
  const r2d::ElevationGrid flat = grid_of([](double, double) { return 0.4; });
  ASSERT_TRUE(td.at(flat, 0.01, -0.02, d));
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(d[k], 0.0, 1e-6) << r2d::kTerrainDescriptorNames[k];
  EXPECT_NEAR(d[4], std::log1p(3.0), 1e-9);  // three observations each
  EXPECT_EQ(d[5], 0.0);
  // A tilted plane: no residual, no texture, a step of slope x cell between
  // neighbours, no relief (the ring averages to the centre's height).
  const double sx = 0.1, sy = -0.05, res = cfg().map.resolution;
  const r2d::ElevationGrid tilted = grid_of([&](double x, double y) { return sx * x + sy * y; });
  ASSERT_TRUE(td.at(tilted, 0.0, 0.0, d));
  EXPECT_NEAR(d[0], 0.0, 1e-6);
  EXPECT_NEAR(d[1], 0.0, 1e-6);
  EXPECT_NEAR(d[2], std::max(std::fabs(sx), std::fabs(sy)) * res, 1e-6);
  EXPECT_NEAR(d[3], 0.0, 2e-6);
}

TEST(TerrainDescriptors, AStepAndAMoundShowInTheirOwnDescriptors) {
  const r2d::TerrainDescriptors td(cfg().rover, cfg().map.resolution);
  double d[r2d::kTerrainDescriptors];
  // A 6 cm step across the window: the largest neighbour step is 6 cm.
  const r2d::ElevationGrid step = grid_of([](double x, double) { return x > 0.1 ? 0.06 : 0.0; });
  ASSERT_TRUE(td.at(step, 0.0, 0.0, d));
  EXPECT_NEAR(d[2], 0.06, 1e-6);
  EXPECT_GT(d[0], 0.01);  // no plane fits a step
  // A mound covering exactly the window, 10 cm proud: relief 10 cm.
  const int hc = td.half_cells();
  const double res = cfg().map.resolution;
  const r2d::ElevationGrid mound = grid_of([&](double x, double y) {
    const auto in = [&](double v) {
      const int64_t c = static_cast<int64_t>(std::floor(v / res));
      return c >= -hc && c <= hc;
    };
    return in(x) && in(y) ? 0.10 : 0.0;
  });
  ASSERT_TRUE(td.at(mound, 0.0, 0.0, d));
  EXPECT_NEAR(d[3], 0.10, 1e-6);
}

// On random ground the descriptors equal a direct transcription of their
// definitions, and ground never seen is neither counted nor filled in.
TEST(TerrainDescriptors, EqualADirectTranscriptionOnRandomGround) {
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0, 0.02);
  std::uniform_real_distribution<double> u(0, 1);
  const double res = cfg().map.resolution;
  std::map<std::pair<int64_t, int64_t>, double> h;
  auto height = [&](int64_t gx, int64_t gy) {
    auto it = h.find({gx, gy});
    if (it == h.end()) it = h.emplace(std::make_pair(gx, gy), g(rng)).first;
    return it->second;
  };
  auto known = [&](int64_t gx, int64_t gy) {
    return ((gx * 7919 + gy * 104729) % 10 + 10) % 10 > 1;
  };
  const r2d::ElevationGrid grid = grid_of(
      [&](double x, double y) {
        return height(static_cast<int64_t>(std::floor(x / res)),
                      static_cast<int64_t>(std::floor(y / res)));
      },
      2, known);
  const r2d::TerrainDescriptors td(cfg().rover, res);
  const int hc = td.half_cells();
  for (int trial = 0; trial < 5; ++trial) {
    const int64_t cx = static_cast<int64_t>(u(rng) * 20) - 10,
                  cy = static_cast<int64_t>(u(rng) * 20) - 10;
    double d[r2d::kTerrainDescriptors];
    ASSERT_TRUE(td.at_cell(grid, cx, cy, d));
    auto z = [&](int64_t gx, int64_t gy, double* v) {
      if (!known(gx, gy)) return false;
      *v = static_cast<float>(height(gx, gy));  // the grid stores floats
      return true;
    };
    // Plane by Eigen least squares over the known window cells.
    std::vector<Eigen::Vector3d> rows;
    std::vector<double> zs;
    double step = 0, tex = 0, ntex = 0, ring = 0, nring = 0;
    for (int dv = -2 * hc; dv <= 2 * hc; ++dv) {
      for (int du = -2 * hc; du <= 2 * hc; ++du) {
        double v;
        if (!z(cx + du, cy + dv, &v)) continue;
        if (std::abs(du) > hc || std::abs(dv) > hc) {
          ring += v;
          nring += 1;
          continue;
        }
        rows.emplace_back(1.0, du, dv);
        zs.push_back(v);
        double w;
        if (du < hc && z(cx + du + 1, cy + dv, &w)) step = std::max(step, std::fabs(w - v));
        if (dv < hc && z(cx + du, cy + dv + 1, &w)) step = std::max(step, std::fabs(w - v));
        double s = 0;
        int k = 0;
        for (int ev = -1; ev <= 1; ++ev)
          for (int eu = -1; eu <= 1; ++eu)
            if ((eu || ev) && z(cx + du + eu, cy + dv + ev, &w)) s += w, ++k;
        if (k) tex += (v - s / k) * (v - s / k), ntex += 1;
      }
    }
    Eigen::MatrixXd A(rows.size(), 3);
    Eigen::VectorXd b(rows.size());
    double mean = 0;
    for (size_t i = 0; i < rows.size(); ++i) {
      A.row(i) = rows[i].transpose();
      b[i] = zs[i];
      mean += zs[i];
    }
    mean /= static_cast<double>(zs.size());
    const Eigen::VectorXd coef = A.colPivHouseholderQr().solve(b);
    const double rms = std::sqrt((A * coef - b).squaredNorm() / static_cast<double>(zs.size()));
    EXPECT_NEAR(d[0], rms, 1e-6);
    EXPECT_NEAR(d[1], std::sqrt(tex / ntex), 1e-9);
    EXPECT_NEAR(d[2], step, 1e-9);
    EXPECT_NEAR(d[3], mean - ring / nring, 1e-9);
    EXPECT_NEAR(d[4], std::log1p(2.0), 1e-9);
  }
  // A window mostly unseen has no descriptors.
  const r2d::ElevationGrid sparse = grid_of([](double, double) { return 0.0; }, 1,
                                            [](int64_t gx, int64_t) { return gx % 5 == 0; });
  double d[r2d::kTerrainDescriptors];
  EXPECT_FALSE(td.at(sparse, 0.0, 0.0, d));
}
