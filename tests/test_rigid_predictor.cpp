// The trainer's per-state rigid prediction against the onboard path that
// works on whole heading layers (DemKin::layer -> KinGpVe::refresh ->
// curvature_layer): the same numbers from two code paths.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/kinematics/curvature.hpp"
#include "core/kinematics/dem_kin.hpp"
#include "core/kinematics/rigid_predictor.hpp"
#include "sim/noise.hpp"
#include "support/default_config.hpp"

namespace {

constexpr auto& cfg = r2d::test::default_config;

r2d::KinGpVeParams params() {
  r2d::KinGpVeParams p;
  for (int a = 0; a < r2d::kNumAngles; ++a)
    p.kernel[a] = {0.01 * a, 0.003, 0.2 + 0.05 * a, 0.6, 0.0004};
  return p;
}

// Rough terrain with an unknown patch (a hole in the map).
r2d::ElevationGrid terrain() {
  r2d::ElevationGrid g(0.05, 128);
  g.recenter(0, 0);
  for (int64_t gy = g.origin_gy(); gy < g.origin_gy() + g.size(); ++gy) {
    for (int64_t gx = g.origin_gx(); gx < g.origin_gx() + g.size(); ++gx) {
      const double x = (static_cast<double>(gx) + 0.5) * 0.05,
                   y = (static_cast<double>(gy) + 0.5) * 0.05;
      if (std::hypot(x - 0.4, y + 0.3) < 0.12) continue;
      g.fuse(g.index(gx, gy), static_cast<float>(0.06 * r2d::sim::fractal_noise(5, x, y, 0.8, 3)),
             1e-6f, 1, 3, 3, 1e-8f);
    }
  }
  return g;
}

}  // namespace

TEST(RigidPredictor, EqualsTheLayerPathAtLatticeNodes) {
  const r2d::ElevationGrid g = terrain();
  const r2d::KinGpVeParams p = params();
  r2d::RigidPredictor pred(cfg(), p);
  const int B = cfg().heading_bins, R = 24, C = 24;
  const int64_t gx0 = -12, gy0 = -12;
  const size_t layer = static_cast<size_t>(R) * C, n = layer * B;
  // The onboard path: every heading layer of the region.
  const r2d::DemKin dem(cfg().rover, 0.05);
  std::vector<r2d::DemKinResult> d(layer);
  std::array<std::vector<float>, 4> f, mean;
  for (auto& v : f) v.resize(n);
  for (auto& v : mean) v.resize(n);
  std::vector<uint8_t> valid(n), support(n);
  for (int b = 0; b < B; ++b) {
    dem.layer(g, gx0, gy0, R, C, b * 2 * M_PI / B, d.data());
    for (size_t i = 0; i < layer; ++i) {
      const auto a4 = r2d::angles_of(d[i]);
      for (int a = 0; a < 4; ++a) f[a][b * layer + i] = static_cast<float>(a4[a]);
      valid[b * layer + i] = d[i].valid;
    }
  }
  r2d::KinGpVe gp(p, 0.05, B);
  r2d::LatticeIn in{R, C, B, {f[0].data(), f[1].data(), f[2].data(), f[3].data()}, valid.data()};
  r2d::LatticeOut out{
      {mean[0].data(), mean[1].data(), mean[2].data(), mean[3].data()}, {}, support.data()};
  r2d::RefreshStats st;
  gp.refresh(in, out, &st);
  EXPECT_GT(st.partial, 0);  // the hole shows
  EXPECT_GT(st.full, 0);
  std::vector<float> curv(layer);
  std::vector<uint8_t> curv_ok(layer);
  int compared = 0, curv_compared = 0;
  for (int b : {0, 5, 17, 31}) {
    for (int a = 0; a < 4; ++a) {
      // Curvature of the refreshed field of this layer.
      std::vector<uint8_t> ok(layer);
      for (size_t i = 0; i < layer; ++i) ok[i] = support[b * layer + i] != r2d::kSupportNone;
      r2d::curvature_layer(mean[a].data() + b * layer, ok.data(), R, C, curv.data(),
                           curv_ok.data());
      for (int r = 3; r < R - 3; r += 2) {
        for (int c = 3; c < C - 3; c += 3) {
          const double x = (static_cast<double>(gx0 + c) + 0.5) * 0.05;
          const double y = (static_cast<double>(gy0 + r) + 0.5) * 0.05;
          r2d::RigidFeatures rf;
          pred.at(g, x, y, b * 2 * M_PI / B, &rf);
          ASSERT_EQ(rf.bin, b);
          const size_t node = b * layer + static_cast<size_t>(r) * C + c;
          // DEM-Kin at the node itself is the layer's.
          EXPECT_EQ(rf.dem.valid, valid[node] != 0);
          if (support[node] == r2d::kSupportNone) {
            EXPECT_EQ(rf.gp.samples, 0);
            continue;
          }
          EXPECT_NEAR(rf.gp.mean[a], mean[a][node], 2e-6);
          ++compared;
          const size_t k = static_cast<size_t>(r) * C + c;
          EXPECT_EQ(rf.curv_valid, curv_ok[k] != 0);
          if (rf.curv_valid && curv_ok[k]) {
            // The layer path runs on float fields: compare relative to size.
            EXPECT_NEAR(rf.curv[a], curv[k], 2e-3 * (1 + std::fabs(curv[k])));
            ++curv_compared;
          }
        }
      }
    }
  }
  EXPECT_GT(compared, 300);
  EXPECT_GT(curv_compared, 250);
}

