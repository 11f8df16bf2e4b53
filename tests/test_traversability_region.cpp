// The onboard region against the trainer's per-state path: at published
// nodes, the region's rigid and R2D-TTE estimates equal RigidPredictor +
// R2dTte at the node's state; nodes that stay in view as the region moves
// are kept, not recomputed, and still equal a fresh computation; an
// incremental refresh equals, bit for bit, a refresh from scratch after the
// map changed, the region moved, the map shifted and the model changed; no
// model means rigid-only estimates, flagged; nothing allocates after
// start-up.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "core/experience/experience_memory.hpp"
#include "core/kinematics/rigid_predictor.hpp"
#include "core/traversability_region.hpp"
#include "support/alloc_counter.hpp"
#include "support/default_config.hpp"
#include "support/fractal_terrain.hpp"
#include "support/painted_colour.hpp"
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
  // Moving 0.5 m along x: most published nodes stay in view and are kept.
  r2d::test::arm_alloc_counter();
  reg.refresh(g, 0.5, 0.0, 0.0, 2000, false);
  r2d::NodeEstimate e;
  const bool inside = reg.lookup(3.0, -0.8, 0.1, &e);
  EXPECT_EQ(r2d::test::disarm_alloc_counter(), 0);
  EXPECT_TRUE(inside);
  const long long nodes =
      static_cast<long long>(reg.pub_rows()) * reg.pub_cols() * reg.pub_headings();
  EXPECT_FALSE(reg.last_stats().full);
  EXPECT_LT(reg.last_stats().r2d_estimated, nodes / 5);  // 10 of 120 columns entered
  EXPECT_LT(reg.last_stats().dem_kin, 120 * 120 * 32 / 8);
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

