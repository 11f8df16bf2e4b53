// The onboard region against the trainer's per-state path: at published
// nodes, the region's rigid and R2D-TTE estimates equal RigidPredictor +
// R2dTte at the node's state; nodes that stay in view as the region moves
// are reused, not recomputed, and still equal a fresh computation; no model
// means rigid-only estimates, flagged; nothing allocates after start-up.
#include <gtest/gtest.h>

#include <cmath>

#include "core/experience/experience_memory.hpp"
#include "core/kinematics/rigid_predictor.hpp"
#include "core/traversability_region.hpp"
#include "support/alloc_counter.hpp"
#include "support/default_config.hpp"
#include "support/fractal_terrain.hpp"
#include "support/small_model.hpp"

namespace {

constexpr auto& cfg = r2d::test::default_config;

r2d::ElevationGrid terrain() { return r2d::test::fractal_terrain(cfg()); }

void expect_node_matches(const r2d::TraversabilityRegion& reg, int h, int r, int c,
                         r2d::RigidPredictor& pred, r2d::R2dTte* tte, const r2d::ElevationGrid& g) {
  const double res = cfg().map.resolution * cfg().traversability.publish_stride;
  const double x = reg.pub_origin_x() + c * res + 0.5 * cfg().map.resolution;
  const double y = reg.pub_origin_y() + r * res + 0.5 * cfg().map.resolution;
  const double yaw = h * 2 * M_PI / reg.pub_headings();
  r2d::RigidFeatures rf;
  pred.at(g, x, y, yaw, &rf);
  const r2d::NodeEstimate& e = reg.at(h, r, c);
  if (!rf.dem.valid || rf.gp.samples == 0) {
    EXPECT_EQ(e.status, r2d::kNodeUnknown);
    return;
  }
  ASSERT_NE(e.status, r2d::kNodeUnknown) << h << "," << r << "," << c;
  for (int a = 0; a < 4; ++a) EXPECT_NEAR(e.rigid[a], rf.gp.mean[a], 2e-6);
  if (!tte) {
    EXPECT_EQ(e.status, r2d::kNodeRigidOnly);
    for (int a = 0; a < 4; ++a) EXPECT_EQ(e.deform[a], e.rigid[a]);
    return;
  }
  r2d::R2dPrediction p;
  tte->predict(rf, true, &p);
  if (!p.valid) {
    EXPECT_EQ(e.status, r2d::kNodeRigidOnly);
    return;
  }
  EXPECT_EQ(e.status, r2d::kNodeOk);
  for (int a = 0; a < 4; ++a) {
    // The region's curvature runs on float fields.
    EXPECT_NEAR(e.deform[a], p.deform[a], 1e-3 * (1 + std::fabs(p.deform[a])));
    EXPECT_NEAR(e.deform_sd[a], p.deform_sd[a], 1e-3 * p.deform_sd[a] + 1e-6);
  }
  EXPECT_NEAR(e.p_deform, p.p_deform, 1e-3);
}

}  // namespace

TEST(TraversabilityRegion, EqualsThePerStatePathAndReusesWhatStaysInView) {
  const r2d::ElevationGrid g = terrain();
  const r2d::R2dModel m = r2d::test::small_model(1, cfg());
  r2d::TraversabilityRegion reg(cfg(), m.rigid.params, &m);
  r2d::RigidPredictor pred(cfg(), m.rigid.params);
  r2d::R2dTte tte(m);
  reg.refresh(g, 0.0, 0.0, 0.0, 1000, false);
  ASSERT_TRUE(reg.valid());
  EXPECT_EQ(reg.last_stats().r2d_reused, 0);
  EXPECT_GT(reg.last_stats().r2d_evaluated, 1000);
  EXPECT_GT(reg.last_stats().gp_partial, 0);
  for (int h : {0, 3, 9}) {
    for (int r = 1; r < reg.pub_rows() - 1; r += 7) {
      for (int c = 1; c < reg.pub_cols() - 1; c += 5)
        expect_node_matches(reg, h, r, c, pred, &tte, g);
    }
  }
  // Moving 0.5 m along x: most published nodes stay in view and are reused.
  r2d::test::arm_alloc_counter();
  reg.refresh(g, 0.5, 0.0, 0.0, 2000, false);
  r2d::NodeEstimate e;
  const bool inside = reg.lookup(3.0, -0.8, 0.1, &e);
  EXPECT_EQ(r2d::test::disarm_alloc_counter(), 0);
  EXPECT_TRUE(inside);
  EXPECT_GT(reg.last_stats().r2d_reused, reg.last_stats().r2d_evaluated);
  for (int h : {0, 5}) {
    for (int r = 1; r < reg.pub_rows() - 1; r += 6) {
      for (int c = 1; c < reg.pub_cols() - 1; c += 4)
        expect_node_matches(reg, h, r, c, pred, &tte, g);
    }
  }
  EXPECT_FALSE(reg.lookup(40.0, 0.0, 0.0, &e));
  EXPECT_EQ(e.status, r2d::kNodeUnknown);
  // Stale input: flagged, not hidden.
  reg.refresh(g, 0.5, 0.0, 0.0, 3000, true);
  ASSERT_TRUE(reg.lookup(3.0, -0.8, 0.1, &e));
  EXPECT_EQ(e.status, r2d::kNodeStale);
}