TEST(RigidPredictor, WithoutAKernelOnlyDemKin) {
  const r2d::ElevationGrid g = terrain();
  r2d::RigidPredictor pred(cfg(), std::nullopt);
  r2d::RigidFeatures rf;
  pred.at(g, 0.1, 0.2, 0.3, &rf);
  EXPECT_TRUE(rf.dem.valid);
  EXPECT_EQ(rf.gp.samples, 0);
  EXPECT_FALSE(rf.curv_valid);
}

TEST(RigidPredictor, BinsRoundToTheNearestHeading) {
  r2d::RigidPredictor pred(cfg(), std::nullopt);
  const double w = 2 * M_PI / cfg().heading_bins;
  EXPECT_EQ(pred.bin_of(0.0), 0);
  EXPECT_EQ(pred.bin_of(0.49 * w), 0);
  EXPECT_EQ(pred.bin_of(0.51 * w), 1);
  EXPECT_EQ(pred.bin_of(-0.51 * w), cfg().heading_bins - 1);
  EXPECT_EQ(pred.bin_of(M_PI), cfg().heading_bins / 2);
  EXPECT_EQ(pred.bin_of(-M_PI), cfg().heading_bins / 2);
}

// The gradient of each angle's DEM-Kin field, which the σ model scales by
// the position error: on a parabolic trough z = κ x² / 2 crossed along x the
// chassis pitches with the chord of its wheels, whose slope changes by κ per
// metre (a parabola's chords all do), and nothing changes along y or in
// roll. The same with and without a kernel (the trainer's two passes).
// The chord is that of the wheels' contact points under their axles: the
// flat patch's (a rim meets the cells beside the axle on the trough's
// walls and lifts the outer wheels a little more).
TEST(RigidPredictor, FieldGradientOnATroughIsItsCurvature) {
  const double kappa = 0.4;
  r2d::Config c = cfg();
  c.rover.contact = r2d::WheelContact::kPatch;
  r2d::ElevationGrid g(0.05, 128);
  g.recenter(0, 0);
  for (int64_t gy = g.origin_gy(); gy < g.origin_gy() + g.size(); ++gy)
    for (int64_t gx = g.origin_gx(); gx < g.origin_gx() + g.size(); ++gx) {
      const double x = (static_cast<double>(gx) + 0.5) * 0.05;
      g.fuse(g.index(gx, gy), static_cast<float>(0.5 * kappa * x * x), 1e-6f, 1, 3, 3, 1e-8f);
    }
  r2d::RigidPredictor with(c, params()), without(c, std::nullopt);
  for (double x : {-0.3, 0.0, 0.45}) {
    r2d::RigidFeatures a, b;
    with.at(g, x + 0.025, 0.025, 0.0, &a);
    without.at(g, x + 0.025, 0.025, 0.0, &b);
    for (int k = 0; k < r2d::kNumAngles; ++k) EXPECT_DOUBLE_EQ(a.grad2[k], b.grad2[k]);
    EXPECT_NEAR(std::sqrt(a.grad2[1]), kappa, 0.1 * kappa) << x;
    EXPECT_LT(a.grad2[0], 1e-6) << x;
  }
}