// With a kernel whose σ carries the map under the wheels, a node's rigid σ
// is the per-state path's (RigidPredictor, rigid_var) at the node's state,
// and wider than the GP's alone wherever the footprints are rough.
TEST(TraversabilityRegion, RigidSigmaCarriesTheMapUnderTheWheelsAsThePerStatePathDoes) {
  const r2d::ElevationGrid g = terrain();
  r2d::R2dModel m = r2d::test::small_model(1, cfg());
  for (auto& k : m.rigid.params.kernel) {
    k.sd_var = 0.5 * k.noise_var;
    k.map_gain = 2;
    k.footprint_gain = 3;
    k.pose_gain = 1e-3;
  }
  r2d::TraversabilityRegion reg(cfg(), m.rigid.params, &m);
  r2d::RigidPredictor pred(cfg(), m.rigid.params);
  r2d::R2dTte tte(m);
  reg.refresh(g, 0.0, 0.0, 0.0, 1000, false);
  ASSERT_TRUE(reg.valid());
  const double res = cfg().map.resolution * cfg().traversability.publish_stride;
  int checked = 0, wider = 0;
  for (int h : {0, 5, 11})
    for (int r = 1; r < reg.pub_rows() - 1; r += 9)
      for (int c = 1; c < reg.pub_cols() - 1; c += 7) {
        const double x = reg.pub_origin_x() + c * res + 0.5 * cfg().map.resolution;
        const double y = reg.pub_origin_y() + r * res + 0.5 * cfg().map.resolution;
        r2d::RigidFeatures rf;
        pred.at(g, x, y, h * 2 * M_PI / reg.pub_headings(), &rf);
        const r2d::NodeEstimate& e = reg.at(h, r, c);
        if (!rf.dem.valid || rf.gp.samples == 0 || e.status == r2d::kNodeUnknown) continue;
        for (int a = 0; a < 4; ++a) {
          const auto& k = m.rigid.params.kernel[a];
          const double want = std::sqrt(r2d::rigid_var(k, rf, a));
          EXPECT_NEAR(e.rigid_sd[a], want, 1e-5 * want) << h << "," << r << "," << c;
          wider += e.rigid_sd[a] > 1.01 * std::sqrt(rf.gp.var[a] + k.base_var());
          EXPECT_GT(rf.grad2[a], 0);
        }
        expect_node_matches(reg, h, r, c, pred, &tte, g);  // R2D-TTE's σ rests on it
        ++checked;
      }
  EXPECT_GT(checked, 100);
  EXPECT_GT(wider, checked);  // most nodes, on fractal relief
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

// A query between nodes: at a node the interpolation is that node; halfway
// between two nodes (in x, in y, in heading) it is their mean, and σ a
// mixture's of the two; an unknown node drops out; outside the
// region and where the nearest node is unknown it is unknown, as lookup().
TEST(TraversabilityRegion, InterpolationIsTheNodeAtANodeAndTheMeanHalfwayBetweenTwo) {
  const r2d::ElevationGrid g = terrain();
  const r2d::R2dModel m = r2d::test::small_model(1, cfg());
  r2d::TraversabilityRegion reg(cfg(), m.rigid.params, &m);
  reg.refresh(g, 0.0, 0.0, 0.0, 1000, false);
  const double pres = reg.pub_resolution(), half = 0.5 * cfg().map.resolution;
  const double bw = 2 * M_PI / reg.pub_headings();
  auto node_x = [&](double c) { return reg.pub_origin_x() + c * pres + half; };
  auto node_y = [&](double r) { return reg.pub_origin_y() + r * pres + half; };
  int nodes = 0, pairs = 0, dropped = 0;
  for (int h = 0; h < reg.pub_headings(); h += 5)
    for (int r = 1; r < reg.pub_rows() - 1; r += 7)
      for (int c = 1; c < reg.pub_cols() - 1; c += 6) {
        const r2d::NodeEstimate& n = reg.at(h, r, c);
        r2d::NodeEstimate e;
        const bool known = reg.interpolate(node_x(c), node_y(r), h * bw, &e);
        ASSERT_EQ(known, n.status != r2d::kNodeUnknown);
        if (!known) {
          EXPECT_EQ(e.status, r2d::kNodeUnknown);
          continue;
        }
        ++nodes;
        for (int a = 0; a < 4; ++a) {
          EXPECT_NEAR(e.rigid[a], n.rigid[a], 1e-6);
          EXPECT_NEAR(e.deform_sd[a], n.deform_sd[a], 1e-6);
        }
        EXPECT_NEAR(e.p_deform, n.p_deform, 1e-6);
        EXPECT_EQ(e.status, n.status);
        // Halfway to the next node along x, along y and in heading (the
        // next heading of the last is the first).
        const int hn = (h + 1) % reg.pub_headings();
        const r2d::NodeEstimate* other[3] = {&reg.at(h, r, c + 1), &reg.at(h, r + 1, c),
                                             &reg.at(hn, r, c)};
        const double qx[3] = {node_x(c + 0.5), node_x(c), node_x(c)};
        const double qy[3] = {node_y(r), node_y(r + 0.5), node_y(r)};
        // A little short of halfway, so that the nearest node is (h, r, c).
        const double qh[3] = {h * bw, h * bw, (h + 0.499) * bw};
        const double t[3] = {0.5, 0.5, 0.499};
        for (int k = 0; k < 3; ++k) {
          const double dx = k == 0 ? -1e-7 : 0, dy = k == 1 ? -1e-7 : 0;
          ASSERT_TRUE(reg.interpolate(qx[k] + dx, qy[k] + dy, qh[k], &e));
          const r2d::NodeEstimate& o = *other[k];
          if (o.status == r2d::kNodeUnknown) {
            ++dropped;
            for (int a = 0; a < 4; ++a) EXPECT_NEAR(e.deform[a], n.deform[a], 1e-6);
            continue;
          }
          ++pairs;
          for (int a = 0; a < 4; ++a) {
            EXPECT_NEAR(e.rigid[a], (1 - t[k]) * n.rigid[a] + t[k] * o.rigid[a], 2e-6) << k;
            EXPECT_NEAR(e.deform[a], (1 - t[k]) * n.deform[a] + t[k] * o.deform[a], 2e-6) << k;
            const double spread = std::pow(n.deform[a] - o.deform[a], 2);
            const double v = (1 - t[k]) * n.deform_sd[a] * n.deform_sd[a] +
                             t[k] * o.deform_sd[a] * o.deform_sd[a] + t[k] * (1 - t[k]) * spread;
            EXPECT_NEAR(e.deform_sd[a], std::sqrt(v), 2e-6) << k;
          }
          EXPECT_NEAR(e.p_deform, (1 - t[k]) * n.p_deform + t[k] * o.p_deform, 2e-6) << k;
        }
      }
  EXPECT_GT(nodes, 300);
  EXPECT_GT(pairs, 900);
  EXPECT_GT(dropped, 0);  // the fractal terrain's shadow
  r2d::NodeEstimate e;
  EXPECT_FALSE(reg.interpolate(40.0, 0.0, 0.0, &e));
  EXPECT_EQ(e.status, r2d::kNodeUnknown);
  // Headings a turn or many apart are the same heading.
  r2d::NodeEstimate a, b;
  ASSERT_TRUE(reg.interpolate(node_x(20.3), node_y(30.6), 0.4, &a));
  ASSERT_TRUE(reg.interpolate(node_x(20.3), node_y(30.6), 0.4 + 2 * M_PI * 1000, &b));
  for (int q = 0; q < 4; ++q) EXPECT_NEAR(a.deform[q], b.deform[q], 1e-4);
}

// The interpolated answer against the per-state path evaluated at the pose
// itself (DEM-Kin and Kin-GP-VE at the exact (x, y, yaw), R2D-TTE on its
// inputs): at poses drawn uniformly over the region's interior, its error is
// bounded, smaller than the nearest node's, and within twice the σ it
// reports at 98 % of poses or more.
TEST(TraversabilityRegion,
     InterpolationErrorAgainstTheStateItselfIsBoundedAndBelowTheNearestNodes) {
  const r2d::ElevationGrid g = terrain();
  const r2d::R2dModel m = r2d::test::small_model(1, cfg());
  r2d::TraversabilityRegion reg(cfg(), m.rigid.params, &m);
  r2d::RigidPredictor pred(cfg(), m.rigid.params);
  r2d::R2dTte tte(m);
  reg.refresh(g, 0.0, 0.0, 0.0, 1000, false);
  const double pres = reg.pub_resolution();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> across(2 * pres, (reg.pub_rows() - 3) * pres);
  std::uniform_real_distribution<double> heading(-M_PI, M_PI);
  // Per angle: squared errors of the interpolation and the nearest node,
  // rigid and deformable, and the interpolation's worst.
  std::array<double, 4> ri{}, rn{}, di{}, dn{}, worst{}, sd2{};
  // Errors beyond 2σ of the answer: interpolated, and the nearest node's
  // error against that node's own σ.
  std::array<int, 4> out_i{}, out_n{};
  int n = 0;
  for (int i = 0; i < 3000; ++i) {
    const double x = reg.pub_origin_x() + across(rng), y = reg.pub_origin_y() + across(rng);
    const double yaw = heading(rng);
    r2d::NodeEstimate in, near;
    if (!reg.interpolate(x, y, yaw, &in) || in.status != r2d::kNodeOk) continue;
    ASSERT_TRUE(reg.lookup(x, y, yaw, &near));
    r2d::RigidFeatures rf;
    pred.at(g, x, y, yaw, &rf);
    r2d::R2dPrediction p;
    if (!rf.dem.valid || rf.gp.samples == 0) continue;
    tte.predict(rf, true, &p);
    if (!p.valid) continue;
    ++n;
    for (int a = 0; a < 4; ++a) {
      const double e = in.rigid[a] - rf.gp.mean[a];
      ri[a] += e * e;
      rn[a] += std::pow(near.rigid[a] - rf.gp.mean[a], 2);
      di[a] += std::pow(in.deform[a] - p.deform[a], 2);
      dn[a] += std::pow(near.deform[a] - p.deform[a], 2);
      worst[a] = std::max(worst[a], std::fabs(in.deform[a] - p.deform[a]));
      sd2[a] += static_cast<double>(in.deform_sd[a]) * in.deform_sd[a];
      out_i[a] += std::fabs(in.deform[a] - p.deform[a]) > 2 * in.deform_sd[a];
      out_n[a] += std::fabs(near.deform[a] - p.deform[a]) > 2 * near.deform_sd[a];
    }
  }
  ASSERT_GT(n, 1500);
  std::printf("%d of 3000 poses with an R2D-TTE answer and a per-state prediction\n", n);
  const char* names[4] = {"roll", "pitch", "bogie_left", "bogie_right"};
  for (int a = 0; a < 4; ++a) {
    const double rms_ri = std::sqrt(ri[a] / n), rms_rn = std::sqrt(rn[a] / n);
    const double rms_di = std::sqrt(di[a] / n), rms_dn = std::sqrt(dn[a] / n);
    const double sd = std::sqrt(sd2[a] / n);
    std::printf(
        "%-11s rigid RMSE %.2f (nearest %.2f) deform %.2f (nearest %.2f) worst %.2f deg; "
        "RMS sigma %.2f deg; beyond 2 sigma %.1f %% (nearest %.1f %%)\n",
        names[a], rms_ri * 180 / M_PI, rms_rn * 180 / M_PI, rms_di * 180 / M_PI,
        rms_dn * 180 / M_PI, worst[a] * 180 / M_PI, sd * 180 / M_PI, 100.0 * out_i[a] / n,
        100.0 * out_n[a] / n);
    EXPECT_LT(rms_ri, 0.6 * rms_rn) << names[a];
    EXPECT_LT(rms_di, 0.6 * rms_dn) << names[a];
    EXPECT_LT(worst[a], 3 * M_PI / 180) << names[a];
    // The answer's σ covers its own error between the nodes.
    EXPECT_LT(out_i[a], n / 50) << names[a];
  }
}

// New depth mostly refines heights a little: nodes whose R2D-TTE inputs moved
// less than traversability.reuse_tolerance keep their correction on top of
// the fresh rigid mean, and stay far within their sigma of a fresh
// evaluation.
TEST(TraversabilityRegion, SmallMapChangesReuseTheCorrectionWithinTolerance) {
  const r2d::ElevationGrid g = r2d::test::fractal_terrain(cfg(), 0.06);
  const r2d::ElevationGrid g2 = r2d::test::fractal_terrain(cfg(), 0.0603);  // 0.5 % taller relief
  const r2d::R2dModel m = r2d::test::small_model(1, cfg());
  r2d::Config exact = cfg();
  exact.traversability.height_tolerance = 0;  // every cell is taken: reuse is what is tested
  r2d::TraversabilityRegion reg(exact, m.rigid.params, &m), fresh(exact, m.rigid.params, &m);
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
  EXPECT_EQ(reg.last_stats().r2d_estimated, 0);  // the map did not change
  check();
}

namespace {

// Every published node of two regions over the same lattice, bit for bit.
long long expect_same_nodes(const r2d::TraversabilityRegion& a, const r2d::TraversabilityRegion& b,
                            const char* when) {
  EXPECT_EQ(a.pub_origin_x(), b.pub_origin_x()) << when;
  EXPECT_EQ(a.pub_origin_y(), b.pub_origin_y()) << when;
  long long differ = 0, known = 0;
  for (int h = 0; h < a.pub_headings(); ++h)
    for (int r = 0; r < a.pub_rows(); ++r)
      for (int c = 0; c < a.pub_cols(); ++c) {
        const r2d::NodeEstimate &x = a.at(h, r, c), &y = b.at(h, r, c);
        bool same = x.status == y.status && x.rigid == y.rigid && x.rigid_sd == y.rigid_sd &&
                    x.deform == y.deform && x.deform_sd == y.deform_sd &&
                    x.p_deform == y.p_deform && x.color == y.color;
        if (x.status != r2d::kNodeUnknown) {
          // What a verdict reads besides: the rocker and the belly's clearance.
          const r2d::PoseGeometry gx = a.node_geometry(h, r, c), gy = b.node_geometry(h, r, c);
          same &= gx.rocker == gy.rocker && gx.clearance == gy.clearance;
        }
        known += x.status != r2d::kNodeUnknown;
        if (!same && ++differ <= 3)
          ADD_FAILURE() << when << ": node (" << h << ", " << r << ", " << c << ") differs: status "
                        << int(x.status) << "/" << int(y.status) << ", roll " << x.deform[0] << "/"
                        << y.deform[0] << ", rigid pitch " << x.rigid[1] << "/" << y.rigid[1];
      }
  EXPECT_EQ(differ, 0) << when;
  return known;
}

// Heights of a 5 x 5-cell patch raised by dz (a rock that shifted), a
// patch forgotten (unknown) and one seen for the first time.
void disturb(r2d::ElevationGrid* g, double x, double y, float dz) {
  for (int dy = -2; dy <= 2; ++dy)
    for (int dx = -2; dx <= 2; ++dx) {
      const size_t i = g->index(g->gx_of(x) + dx, g->gy_of(y) + dy);
      const float h = g->known(i) ? g->height(i) : 0.f;
      g->fuse(i, h + dz, 1e-8f, 5, 1e9f, 3, 1e-9f);
    }
}

}  // namespace

// The incremental refresh against a refresh from scratch on the same map:
// the same bits at every published node after the map changed in a few
// cells, the region moved (10 cm, then diagonally and turning), the grid
// shifted under it, and the model changed - and each of those recomputed
// only part of the region.
TEST(TraversabilityRegion, IncrementalRefreshEqualsARefreshFromScratch) {
  r2d::Config c = cfg();
  c.traversability.height_tolerance = 0;
  c.traversability.reuse_tolerance = 0;
  r2d::ElevationGrid g = terrain();
  const r2d::R2dModel m = r2d::test::small_model(1, c);
  // The second model's kernel also carries the map's σ (kept per pose).
  r2d::R2dModel m2 = r2d::test::small_model(3, c);
  for (auto& k : m2.rigid.params.kernel) {
    k.map_gain = 1.5;
    k.footprint_gain = 2;
    k.pose_gain = 2e-3;
  }
  r2d::TraversabilityRegion inc(c, m.rigid.params, &m);
  auto against_scratch = [&](const r2d::R2dModel& model, double x, double y, double yaw,
                             const char* when) {
    r2d::TraversabilityRegion scratch(c, model.rigid.params, &model);
    ASSERT_TRUE(scratch.refresh(g, x, y, yaw, 1, false));
    EXPECT_GT(expect_same_nodes(inc, scratch, when), 10000) << when;
  };
  const long long all_poses = 120LL * 120 * 32;
  ASSERT_TRUE(inc.refresh(g, 0.0, 0.0, 0.0, 1, false));
  EXPECT_TRUE(inc.last_stats().full);
  against_scratch(m, 0.0, 0.0, 0.0, "first refresh");

  disturb(&g, 2.3, -0.4, 0.04f);
  ASSERT_TRUE(inc.refresh(g, 0.0, 0.0, 0.0, 1, false));
  EXPECT_FALSE(inc.last_stats().full);
  EXPECT_EQ(inc.last_stats().cells_taken, 25);
  EXPECT_LT(inc.last_stats().dem_kin, all_poses / 20);
  EXPECT_GT(inc.last_stats().dem_kin, 0);
  EXPECT_LT(inc.last_stats().r2d_estimated, 54000 / 10);
  against_scratch(m, 0.0, 0.0, 0.0, "after a rock moved");

  ASSERT_TRUE(inc.refresh(g, 0.1, 0.0, 0.0, 1, false));
  EXPECT_LT(inc.last_stats().dem_kin, all_poses / 10);
  against_scratch(m, 0.1, 0.0, 0.0, "after moving 10 cm");

  disturb(&g, 1.5, 1.0, -0.03f);
  ASSERT_TRUE(inc.refresh(g, 0.35, 0.22, 0.3, 1, false));
  against_scratch(m, 0.35, 0.22, 0.3, "after moving diagonally and turning, the map changed");
  ASSERT_TRUE(inc.refresh(g, 0.2, 0.1, 0.25, 1, false));
  against_scratch(m, 0.2, 0.1, 0.25, "after backing up");
  ASSERT_TRUE(inc.refresh(g, -1.6, 0.9, 0.1, 1, false));
  against_scratch(m, -1.6, 0.9, 0.1, "after a 2 m jump");
  ASSERT_TRUE(inc.refresh(g, 0.35, 0.22, 0.3, 1, false));
  against_scratch(m, 0.35, 0.22, 0.3, "after jumping back");

  // The grid recentred under the region (cells entering are cleared), and
  // new ground seen there.
  g.recenter(1.2, -0.6);
  disturb(&g, 4.6, -1.0, 0.02f);
  ASSERT_TRUE(inc.refresh(g, 0.5, 0.3, 0.3, 1, false));
  against_scratch(m, 0.5, 0.3, 0.3, "after the grid shifted");

  inc.set_model(m2.rigid.params, &m2);
  ASSERT_TRUE(inc.refresh(g, 0.5, 0.3, 0.3, 1, false));
  EXPECT_TRUE(inc.last_stats().full);
  against_scratch(m2, 0.5, 0.3, 0.3, "after the model changed");
  // A cell's variance refined while its height stays: the σ follows.
  {
    const size_t i = g.index(g.gx_of(0.9), g.gy_of(0.1));
    const float h = g.height(i);
    g.fuse(i, h, g.variance(i), 2, 1e9f, 3, 1e-12f);
    ASSERT_EQ(g.height(i), h);
  }
  ASSERT_TRUE(inc.refresh(g, 0.5, 0.3, 0.3, 1, false));
  EXPECT_EQ(inc.last_stats().cells_taken, 1);
  EXPECT_GT(inc.last_stats().r2d_estimated, 0);
  against_scratch(m2, 0.5, 0.3, 0.3, "after a variance alone changed");

  // A refresh that nothing changed recomputes nothing, allocation-free.
  r2d::test::arm_alloc_counter();
  ASSERT_TRUE(inc.refresh(g, 0.5, 0.3, 0.3, 1, false));
  EXPECT_EQ(r2d::test::disarm_alloc_counter(), 0);
  EXPECT_EQ(inc.last_stats().cells_taken, 0);
  EXPECT_EQ(inc.last_stats().dem_kin, 0);
  EXPECT_EQ(inc.last_stats().r2d_estimated, 0);
  against_scratch(m2, 0.5, 0.3, 0.3, "after a refresh with no change");
}

// A model that also takes the terrain descriptors: they are recomputed only
// where a cell of their window (with its ring) was taken, and the result is
// still, bit for bit, a refresh from scratch, through a change and moves.
TEST(TraversabilityRegion, ExtendedInputsIncrementalEqualsARefreshFromScratch) {
  r2d::Config c = cfg();
  c.traversability.height_tolerance = 0;
  c.traversability.reuse_tolerance = 0;
  r2d::ElevationGrid g = terrain();
  const r2d::R2dModel m = r2d::test::small_model(2, c, 12, r2d::R2dInputSet::kExtended);
  r2d::TraversabilityRegion inc(c, m.rigid.params, &m);
  auto against_scratch = [&](double x, double y, double yaw, const char* when) {
    r2d::TraversabilityRegion scratch(c, m.rigid.params, &m);
    ASSERT_TRUE(scratch.refresh(g, x, y, yaw, 1, false));
    EXPECT_GT(expect_same_nodes(inc, scratch, when), 10000) << when;
  };
  ASSERT_TRUE(inc.refresh(g, 0.0, 0.0, 0.0, 1, false));
  const long long all = inc.last_stats().r2d_estimated;
  against_scratch(0.0, 0.0, 0.0, "first refresh");
  disturb(&g, 2.3, -0.4, 0.04f);
  ASSERT_TRUE(inc.refresh(g, 0.0, 0.0, 0.0, 1, false));
  EXPECT_EQ(inc.last_stats().cells_taken, 25);
  EXPECT_GT(inc.last_stats().r2d_estimated, 0);
  EXPECT_LT(inc.last_stats().r2d_estimated, all / 10);
  against_scratch(0.0, 0.0, 0.0, "after a rock moved");
  ASSERT_TRUE(inc.refresh(g, 0.35, 0.22, 0.3, 1, false));
  against_scratch(0.35, 0.22, 0.3, "after moving diagonally and turning");
}

// With a height tolerance the region takes a cell only once it moved by
// more than it: its copy of the map stays within the tolerance of the
// grid, and its values are, bit for bit, those of a refresh from scratch
// on that copy. New depth that refines heights by less recomputes nothing.
TEST(TraversabilityRegion, HeightToleranceKeepsTheMapCopyCloseAndTheResultExact) {
  r2d::Config c = cfg();
  c.traversability.height_tolerance = 0.002;
  c.traversability.reuse_tolerance = 0;
  r2d::ElevationGrid g = r2d::test::fractal_terrain(c, 0.06);
  const r2d::R2dModel m = r2d::test::small_model(1, c);
  r2d::TraversabilityRegion inc(c, m.rigid.params, &m);
  ASSERT_TRUE(inc.refresh(g, 0.0, 0.0, 0.0, 1, false));
  g = r2d::test::fractal_terrain(c, 0.0603);  // up to 0.3 mm: below the tolerance
  ASSERT_TRUE(inc.refresh(g, 0.0, 0.0, 0.0, 2, false));
  EXPECT_EQ(inc.last_stats().cells_taken, 0);
  EXPECT_EQ(inc.last_stats().r2d_estimated, 0);
  g = r2d::test::fractal_terrain(c, 0.07);  // centimetres where the relief is high
  disturb(&g, 2.0, 0.9, 0.01f);
  ASSERT_TRUE(inc.refresh(g, 0.1, 0.05, 0.1, 3, false));
  EXPECT_GT(inc.last_stats().cells_taken, 100);
  // The copy within the tolerance of the grid over the region and its margin.
  double worst = 0;
  long long cells = 0;
  const int64_t gx0 = g.gx_of(inc.pub_origin_x() + 0.5 * c.map.resolution),
                gy0 = g.gy_of(inc.pub_origin_y() + 0.5 * c.map.resolution);
  for (int64_t gy = gy0 - 12; gy < gy0 + 132; ++gy)
    for (int64_t gx = gx0 - 12; gx < gx0 + 132; ++gx) {
      const size_t i = g.index(gx, gy);
      ASSERT_EQ(g.known(i), inc.map_copy().known(i));
      if (!g.known(i)) continue;
      ++cells;
      worst =
          std::max(worst, static_cast<double>(std::fabs(g.height(i) - inc.map_copy().height(i))));
    }
  EXPECT_GT(cells, 10000);
  EXPECT_LE(worst, 0.002);
  r2d::TraversabilityRegion scratch(c, m.rigid.params, &m);
  ASSERT_TRUE(scratch.refresh(inc.map_copy(), 0.1, 0.05, 0.1, 3, false));
  expect_same_nodes(inc, scratch, "on the region's copy of the map");
}

// The rover's experience on an incremental region: the same as on a region
// refreshed from scratch, as nodes are kept across refreshes while the
// experience grows.
TEST(TraversabilityRegion, IncrementalRefreshWithExperienceEqualsFromScratch) {
  r2d::Config c = cfg();
  c.traversability.height_tolerance = 0;
  c.traversability.reuse_tolerance = 0;
  r2d::ElevationGrid g = terrain();
  const r2d::R2dModel m =
      r2d::test::small_model(1, c, 12, r2d::R2dInputSet::kPaper, /*experience=*/true);
  const double side = c.map.size_cells * c.map.resolution;
  r2d::ExperienceMemory mem(m.experience, r2d::ExperienceSpec{}, side);
  mem.recenter(0, 0);
  r2d::TraversabilityRegion inc(c, m.rigid.params, &m);
  int64_t t = 0;
  for (int step = 0; step < 3; ++step) {
    for (double x = 0.5; x < 2.5; x += 0.03)
      mem.add(x, -0.5 + 0.4 * step, 0.3 * step, ++t, {0.02, -0.01, 0.03, -0.03, 0.4});
    if (step == 2) disturb(&g, 1.8, 0.2, 0.03f);
    const double x = 0.1 * step;
    ASSERT_TRUE(inc.refresh(g, x, 0.0, 0.0, 1, false, nullptr, &mem));
    r2d::TraversabilityRegion scratch(c, m.rigid.params, &m);
    ASSERT_TRUE(scratch.refresh(g, x, 0.0, 0.0, 1, false, nullptr, &mem));
    EXPECT_GT(inc.last_stats().conditioned, 100);
    EXPECT_EQ(inc.last_stats().conditioned, scratch.last_stats().conditioned);
    expect_same_nodes(inc, scratch, "with experience");
  }
  // Without experience afterwards: the nodes experience moved go back to the
  // offline estimate.
  ASSERT_TRUE(inc.refresh(g, 0.2, 0.0, 0.0, 1, false));
  r2d::TraversabilityRegion scratch(c, m.rigid.params, &m);
  ASSERT_TRUE(scratch.refresh(g, 0.2, 0.0, 0.0, 1, false));
  expect_same_nodes(inc, scratch, "experience withdrawn");
}

using r2d::test::paint_colour;

// A model that also takes the appearance descriptors: at published nodes
// the region's estimates equal the per-state path with the descriptors
// from the same colour (AppearanceDescriptors at the node's state), without
// colour its nodes are rigid only, and an incremental refresh after the
// colour changed is, bit for bit, a refresh from scratch - allocating
// nothing.
TEST(TraversabilityRegion, AppearanceInputsEqualThePerStatePathAndFollowTheColour) {
  r2d::Config c = cfg();
  c.model_inputs = "appearance";
  c.traversability.height_tolerance = 0;
  c.traversability.reuse_tolerance = 0;
  const r2d::ElevationGrid g = terrain();
  r2d::ColorGrid col(g);
  paint_colour(g, &col);
  const r2d::R2dModel m = r2d::test::small_model(3, c, 12, r2d::R2dInputSet::kAppearance);
  r2d::TraversabilityRegion reg(c, m.rigid.params, &m);
  ASSERT_TRUE(reg.refresh(g, 0.0, 0.0, 0.0, 1000, false, nullptr, nullptr, &col));
  r2d::RigidPredictor pred(c, m.rigid.params);
  const r2d::AppearanceDescriptors ad(
      c.rover, c.map.resolution, c.heading_bins,
      r2d::TerrainDescriptors(c.rover, c.map.resolution).half_cells());
  r2d::R2dTte tte(m);
  const double res = c.map.resolution * c.traversability.publish_stride;
  long long ok = 0;
  for (int h : {0, 3, 11}) {
    for (int r = 1; r < reg.pub_rows() - 1; r += 7) {
      for (int cc = 1; cc < reg.pub_cols() - 1; cc += 5) {
        const double x = reg.pub_origin_x() + cc * res + 0.5 * c.map.resolution;
        const double y = reg.pub_origin_y() + r * res + 0.5 * c.map.resolution;
        const double yaw = h * 2 * M_PI / reg.pub_headings();
        r2d::RigidFeatures rf;
        pred.at(g, x, y, yaw, &rf);
        rf.appearance_valid = ad.at(g, col, x, y, yaw, rf.appearance.data());
        const r2d::NodeEstimate& e = reg.at(h, r, cc);
        if (!rf.dem.valid || rf.gp.samples == 0) continue;
        r2d::R2dPrediction p;
        tte.predict(rf, true, &p);
        ASSERT_TRUE(rf.appearance_valid);
        ASSERT_TRUE(p.valid) << h << "," << r << "," << cc;
        ASSERT_EQ(e.status, r2d::kNodeOk);
        EXPECT_EQ(e.color, 1);  // its estimate took the colour
        ++ok;
        for (int a = 0; a < 4; ++a) {
          EXPECT_NEAR(e.deform[a], p.deform[a], 1e-3 * (1 + std::fabs(p.deform[a])));
          EXPECT_NEAR(e.deform_sd[a], p.deform_sd[a], 1e-3 * p.deform_sd[a] + 1e-6);
        }
        EXPECT_NEAR(e.p_deform, p.p_deform, 1e-3);
      }
    }
  }
  EXPECT_GT(ok, 100);
  // Without colour: rigid only.
  r2d::TraversabilityRegion blind(c, m.rigid.params, &m);
  ASSERT_TRUE(blind.refresh(g, 0.0, 0.0, 0.0, 1000, false));
  long long rigid_only = 0, estimated = 0;
  for (int h = 0; h < blind.pub_headings(); h += 5)
    for (int r = 0; r < blind.pub_rows(); r += 3)
      for (int cc = 0; cc < blind.pub_cols(); cc += 3) {
        const uint8_t s = blind.at(h, r, cc).status;
        EXPECT_NE(s, r2d::kNodeOk);
        EXPECT_EQ(blind.at(h, r, cc).color, 0);
        rigid_only += s == r2d::kNodeRigidOnly;
        estimated += s != r2d::kNodeUnknown;
      }
  EXPECT_EQ(rigid_only, estimated);
  EXPECT_GT(rigid_only, 1000);
  // The colour changes (a white-balance shift, and a patch repainted): the
  // incremental refresh, from scratch's bits; allocation-free.
  r2d::ColorGrid col2(g);
  paint_colour(g, &col2, 0.004);
  for (int dy = -5; dy < 5; ++dy)
    for (int dx = -5; dx < 5; ++dx) {
      r2d::ColorSums s{40, 40 * 0.43, 40 * 0.31, 16, 40, 40 * (0.43 * 0.43 + 0.31 * 0.31), 40.4};
      col2.fuse(g.index(g.gx_of(2.0) + dx, g.gy_of(0.2) + dy), s);
    }
  r2d::test::arm_alloc_counter();
  ASSERT_TRUE(reg.refresh(g, 0.0, 0.0, 0.0, 2000, false, nullptr, nullptr, &col2));
  EXPECT_EQ(r2d::test::disarm_alloc_counter(), 0);
  r2d::TraversabilityRegion scratch(c, m.rigid.params, &m);
  ASSERT_TRUE(scratch.refresh(reg.map_copy(), 0.0, 0.0, 0.0, 2000, false, nullptr, nullptr, &col2));
  EXPECT_GT(expect_same_nodes(reg, scratch, "after the colour changed"), 10000);
  ASSERT_TRUE(reg.refresh(g, 0.35, 0.22, 0.3, 3000, false, nullptr, nullptr, &col2));
  r2d::TraversabilityRegion scratch2(c, m.rigid.params, &m);
  ASSERT_TRUE(
      scratch2.refresh(reg.map_copy(), 0.35, 0.22, 0.3, 3000, false, nullptr, nullptr, &col2));
  expect_same_nodes(reg, scratch2, "after moving diagonally and turning");
  // A region not sized for appearance refuses such a model.
  EXPECT_THROW(
      r2d::TraversabilityRegion(cfg(), m.rigid.params, nullptr).set_model(m.rigid.params, &m),
      std::invalid_argument);
}

// A paper model that learnt experience by appearance: every R2D-TTE node
// the positional experience does not reach is conditioned on the
// appearance memory at the node's own descriptors (the per-state path:
// AppearanceDescriptors at the node's state, then condition), the nodes
// it does reach keep the positional correction alone, colour moving does
// not re-estimate any node (the offline estimate does not take it), and
// the refresh allocates nothing.
TEST(TraversabilityRegion, AppearanceExperienceConditionsByTheNodesLookWherePositionsDoNot) {
  r2d::Config c = cfg();
  ASSERT_FALSE(c.channels.color.empty());
  const r2d::ElevationGrid g = terrain();
  r2d::ColorGrid col(g);
  paint_colour(g, &col);
  r2d::R2dModel m = r2d::test::small_model(1, c, 12, r2d::R2dInputSet::kPaper, true);
  m.has_appearance_experience = true;
  r2d::AppearanceKernel& k = m.appearance_experience;
  k.scale = {0.004, 0.002, 0.02, 0.2, 0.004, 0.002, 0.02, 0.2, 0.004, 0.002, 0.02, 0.2};
  k.length = 1.0;
  k.prior_count = {5, 5, 5, 5, 5};
  ASSERT_TRUE(r2d::uses_appearance_experience(c, m));
  const r2d::AppearanceDescriptors ad(
      c.rover, c.map.resolution, c.heading_bins,
      r2d::TerrainDescriptors(c.rover, c.map.resolution).half_cells());
  // Experience of the redder band: states across it, heading +x, residual
  // by how red the ground is.
  r2d::AppearanceMemory looks(k, r2d::appearance_spec(c));
  int64_t t = 0;
  for (double x = 0.6; x < 3.0; x += 0.1)
    for (double y = -1.0; y < 1.6; y += 0.1) {
      double d[r2d::kAppearanceDescriptors];
      if (!ad.at(g, col, x, y, 0.0, d)) continue;
      const double red = d[r2d::kAreaChassis * r2d::kAppearancePerArea] / 0.01;
      looks.add(d, ++t, {0.0, 0.01 * red, 0.02 * red, -0.02 * red, 0.3 * red});
    }
  ASSERT_GT(looks.stats().prototypes, 3);
  const double side = c.map.size_cells * c.map.resolution;
  r2d::ExperienceMemory here(m.experience, r2d::ExperienceSpec{}, side);
  here.recenter(0, 0);
  for (double x = 0.5; x < 2.5; x += 0.03) here.add(x, -0.5, 0.0, ++t, {0.05, 0, 0, 0, 0});
  r2d::TraversabilityRegion reg(c, m.rigid.params, &m), plain(c, m.rigid.params, &m);
  ASSERT_TRUE(reg.refresh(g, 0.0, 0.0, 0.0, 1000, false, nullptr, &here, &col, &looks));
  ASSERT_TRUE(plain.refresh(g, 0.0, 0.0, 0.0, 1000, false, nullptr, nullptr, &col));
  r2d::ExperienceMemory probe(m.experience, r2d::ExperienceSpec{}, side);
  probe.copy_from(here);
  long long by_look = 0, by_place = 0;
  const double res = reg.pub_resolution();
  for (int h = 0; h < reg.pub_headings(); ++h)
    for (int r = 0; r < reg.pub_rows(); ++r)
      for (int cc = 0; cc < reg.pub_cols(); ++cc) {
        const r2d::NodeEstimate &a = reg.at(h, r, cc), &b = plain.at(h, r, cc);
        ASSERT_EQ(a.status, b.status);
        if (b.status != r2d::kNodeOk) continue;
        const double x = reg.pub_origin_x() + cc * res + 0.5 * c.map.resolution;
        const double y = reg.pub_origin_y() + r * res + 0.5 * c.map.resolution;
        const double yaw = h * 2 * M_PI / reg.pub_headings();
        double mean[4], sd[4], pd = b.p_deform;
        for (int q = 0; q < 4; ++q) {
          mean[q] = b.deform[q];
          sd[q] = b.deform_sd[q];
        }
        r2d::ExperienceCorrection ec;
        double d[r2d::kAppearanceDescriptors];
        if (probe.condition(x, y, yaw, &ec)) {
          ++by_place;
        } else if (ad.at(g, col, x, y, yaw, d) && looks.condition(d, &ec)) {
          ++by_look;
        } else {
          ec = r2d::ExperienceCorrection{};
        }
        r2d::apply_experience(ec, mean, sd, &pd);
        for (int q = 0; q < 4; ++q) {
          EXPECT_FLOAT_EQ(a.deform[q], static_cast<float>(mean[q]));
          EXPECT_FLOAT_EQ(a.deform_sd[q], static_cast<float>(sd[q]));
        }
        EXPECT_FLOAT_EQ(a.p_deform, static_cast<float>(pd));
      }
  EXPECT_GT(by_look, 1000);
  EXPECT_GT(by_place, 100);
  EXPECT_EQ(reg.last_stats().conditioned, by_look + by_place);
  EXPECT_EQ(reg.last_stats().conditioned_appearance, by_look);
  // The colour shifts: descriptors move, no node is re-estimated.
  r2d::ColorGrid col2(g);
  paint_colour(g, &col2, 0.004);
  r2d::test::arm_alloc_counter();
  ASSERT_TRUE(reg.refresh(g, 0.0, 0.0, 0.0, 2000, false, nullptr, &here, &col2, &looks));
  EXPECT_EQ(r2d::test::disarm_alloc_counter(), 0);
  EXPECT_EQ(reg.last_stats().r2d_estimated, 0);
  EXPECT_GT(reg.last_stats().conditioned_appearance, 1000);
}

// The belly's clearance at each published node is DEM-Kin's at that pose on
// the region's map copy (DemKin::at, which reads the cells by coordinates
// and places the rover itself), within the floats the region keeps; an
// interpolated answer takes the smallest of the nodes around it; a rock
// under the belly, where no wheel stands, lowers it on the next refresh.
TEST(TraversabilityRegion, BellyClearanceIsDemKinsAtTheNodeAndFollowsARockUnderTheBelly) {
  r2d::Config c = cfg();
  c.traversability.height_tolerance = 0;
  r2d::ElevationGrid g = terrain();
  r2d::TraversabilityRegion reg(c, r2d::default_kin_gp_ve_params(), nullptr);
  ASSERT_TRUE(reg.refresh(g, 0.0, 0.0, 0.0, 1, false));
  const r2d::DemKin kin(c.rover, c.map.resolution);
  const double pres = reg.pub_resolution(), half = 0.5 * c.map.resolution;
  const double bw = 2 * M_PI / reg.pub_headings();
  auto node_x = [&](int col) { return reg.pub_origin_x() + col * pres + half; };
  auto node_y = [&](int row) { return reg.pub_origin_y() + row * pres + half; };
  int checked = 0;
  double lowest = 1e9;
  for (int h = 0; h < reg.pub_headings(); h += 3)
    for (int r = 0; r < reg.pub_rows(); r += 4)
      for (int col = 0; col < reg.pub_cols(); col += 4) {
        if (reg.at(h, r, col).status == r2d::kNodeUnknown) continue;
        const r2d::DemKinResult d = kin.at(reg.map_copy(), node_x(col), node_y(r), h * bw);
        ASSERT_TRUE(d.valid);
        const r2d::PoseGeometry pg = reg.node_geometry(h, r, col);
        if (!std::isfinite(d.belly_clearance)) {
          EXPECT_FALSE(std::isfinite(pg.clearance));
          continue;
        }
        EXPECT_NEAR(pg.clearance, d.belly_clearance, 2e-6) << h << "," << r << "," << col;
        EXPECT_NEAR(pg.rocker, d.rocker, 1e-6);
        lowest = std::min(lowest, pg.clearance);
        ++checked;
      }
  EXPECT_GT(checked, 1000);
  EXPECT_GT(lowest, 0.05);  // 6 cm of relief under a 17 cm belly
  // Between nodes: the smallest of the eight around.
  const double x = node_x(30) + 0.3 * pres, y = node_y(30) + 0.6 * pres, yaw = 0.4 * bw;
  r2d::NodeEstimate e;
  r2d::PoseGeometry pg;
  ASSERT_TRUE(reg.interpolate(x, y, yaw, &e, &pg));
  double smallest = 1e9;
  for (int k = 0; k < 8; ++k)
    smallest = std::min(
        smallest, reg.node_geometry((k >> 2) & 1, 30 + ((k >> 1) & 1), 30 + (k & 1)).clearance);
  EXPECT_EQ(pg.clearance, smallest);
  // A 12 cm rock under node (0, 30, 30)'s belly centre: no wheel stands on
  // that cell, yet the next refresh's clearance there is DEM-Kin's again.
  const double before = reg.node_geometry(0, 30, 30).clearance;
  const size_t i = g.index(g.gx_of(node_x(30)), g.gy_of(node_y(30)));
  g.fuse(i, g.height(i) + 0.12f, 1e-8f, 5, 1e9f, 3, 1e-9f);
  ASSERT_TRUE(reg.refresh(g, 0.0, 0.0, 0.0, 2, false));
  EXPECT_FALSE(reg.last_stats().full);
  const double after = reg.node_geometry(0, 30, 30).clearance;
  const r2d::DemKinResult d = kin.at(reg.map_copy(), node_x(30), node_y(30), 0.0);
  EXPECT_NEAR(after, d.belly_clearance, 2e-6);
  EXPECT_LT(after, before - 0.05);
}