TEST(TraversabilityRegion, WithoutAModelEstimatesAreRigidOnly) {
  const r2d::ElevationGrid g = terrain();
  const r2d::R2dModel m = r2d::test::small_model(2, cfg());
  r2d::TraversabilityRegion reg(cfg(), m.rigid.params, nullptr);
  r2d::RigidPredictor pred(cfg(), m.rigid.params);
  reg.refresh(g, 0.0, 0.0, 0.0, 1000, false);
  EXPECT_FALSE(reg.has_model());
  EXPECT_EQ(reg.last_stats().r2d_evaluated, 0);
  for (int r = 2; r < reg.pub_rows() - 2; r += 9)
    for (int c = 2; c < reg.pub_cols() - 2; c += 9)
      expect_node_matches(reg, 2, r, c, pred, nullptr, g);
}

// New depth mostly refines heights a little: nodes whose R2D-TTE inputs moved
// less than traversability.reuse_tolerance keep their correction on top of
// the fresh rigid mean, and stay far within their sigma of a fresh
// evaluation.
TEST(TraversabilityRegion, SmallMapChangesReuseTheCorrectionWithinTolerance) {
  const r2d::ElevationGrid g = r2d::test::fractal_terrain(cfg(), 0.06);
  const r2d::ElevationGrid g2 = r2d::test::fractal_terrain(cfg(), 0.0603);  // 0.5 % taller relief
  const r2d::R2dModel m = r2d::test::small_model(1, cfg());
  r2d::TraversabilityRegion reg(cfg(), m.rigid.params, &m), fresh(cfg(), m.rigid.params, &m);
  reg.refresh(g, 0.0, 0.0, 0.0, 1000, false);
  const long long first = reg.last_stats().r2d_evaluated;
  reg.refresh(g2, 0.0, 0.0, 0.0, 2000, false);
  fresh.refresh(g2, 0.0, 0.0, 0.0, 2000, false);
  EXPECT_LT(reg.last_stats().r2d_evaluated, first / 5);
  EXPECT_GT(reg.last_stats().r2d_reused, first / 2);
  double worst = 0, rigid_diff = 0;
  long long nodes = 0;
  for (int h = 0; h < reg.pub_headings(); h += 2) {
    for (int r = 0; r < reg.pub_rows(); ++r) {
      for (int c = 0; c < reg.pub_cols(); ++c) {
        const r2d::NodeEstimate &a = reg.at(h, r, c), &b = fresh.at(h, r, c);
        ASSERT_EQ(a.status, b.status);
        if (a.status != r2d::kNodeOk) continue;
        ++nodes;
        for (int k = 0; k < 4; ++k) {
          rigid_diff =
              std::max(rigid_diff, static_cast<double>(std::fabs(a.rigid[k] - b.rigid[k])));
          worst = std::max(
              worst, static_cast<double>(std::fabs(a.deform[k] - b.deform[k]) / b.deform_sd[k]));
        }
      }
    }
  }
  std::printf(
      "first %lld evaluated; after the change %lld evaluated, %lld reused; worst %.4f sigma over "
      "%lld nodes\n",
      first, reg.last_stats().r2d_evaluated, reg.last_stats().r2d_reused, worst, nodes);
  EXPECT_GT(nodes, 1000);
  EXPECT_EQ(rigid_diff, 0.0);  // the rigid part is always fresh
  EXPECT_LT(worst, 0.05) << "reused estimates moved by " << worst << " sigma";
}

// The rover's experience on top: every published node equals the offline
// node (the same region without experience) conditioned on its own, through
// ExperienceMemory::condition and apply_experience; nodes far from any site
// are untouched; a reused node follows the experience added since; nothing
// allocates.
TEST(TraversabilityRegion, ExperienceConditionsEveryNodeItReachesAndNoOther) {
  const r2d::ElevationGrid g = terrain();
  const r2d::R2dModel m =
      r2d::test::small_model(1, cfg(), 12, r2d::R2dInputSet::kPaper, /*experience=*/true);
  r2d::TraversabilityRegion reg(cfg(), m.rigid.params, &m), plain(cfg(), m.rigid.params, &m);
  const double side = cfg().map.size_cells * cfg().map.resolution;
  r2d::ExperienceMemory mem(m.experience, r2d::ExperienceSpec{}, side);
  r2d::ExperienceMemory probe(m.experience, r2d::ExperienceSpec{}, side);
  mem.recenter(0, 0);
  // A driven strip along y = -0.5 m, heading +x, with a consistent residual.
  int64_t t = 0;
  for (double x = 0.5; x < 2.5; x += 0.03)
    mem.add(x, -0.5, 0.0, ++t, {0.02, -0.01, 0.03, -0.03, 0.4});
  auto check = [&] {
    probe.copy_from(mem);
    long long conditioned = 0, untouched = 0;
    for (int h = 0; h < reg.pub_headings(); ++h) {
      for (int r = 0; r < reg.pub_rows(); ++r) {
        for (int c = 0; c < reg.pub_cols(); ++c) {
          const r2d::NodeEstimate &a = reg.at(h, r, c), &b = plain.at(h, r, c);
          ASSERT_EQ(a.status, b.status);
          if (b.status != r2d::kNodeOk) {
            EXPECT_EQ(a.deform, b.deform);
            continue;
          }
          const double res = reg.pub_resolution();
          const double x = reg.pub_origin_x() + c * res + 0.5 * cfg().map.resolution;
          const double y = reg.pub_origin_y() + r * res + 0.5 * cfg().map.resolution;
          r2d::ExperienceCorrection ec;
          double mean[4], sd[4], pd = b.p_deform;
          for (int k = 0; k < 4; ++k) {
            mean[k] = b.deform[k];
            sd[k] = b.deform_sd[k];
          }
          if (probe.condition(x, y, h * 2 * M_PI / reg.pub_headings(), &ec)) {
            r2d::apply_experience(ec, mean, sd, &pd);
            ++conditioned;
          } else {
            ++untouched;
          }
          for (int k = 0; k < 4; ++k) {
            EXPECT_FLOAT_EQ(a.deform[k], static_cast<float>(mean[k]));
            EXPECT_FLOAT_EQ(a.deform_sd[k], static_cast<float>(sd[k]));
          }
          EXPECT_FLOAT_EQ(a.p_deform, static_cast<float>(pd));
        }
      }
    }
    EXPECT_EQ(conditioned, reg.last_stats().conditioned);
    EXPECT_GT(conditioned, 100);
    EXPECT_GT(untouched, 3 * conditioned);  // strips 2 m long in a 4 m region, one way round
  };
  reg.refresh(g, 0.0, 0.0, 0.0, 1000, false, nullptr, &mem);
  plain.refresh(g, 0.0, 0.0, 0.0, 1000, false);
  check();
  // More experience, the same map: nodes are reused, their conditioning is not.
  for (double x = 0.5; x < 2.5; x += 0.03)
    mem.add(x, 0.3, M_PI / 2, ++t, {-0.02, 0.01, -0.03, 0.03, -0.2});
  r2d::test::arm_alloc_counter();
  reg.refresh(g, 0.0, 0.0, 0.0, 2000, false, nullptr, &mem);
  EXPECT_EQ(r2d::test::disarm_alloc_counter(), 0);
  plain.refresh(g, 0.0, 0.0, 0.0, 2000, false);
  EXPECT_GT(reg.last_stats().r2d_reused, 0);
  check();
}
