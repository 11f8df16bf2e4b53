// The onboard traversability outputs, in-process: the published map carries
// the region's estimates within its quantisation, a pose query is answered
// with exactly what the region holds at those poses, bad queries are refused
// with a reply saying why (or counted when no reply can be addressed), maps
// and replies say whether they had colour, and neither refresh nor query
// allocates once started.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <r2d/pose_query_t.hpp>
#include <r2d/pose_reply_t.hpp>
#include <r2d/status_t.hpp>
#include <r2d/traversability_map_t.hpp>
#include <vector>

#include "core/kinematics/tip_over.hpp"
#include "core/verdict.hpp"
#include "io/onboard_process.hpp"
#include "io/traversability_service.hpp"
#include "support/alloc_counter.hpp"
#include "support/default_config.hpp"
#include "support/fractal_terrain.hpp"
#include "support/painted_colour.hpp"
#include "support/pose_query.hpp"
#include "support/small_model.hpp"

namespace {

constexpr auto& cfg = r2d::test::default_config;

r2d::PoseSample pose_at(double x, double y, double yaw, int64_t utime) {
  r2d::PoseSample p{};
  p.utime = utime;
  p.position[0] = x;
  p.position[1] = y;
  p.orientation[0] = std::cos(yaw / 2);
  p.orientation[3] = std::sin(yaw / 2);
  return p;
}

std::vector<uint8_t> encode_query(int64_t id, const std::vector<r2d::query_pose_t>& poses) {
  return r2d::test::encode_pose_query(id, poses);
}

r2d::pose_reply_t decode_reply(const r2d::TraversabilityService& s) {
  r2d::pose_reply_t r;
  const r2d::EncodedBytes b = s.reply();
  EXPECT_GT(r.decode(b.data, 0, static_cast<int>(b.size)), 0);
  return r;
}

r2d::query_pose_t qp(double x, double y, double h) { return r2d::query_pose_t{x, y, h}; }

}  // namespace

TEST(TraversabilityService, MapAndRepliesCarryTheRegionsEstimatesAndAllocateNothing) {
  const r2d::ElevationGrid g = r2d::test::fractal_terrain(cfg());
  const r2d::R2dModel m = r2d::test::small_model(1, cfg());
  r2d::TraversabilityService s(cfg(), &m);
  const int64_t t0 = 1'000'000;
  const r2d::EncodedBytes b = s.refresh(g, pose_at(0, 0, 0, t0), t0, false);
  ASSERT_GT(b.size, 0u);
  r2d::traversability_map_t map;
  ASSERT_EQ(map.decode(b.data, 0, static_cast<int>(b.size)), static_cast<int>(b.size));
  const r2d::TraversabilityRegion& reg = s.region();
  EXPECT_EQ(map.source, r2d::traversability_map_t::SOURCE_R2D);
  EXPECT_EQ(map.model_id, m.id);
  EXPECT_EQ(map.utime, t0);
  EXPECT_EQ(map.rows, reg.pub_rows());
  EXPECT_EQ(map.nheadings, reg.pub_headings());
  EXPECT_EQ(map.nvalues, map.nheadings * map.rows * map.cols);
  int known = 0, unknown = 0;
  for (int h = 0; h < map.nheadings; h += 3) {
    for (int r = 0; r < map.rows; r += 5) {
      for (int c = 0; c < map.cols; c += 5) {
        const size_t k = (static_cast<size_t>(h) * map.rows + r) * map.cols + c;
        const r2d::NodeEstimate& e = reg.at(h, r, c);
        if (e.status == r2d::kNodeUnknown) {
          EXPECT_EQ(map.roll[k], -32768);
          ++unknown;
          continue;
        }
        ++known;
        EXPECT_NEAR(map.roll[k] * map.angle_scale, e.deform[0], 0.51 * map.angle_scale);
        EXPECT_NEAR(map.bogie_right[k] * map.angle_scale, e.deform[3], 0.51 * map.angle_scale);
        EXPECT_NEAR(map.pitch_std[k] * map.std_scale, e.deform_sd[1], 0.51 * map.std_scale);
        EXPECT_NEAR(map.p_deform[k] / 255.0, e.p_deform, 0.51 / 255);
        // The message's origin is node (0, 0): a lookup there finds node (r, c).
        r2d::NodeEstimate l;
        ASSERT_TRUE(reg.lookup(map.origin_x + c * map.resolution, map.origin_y + r * map.resolution,
                               h * 2 * M_PI / map.nheadings, &l));
        EXPECT_EQ(l.deform[0], e.deform[0]);
      }
    }
  }
  EXPECT_GT(known, 100);
  EXPECT_GT(unknown, 0);  // the shadow

  // A query: poses on and between nodes, in the shadow and far outside.
  std::vector<r2d::query_pose_t> poses = {qp(2.6, -0.3, 0.2), qp(3.0, 0.7, -1.1), qp(2.0, 0.5, 0.0),
                                          qp(40.0, 0.0, 0.0), qp(1.73, 1.01, 3.0)};
  for (int i = 0; i < 995; ++i) poses.push_back(qp(1.5 + 0.002 * i, -1.0 + 0.0017 * i, 0.006 * i));
  ASSERT_EQ(static_cast<int>(poses.size()), cfg().onboard.max_query_poses);
  const std::vector<uint8_t> q = encode_query(77, poses);
  bool reply = false;
  // Warm: both paths once, then counted.
  ASSERT_EQ(s.handle_query(q.data(), q.size(), t0 + 10, &reply), r2d::Reason::kAccepted);
  r2d::test::arm_alloc_counter();
  s.refresh(g, pose_at(0.2, 0.0, 0.05, t0 + 20), t0 + 20, false);
  const r2d::Reason verdict = s.handle_query(q.data(), q.size(), t0 + 30, &reply);
  EXPECT_EQ(r2d::test::disarm_alloc_counter(), 0);
  ASSERT_EQ(verdict, r2d::Reason::kAccepted);
  ASSERT_TRUE(reply);
  const r2d::pose_reply_t r = decode_reply(s);
  EXPECT_EQ(r.request_id, 77);
  EXPECT_EQ(r.status, r2d::pose_reply_t::STATUS_OK);
  EXPECT_EQ(r.utime, t0 + 30);
  EXPECT_EQ(r.model_id, m.id);
  ASSERT_EQ(r.nposes, static_cast<int>(poses.size()));
  int margins = 0;
  for (size_t i = 0; i < poses.size(); ++i) {
    r2d::NodeEstimate e;
    r2d::PoseGeometry geom;
    // Between the nodes; the tip-over margin of that configuration.
    const bool answered = reg.interpolate(poses[i].x, poses[i].y, poses[i].heading, &e, &geom);
    EXPECT_EQ(r.poses[i].x, poses[i].x);
    EXPECT_EQ(r.pose_status[i], e.status) << i;
    EXPECT_EQ(r.rigid[i].pitch, e.rigid[1]) << i;
    EXPECT_EQ(r.deform[i].roll, e.deform[0]) << i;
    EXPECT_EQ(r.deform[i].bogie_left_std, e.deform_sd[2]) << i;
    EXPECT_EQ(r.p_deform[i], e.p_deform) << i;
    if (!answered) {
      EXPECT_EQ(r.tip_margin[i], 0.f) << i;
      continue;
    }
    const r2d::TipOverEstimate t = r2d::tip_over_estimate(
        cfg().rover, {e.deform[0], e.deform[1], e.deform[2], e.deform[3]},
        {e.deform_sd[0], e.deform_sd[1], e.deform_sd[2], e.deform_sd[3]}, geom.rocker);
    EXPECT_EQ(r.tip_margin[i], static_cast<float>(t.margin.angle)) << i;
    EXPECT_EQ(r.tip_margin_std[i], static_cast<float>(t.sd)) << i;
    // On this 6 cm relief the default rover is far from tipping.
    EXPECT_GT(r.tip_margin[i], 0.4f) << i;
    EXPECT_GT(r.tip_margin_std[i], 0.f) << i;
    ++margins;
  }
  EXPECT_GT(margins, 900);
  EXPECT_EQ(r.pose_status[2], r2d::pose_reply_t::POSE_UNKNOWN);  // in the shadow
  EXPECT_EQ(r.pose_status[3], r2d::pose_reply_t::POSE_UNKNOWN);  // outside the region
  EXPECT_EQ(r.pose_status[0], r2d::pose_reply_t::POSE_OK);
  // On a stale pose every answer says so.
  s.refresh(g, pose_at(0.2, 0.0, 0.05, t0 + 40), t0 + 40, true);
  ASSERT_EQ(s.handle_query(q.data(), q.size(), t0 + 50, &reply), r2d::Reason::kAccepted);
  const r2d::pose_reply_t stale = decode_reply(s);
  EXPECT_EQ(stale.pose_status[0], r2d::pose_reply_t::POSE_STALE);
  EXPECT_EQ(stale.pose_status[3], r2d::pose_reply_t::POSE_UNKNOWN);
}

// Bounds: each answer's bound is its sigma times the model's multiplier
// for the configured confidence (99 % here), its group of P(deform) and its
// kind (Kin-GP-VE's where the answer is rigid only); the margin's lower
// bound is the margin less its multiplier times its sigma; the published
// map carries the same per node within its quantisation; what the
// multipliers are is said (calibrated, the angles' only when the centre of
// mass is not the model's, the normal distribution's without a model).
TEST(TraversabilityService, BoundsAreTheModelsMultipliersOfEachAnswersSigma) {
  const r2d::ElevationGrid g = r2d::test::fractal_terrain(cfg());
  r2d::Config c = cfg();
  c.traversability.bound_confidence = 0.99;
  r2d::R2dModel m = r2d::test::small_model(1, c);
  r2d::R2dBounds& b = m.bounds;
  b.calibrated = b.margin_calibrated = true;
  b.com_xyz = c.rover.com_xyz;
  // Each kind its own numbers: the configured one (worst_ground) must be used.
  for (int k = 0; k < r2d::kBoundKinds; ++k)
    for (int l = 0; l < r2d::kBoundLevels; ++l)
      for (int q = 0; q < r2d::kBoundQuantities; ++q) {
        b.rigid[k][l][q] = 1.1 + l + 0.1 * q + 3 * k;
        b.deform[k][l][0][q] = 1.3 + l + 0.1 * q + 3 * k;
        b.deform[k][l][1][q] = 1.7 + l + 0.1 * q + 3 * k;
      }
  ASSERT_EQ(c.traversability.bound_kind, r2d::BoundKind::kWorstGround);
  constexpr int W = static_cast<int>(r2d::BoundKind::kWorstGround);
  r2d::TraversabilityService s(c, &m);
  const int64_t t0 = 1'000'000;
  const r2d::EncodedBytes mb = s.refresh(g, pose_at(0, 0, 0, t0), t0, false);
  r2d::traversability_map_t map;
  ASSERT_EQ(map.decode(mb.data, 0, static_cast<int>(mb.size)), static_cast<int>(mb.size));
  EXPECT_FLOAT_EQ(map.bound_confidence, 0.99f);
  EXPECT_EQ(map.bounds, r2d::traversability_map_t::BOUNDS_CALIBRATED);
  EXPECT_EQ(map.bound_kind, r2d::traversability_map_t::BOUND_WORST_GROUND);
  const r2d::TraversabilityRegion& reg = s.region();
  int nodes = 0;
  for (int h = 0; h < map.nheadings; h += 3)
    for (int r = 0; r < map.rows; r += 4)
      for (int col = 0; col < map.cols; col += 4) {
        const size_t k = (static_cast<size_t>(h) * map.rows + r) * map.cols + col;
        const r2d::NodeEstimate& e = reg.at(h, r, col);
        if (e.status == r2d::kNodeUnknown) {
          EXPECT_EQ(map.bogie_left_bound[k], -32768);
          continue;
        }
        const bool rigid = e.status == r2d::kNodeRigidOnly;
        const double k2 = rigid ? b.rigid[W][1][2] : b.deform[W][1][e.p_deform >= 0.5][2];
        EXPECT_NEAR(map.bogie_left_bound[k] * map.std_scale, k2 * e.deform_sd[2],
                    0.51 * map.std_scale);
        ++nodes;
      }
  EXPECT_GT(nodes, 100);
  std::vector<r2d::query_pose_t> poses;
  for (int i = 0; i < 600; ++i) poses.push_back(qp(1.0 + 0.005 * i, -1.2 + 0.004 * i, 0.01 * i));
  const std::vector<uint8_t> q = encode_query(5, poses);
  bool reply = false;
  ASSERT_EQ(s.handle_query(q.data(), q.size(), t0 + 10, &reply), r2d::Reason::kAccepted);
  const r2d::pose_reply_t rep = decode_reply(s);
  EXPECT_FLOAT_EQ(rep.bound_confidence, 0.99f);
  EXPECT_EQ(rep.bounds, r2d::pose_reply_t::BOUNDS_CALIBRATED);
  EXPECT_EQ(rep.bound_kind, r2d::pose_reply_t::BOUND_WORST_GROUND);
  int answered = 0, groups[2] = {0, 0};
  for (size_t i = 0; i < poses.size(); ++i) {
    r2d::NodeEstimate e;
    r2d::PoseGeometry geom;
    if (!reg.interpolate(poses[i].x, poses[i].y, poses[i].heading, &e, &geom)) {
      for (int a = 0; a < 4; ++a) EXPECT_EQ(rep.bound[i][a], 0.f) << i;
      EXPECT_EQ(rep.tip_margin_lower[i], 0.f) << i;
      continue;
    }
    ++answered;
    const bool rigid = e.status == r2d::kNodeRigidOnly;
    const int grp = e.p_deform >= 0.5;
    groups[grp] += !rigid;
    for (int a = 0; a < 4; ++a) {
      const double k = rigid ? b.rigid[W][1][a] : b.deform[W][1][grp][a];
      EXPECT_FLOAT_EQ(rep.bound[i][a], static_cast<float>(k) * e.deform_sd[a]) << i << " " << a;
    }
    const double km =
        rigid ? b.rigid[W][1][r2d::kBoundMargin] : b.deform[W][1][grp][r2d::kBoundMargin];
    EXPECT_NEAR(rep.tip_margin_lower[i], rep.tip_margin[i] - km * rep.tip_margin_std[i], 1e-6) << i;
    EXPECT_LT(rep.tip_margin_lower[i], rep.tip_margin[i]) << i;
  }
  EXPECT_GT(answered, 400);
  EXPECT_GT(groups[0] + groups[1], 300);

  // Another centre of mass: the angles' bounds stand, the margin's are the normal's.
  r2d::Config moved = c;
  moved.rover.com_xyz[2] += 0.05;
  r2d::TraversabilityService sm(moved, &m);
  EXPECT_EQ(sm.bounds().deform[W][1][0][0], b.deform[W][1][0][0]);
  EXPECT_EQ(sm.bounds().deform[W][1][0][r2d::kBoundMargin],
            r2d::normal_bound_multiplier(1, r2d::kBoundMargin));
  const r2d::EncodedBytes mm = sm.refresh(g, pose_at(0, 0, 0, t0), t0, false);
  ASSERT_EQ(map.decode(mm.data, 0, static_cast<int>(mm.size)), static_cast<int>(mm.size));
  EXPECT_EQ(map.bounds, r2d::traversability_map_t::BOUNDS_ANGLES);
  // Without a model: Kin-GP-VE's answers under the normal distribution's 99 %.
  r2d::TraversabilityService sr(c, nullptr);
  const r2d::EncodedBytes mr = sr.refresh(g, pose_at(0, 0, 0, t0), t0, false);
  ASSERT_EQ(map.decode(mr.data, 0, static_cast<int>(mr.size)), static_cast<int>(mr.size));
  EXPECT_EQ(map.bounds, r2d::traversability_map_t::BOUNDS_NORMAL);
  ASSERT_EQ(sr.handle_query(q.data(), q.size(), t0 + 10, &reply), r2d::Reason::kAccepted);
  const r2d::pose_reply_t rr = decode_reply(sr);
  EXPECT_EQ(rr.bounds, r2d::pose_reply_t::BOUNDS_NORMAL);
  int rigid_answers = 0;
  for (size_t i = 0; i < poses.size(); ++i) {
    if (rr.pose_status[i] == r2d::pose_reply_t::POSE_UNKNOWN) continue;
    ++rigid_answers;
    EXPECT_NEAR(rr.bound[i][1], 2.5758293 * rr.deform[i].pitch_std, 1e-6) << i;
  }
  EXPECT_GT(rigid_answers, 400);
  // The marginal kind, configured: its multipliers.
  r2d::Config mc = c;
  mc.traversability.bound_kind = r2d::BoundKind::kMarginal;
  r2d::TraversabilityService smg(mc, &m);
  smg.refresh(g, pose_at(0, 0, 0, t0), t0, false);
  ASSERT_EQ(smg.handle_query(q.data(), q.size(), t0 + 10, &reply), r2d::Reason::kAccepted);
  const r2d::pose_reply_t rm = decode_reply(smg);
  EXPECT_EQ(rm.bound_kind, r2d::pose_reply_t::BOUND_MARGINAL);
  int marginal = 0;
  for (size_t i = 0; i < poses.size(); ++i) {
    if (rm.pose_status[i] != r2d::pose_reply_t::POSE_OK) continue;
    ++marginal;
    const double k = b.deform[0][1][rm.p_deform[i] >= 0.5][2];
    EXPECT_FLOAT_EQ(rm.bound[i][2],
                    static_cast<float>(k) * static_cast<float>(rm.deform[i].bogie_left_std))
        << i;
  }
  EXPECT_GT(marginal, 300);
}

// Verdicts: every answer is judged against the configured limits on its own
// bounds (reply: the interpolated answer, its bounds, DEM-Kin's rocker and
// smallest clearance around the pose; map: each node's); a bogie limit that
// the relief crosses makes poses unsafe with the bogie binding; stale
// answers are not judged.
TEST(TraversabilityService, VerdictsJudgeEachAnswersBoundsAgainstTheLimits) {
  const r2d::ElevationGrid g = r2d::test::fractal_terrain(cfg());
  r2d::Config c = cfg();
  c.limits.max_bogie = 0.06;  // the 6 cm relief tilts the bogies past it in places
  const r2d::R2dModel m = r2d::test::small_model(1, c);
  r2d::TraversabilityService s(c, &m);
  const int64_t t0 = 1'000'000;
  const r2d::EncodedBytes mb = s.refresh(g, pose_at(0, 0, 0, t0), t0, false);
  r2d::traversability_map_t map;
  ASSERT_EQ(map.decode(mb.data, 0, static_cast<int>(mb.size)), static_cast<int>(mb.size));
  EXPECT_FLOAT_EQ(map.limits[r2d::traversability_map_t::LIMIT_BOGIE_LEFT], 0.06f);
  EXPECT_FLOAT_EQ(map.limits[r2d::traversability_map_t::LIMIT_TIP_MARGIN],
                  static_cast<float>(c.limits.min_tip_margin));
  const r2d::TraversabilityRegion& reg = s.region();
  const r2d::R2dBounds& b = s.bounds();
  int count[3] = {0, 0, 0};
  for (int h = 0; h < map.nheadings; h += 2)
    for (int r = 0; r < map.rows; r += 3)
      for (int col = 0; col < map.cols; col += 3) {
        const size_t k = (static_cast<size_t>(h) * map.rows + r) * map.cols + col;
        const r2d::NodeEstimate& e = reg.at(h, r, col);
        ++count[map.verdict[k]];
        if (e.status == r2d::kNodeUnknown) {
          EXPECT_EQ(map.verdict[k], r2d::traversability_map_t::VERDICT_UNKNOWN);
          EXPECT_EQ(map.binding[k], r2d::traversability_map_t::LIMIT_NONE);
          continue;
        }
        const r2d::PoseGeometry pg = reg.node_geometry(h, r, col);
        const bool rigid = e.status == r2d::kNodeRigidOnly;
        r2d::PoseBounds pb;
        for (int a = 0; a < 4; ++a) {
          pb.angle[a] = e.deform[a];
          pb.half[a] = static_cast<float>(
                           b.multiplier(c.traversability.bound_kind, 0, rigid, e.p_deform, a)) *
                       e.deform_sd[a];
        }
        const r2d::TipOverEstimate t = r2d::tip_over_estimate(
            c.rover, {e.deform[0], e.deform[1], e.deform[2], e.deform[3]},
            {e.deform_sd[0], e.deform_sd[1], e.deform_sd[2], e.deform_sd[3]}, pg.rocker);
        pb.rocker = pg.rocker;
        pb.clearance = pg.clearance;
        pb.tip_margin_lower = t.margin.angle - b.multiplier(c.traversability.bound_kind, 0, rigid,
                                                            e.p_deform, r2d::kBoundMargin) *
                                                   t.sd;
        const r2d::PoseVerdict v = r2d::judge(c.limits, pb);
        EXPECT_EQ(map.verdict[k], static_cast<int8_t>(v.verdict)) << k;
        EXPECT_EQ(map.binding[k], static_cast<int8_t>(v.binding)) << k;
        EXPECT_NEAR(map.slack[k] * 1e-3, v.slack, 0.51e-3) << k;
        EXPECT_NEAR(map.tip_margin_lower[k] * map.angle_scale, pb.tip_margin_lower,
                    0.51 * map.angle_scale);
        EXPECT_GT(pg.clearance, 0.05);  // 6 cm of relief under a 17 cm belly
      }
  EXPECT_GT(count[r2d::traversability_map_t::VERDICT_SAFE], 50);
  EXPECT_GT(count[r2d::traversability_map_t::VERDICT_UNSAFE], 50);

  std::vector<r2d::query_pose_t> poses;
  for (int i = 0; i < 800; ++i) poses.push_back(qp(1.0 + 0.004 * i, -1.3 + 0.0035 * i, 0.011 * i));
  const std::vector<uint8_t> q = encode_query(9, poses);
  bool reply = false;
  ASSERT_EQ(s.handle_query(q.data(), q.size(), t0 + 10, &reply), r2d::Reason::kAccepted);
  const r2d::pose_reply_t rep = decode_reply(s);
  int unsafe_bogie = 0, safe = 0;
  for (size_t i = 0; i < poses.size(); ++i) {
    r2d::NodeEstimate e;
    r2d::PoseGeometry pg;
    if (!reg.interpolate(poses[i].x, poses[i].y, poses[i].heading, &e, &pg)) {
      EXPECT_EQ(rep.verdict[i], r2d::pose_reply_t::VERDICT_UNKNOWN) << i;
      continue;
    }
    EXPECT_EQ(rep.clearance[i], static_cast<float>(pg.clearance)) << i;
    EXPECT_EQ(rep.rocker[i], static_cast<float>(pg.rocker)) << i;
    r2d::PoseBounds pb;
    for (int a = 0; a < 4; ++a) pb.half[a] = rep.bound[i][a];
    pb.angle = {rep.deform[i].roll, rep.deform[i].pitch, rep.deform[i].bogie_left,
                rep.deform[i].bogie_right};
    pb.rocker = pg.rocker;
    pb.clearance = pg.clearance;
    pb.tip_margin_lower = rep.tip_margin_lower[i];
    const r2d::PoseVerdict v = r2d::judge(c.limits, pb);
    EXPECT_EQ(rep.verdict[i], static_cast<int8_t>(v.verdict)) << i;
    EXPECT_EQ(rep.binding[i], static_cast<int8_t>(v.binding)) << i;
    EXPECT_NEAR(rep.slack[i], v.slack, 1e-5) << i;
    safe += rep.verdict[i] == r2d::pose_reply_t::VERDICT_SAFE;
    unsafe_bogie += rep.verdict[i] == r2d::pose_reply_t::VERDICT_UNSAFE &&
                    (rep.binding[i] == r2d::pose_reply_t::LIMIT_BOGIE_LEFT ||
                     rep.binding[i] == r2d::pose_reply_t::LIMIT_BOGIE_RIGHT);
  }
  EXPECT_GT(safe, 50);
  EXPECT_GT(unsafe_bogie, 50);
  // On a stale pose nothing is judged.
  s.refresh(g, pose_at(0, 0, 0, t0 + 20), t0 + 20, true);
  ASSERT_EQ(s.handle_query(q.data(), q.size(), t0 + 30, &reply), r2d::Reason::kAccepted);
  const r2d::pose_reply_t st = decode_reply(s);
  for (size_t i = 0; i < poses.size(); ++i)
    EXPECT_EQ(st.verdict[i], r2d::pose_reply_t::VERDICT_UNKNOWN) << i;
}

// The margin a reply gives against the closed form: a rover across a plane
// side slope (left side up by its roll) stands on level links and a level
// rocker, so its margin is the level rover's about its downhill edge less
// the roll, atan(half_track / height) - roll, until the rear edge binds.
TEST(TraversabilityService, TheTipOverMarginAcrossASideSlopeIsTheClosedForms) {
  const r2d::RoverGeometry& g = cfg().rover;
  const double height = g.com_xyz[2] - (g.axle_z - g.wheel_radius);
  const double side = std::atan(g.half_track / height);
  const double rear = std::atan((g.com_xyz[0] - g.rear_wheel_x) / height);
  for (double rho : {0.0, 0.15, 0.3}) {
    r2d::ElevationGrid grid(cfg().map.resolution, cfg().map.size_cells);
    grid.recenter(0, 0);
    for (int64_t gy = grid.origin_gy(); gy < grid.origin_gy() + grid.size(); ++gy)
      for (int64_t gx = grid.origin_gx(); gx < grid.origin_gx() + grid.size(); ++gx) {
        const double y = (static_cast<double>(gy) + 0.5) * cfg().map.resolution;
        grid.fuse(grid.index(gx, gy), static_cast<float>(std::tan(rho) * y), 1e-6f, 1, 3, 3, 1e-8f);
      }
    r2d::TraversabilityService s(cfg(), nullptr);
    s.refresh(grid, pose_at(0, 0, 0, 1'000'000), 1'000'000, false);
    std::vector<r2d::query_pose_t> poses;
    for (int i = 0; i < 20; ++i) poses.push_back(qp(2.0 + 0.037 * i, -0.4 + 0.041 * i, 0.0));
    const std::vector<uint8_t> q = encode_query(5, poses);
    bool reply = false;
    ASSERT_EQ(s.handle_query(q.data(), q.size(), 1'000'010, &reply), r2d::Reason::kAccepted);
    const r2d::pose_reply_t r = decode_reply(s);
    ASSERT_EQ(r.nposes, 20);
    for (int i = 0; i < r.nposes; ++i) {
      ASSERT_EQ(r.pose_status[i], r2d::pose_reply_t::POSE_RIGID_ONLY) << i;
      // The rigid stage's roll runs over the slope's (+3.5 % at 0.15, +7 % at 0.3:
      // a rigid-stage bias of its own, issue 24); the margin is that of
      // the roll the reply gives.
      EXPECT_NEAR(r.deform[i].roll, rho, 0.1 * rho + 1e-3) << i;
      EXPECT_NEAR(r.tip_margin[i], std::min(side - r.deform[i].roll, rear), 1e-3)
          << rho << " " << i;
    }
  }
}

TEST(TraversabilityService, BadQueriesAreRefusedWithAReason) {
  r2d::TraversabilityService s(cfg(), nullptr);
  bool reply = false;
  // Before any region: answered, with no poses and the reason.
  std::vector<uint8_t> q = encode_query(5, {qp(1, 0, 0)});
  EXPECT_EQ(s.handle_query(q.data(), q.size(), 100, &reply), r2d::Reason::kAccepted);
  ASSERT_TRUE(reply);
  EXPECT_EQ(decode_reply(s).status, r2d::pose_reply_t::STATUS_NO_MAP);

  // One pose over the maximum: refused from the header.
  std::vector<r2d::query_pose_t> many(static_cast<size_t>(cfg().onboard.max_query_poses) + 1,
                                      qp(1, 0, 0));
  q = encode_query(6, many);
  EXPECT_EQ(s.handle_query(q.data(), q.size(), 100, &reply), r2d::Reason::kTooLarge);
  ASSERT_TRUE(reply);
  r2d::pose_reply_t r = decode_reply(s);
  EXPECT_EQ(r.request_id, 6);
  EXPECT_EQ(r.status, r2d::pose_reply_t::STATUS_TOO_MANY);
  EXPECT_EQ(r.nposes, 0);
  EXPECT_NE(r.reason.find("1001 poses"), std::string::npos) << r.reason;

  // A header that claims 2^31 - 1 poses with none behind it: the same, at once.
  q = encode_query(7, {});
  for (int i = 24; i < 28; ++i) q[i] = i == 24 ? 0x7f : 0xff;
  EXPECT_EQ(s.handle_query(q.data(), q.size(), 100, &reply), r2d::Reason::kTooLarge);
  EXPECT_EQ(decode_reply(s).request_id, 7);

  // A NaN heading among valid poses.
  q = encode_query(8, {qp(1, 0, 0), qp(1, 0, std::numeric_limits<double>::quiet_NaN())});
  EXPECT_EQ(s.handle_query(q.data(), q.size(), 100, &reply), r2d::Reason::kNonFinite);
  r = decode_reply(s);
  EXPECT_EQ(r.status, r2d::pose_reply_t::STATUS_BAD_POSE);
  EXPECT_NE(r.reason.find("pose 1"), std::string::npos) << r.reason;

  // Truncated and foreign payloads: counted, no reply to address.
  q = encode_query(9, {qp(1, 0, 0), qp(2, 0, 0)});
  EXPECT_EQ(s.handle_query(q.data(), q.size() - 5, 100, &reply), r2d::Reason::kSizeMismatch);
  EXPECT_FALSE(reply);
  const uint8_t junk[40] = {1, 2, 3};
  EXPECT_EQ(s.handle_query(junk, sizeof junk, 100, &reply), r2d::Reason::kDecodeFailed);
  EXPECT_FALSE(reply);
  EXPECT_EQ(s.handle_query(junk, 3, 100, &reply), r2d::Reason::kDecodeFailed);
}

TEST(TraversabilityService, TheProcessCountsQueriesAndReportsItsStages) {
  std::FILE* quiet = std::fopen("/dev/null", "w");
  r2d::OnboardProcess p(cfg(), r2d::status_t::MODE_REPLAY, quiet);
  p.start(0);
  std::vector<r2d::query_pose_t> many(static_cast<size_t>(cfg().onboard.max_query_poses) + 1,
                                      qp(1, 0, 0));
  const std::vector<uint8_t> big = encode_query(1, many), ok = encode_query(2, {qp(0, 0, 0)});
  EXPECT_TRUE(p.handle(cfg().channels.query.c_str(), big.data(), big.size(), 10));
  EXPECT_TRUE(p.reply_pending());
  r2d::pose_reply_t r;
  const r2d::EncodedMessage m = p.take_reply();
  ASSERT_GT(r.decode(m.data, 0, static_cast<int>(m.size)), 0);
  EXPECT_EQ(r.status, r2d::pose_reply_t::STATUS_TOO_MANY);
  EXPECT_FALSE(p.reply_pending());
  EXPECT_TRUE(p.handle(cfg().channels.query.c_str(), ok.data(), ok.size(), 20));
  EXPECT_TRUE(p.reply_pending());
  const r2d::ChannelCounters& k = p.counters(r2d::kQueryChannel);
  EXPECT_EQ(k.received, 2);
  EXPECT_EQ(k.accepted, 1);
  EXPECT_EQ(k.rejected[static_cast<int>(r2d::Reason::kTooLarge)], 1);
  r2d::status_t s;
  const r2d::EncodedMessage e = p.encode_status(30, false);
  ASSERT_GT(s.decode(e.data, 0, static_cast<int>(e.size)), 0);
  ASSERT_EQ(s.nchannels, 5);
  EXPECT_EQ(s.channels[r2d::kQueryChannel].channel, cfg().channels.query);
  EXPECT_EQ(s.channels[r2d::kQueryChannel].rejected[static_cast<int>(r2d::Reason::kTooLarge)], 1);
  ASSERT_EQ(s.nstages, 6);  // and color, last
  EXPECT_EQ(s.stage_name[4], "query");
  EXPECT_EQ(s.stage_runs[4], 2);
  EXPECT_EQ(s.model_id, "");
  std::fclose(quiet);
}

// How old a map is, said where it is used: a refresh resting on a pose
// received at t_rx and published at t_pub carries age t_pub - t_rx (stamped
// in place at publication, together with the count of refreshes skipped),
// a reply says which map it answers from and how old that map's inputs
// are; periods that pass while a refresh overruns are counted, not run.
TEST(TraversabilityService, MapsAndRepliesSayHowOldTheirInputsAre) {
  const r2d::ElevationGrid g = r2d::test::fractal_terrain(cfg());
  r2d::TraversabilityService s(cfg(), nullptr);  // 1 Hz
  const int64_t t_rx = 5'000'000, t0 = t_rx + 40'000;
  EXPECT_EQ(s.age_at(t0), -1.f);        // no region yet
  EXPECT_EQ(s.periods_overdue(t0), 0);  // nor a schedule
  ASSERT_GT(s.refresh(g, pose_at(0, 0, 0, 777), t0, false, nullptr, nullptr, t_rx).size, 0u);
  const int64_t t_pub = t0 + 250'000;
  r2d::traversability_map_t map;
  r2d::EncodedBytes b = s.stamp(t_pub, 3);
  ASSERT_GT(map.decode(b.data, 0, static_cast<int>(b.size)), 0);
  EXPECT_EQ(map.utime, 777);
  EXPECT_FLOAT_EQ(map.age, 0.29f);
  EXPECT_EQ(map.refreshes_skipped, 3);
  // Stamped again later: the same map, older.
  b = s.stamp(t_pub + 1'000'000, 4);
  ASSERT_GT(map.decode(b.data, 0, static_cast<int>(b.size)), 0);
  EXPECT_FLOAT_EQ(map.age, 1.29f);
  EXPECT_EQ(map.refreshes_skipped, 4);
  EXPECT_GT(map.nvalues, 1000);
  const std::vector<uint8_t> q = encode_query(9, {qp(2.5, 0.1, 0.2)});
  bool reply = false;
  ASSERT_EQ(s.handle_query(q.data(), q.size(), t_rx + 2'000'000, &reply), r2d::Reason::kAccepted);
  const r2d::pose_reply_t r = decode_reply(s);
  EXPECT_EQ(r.map_utime, 777);
  EXPECT_FLOAT_EQ(r.map_age, 2.0f);
  // The next refresh was due at t0 + 1 s; at t0 + 3.5 s two more periods
  // have passed without one starting.
  EXPECT_EQ(s.periods_overdue(t0 + 900'000), 0);
  EXPECT_EQ(s.periods_overdue(t0 + 1'000'000), 0);
  EXPECT_EQ(s.periods_overdue(t0 + 3'500'000), 2);
}

// Whether an output had colour: a depth-only rover's maps and replies say
// none; with colour fused but a model that does not take it, mapped; with an
// appearance model, used - at the nodes with colour under them (the ground
// painted up to x = 2.5 m), not beyond it, where such a model's estimate is
// rigid only; the share is of the known nodes.
TEST(TraversabilityService, MapsAndRepliesSayWhetherTheyHadColour) {
  r2d::Config c = cfg();
  c.model_inputs = "appearance";
  const r2d::ElevationGrid g = r2d::test::fractal_terrain(c);
  r2d::ColorGrid col(g);
  r2d::test::paint_colour(g, &col, 0, 2.5);
  const std::vector<uint8_t> q = encode_query(5, {qp(1.2, 0.0, 0.0), qp(4.2, 0.0, 0.0)});
  auto run = [&](const r2d::R2dModel* m, const r2d::ColorGrid* colour, r2d::pose_reply_t* reply) {
    r2d::TraversabilityService s(c, m);
    bool sent = false;
    EXPECT_EQ(s.handle_query(q.data(), q.size(), 10, &sent), r2d::Reason::kAccepted);
    EXPECT_EQ(decode_reply(s).color, r2d::pose_reply_t::COLOR_NONE);  // no map yet
    const r2d::EncodedBytes b = s.refresh(g, pose_at(0, 0, 0, 1000), 1000, false, nullptr, nullptr,
                                          -1, colour, nullptr, colour != nullptr);
    r2d::traversability_map_t map;
    EXPECT_GT(map.decode(b.data, 0, static_cast<int>(b.size)), 0);
    EXPECT_EQ(s.handle_query(q.data(), q.size(), 2000, &sent), r2d::Reason::kAccepted);
    *reply = decode_reply(s);
    // The share, counted over the region's nodes by their place.
    long long known = 0, colored = 0, near_ok = 0, far_rigid = 0;
    const r2d::TraversabilityRegion& reg = s.region();
    for (int h = 0; h < reg.pub_headings(); ++h)
      for (int r = 0; r < reg.pub_rows(); ++r)
        for (int cc = 0; cc < reg.pub_cols(); ++cc) {
          const r2d::NodeEstimate& e = reg.at(h, r, cc);
          if (e.status == r2d::kNodeUnknown) continue;
          ++known;
          colored += e.color;
          const double x = map.origin_x + cc * map.resolution;
          if (x < 1.5 && e.status == r2d::kNodeOk) near_ok += e.color == 1;
          if (x > 3.5) far_rigid += e.color == 0 && e.status == r2d::kNodeRigidOnly;
        }
    EXPECT_FLOAT_EQ(map.color_share,
                    static_cast<float>(static_cast<double>(colored) / static_cast<double>(known)));
    if (map.color == r2d::traversability_map_t::COLOR_USED) {
      EXPECT_GT(near_ok, 1000);
      EXPECT_GT(far_rigid, 1000);
    }
    return map;
  };
  r2d::pose_reply_t r;
  // A depth-only rover (no colour stream), a paper model.
  const r2d::R2dModel paper = r2d::test::small_model(1, c);
  r2d::traversability_map_t map = run(&paper, nullptr, &r);
  EXPECT_EQ(map.color, r2d::traversability_map_t::COLOR_NONE);
  EXPECT_EQ(map.color_share, 0.f);
  EXPECT_EQ(r.color, r2d::pose_reply_t::COLOR_NONE);
  EXPECT_EQ(r.pose_color[0], 0);
  // Colour fused, a paper model: mapped, never used.
  map = run(&paper, &col, &r);
  EXPECT_EQ(map.color, r2d::traversability_map_t::COLOR_MAPPED);
  EXPECT_EQ(map.color_share, 0.f);
  EXPECT_EQ(r.color, r2d::pose_reply_t::COLOR_MAPPED);
  EXPECT_EQ(r.pose_color[0], 0);
  EXPECT_EQ(r.pose_status[0], r2d::pose_reply_t::POSE_OK);
  // An appearance model: used where the ground had colour, not beyond.
  const r2d::R2dModel app = r2d::test::small_model(3, c, 12, r2d::R2dInputSet::kAppearance);
  map = run(&app, &col, &r);
  EXPECT_EQ(map.color, r2d::traversability_map_t::COLOR_USED);
  EXPECT_GT(map.color_share, 0.2f);
  EXPECT_LT(map.color_share, 0.8f);
  EXPECT_EQ(r.color, r2d::pose_reply_t::COLOR_USED);
  EXPECT_EQ(r.pose_status[0], r2d::pose_reply_t::POSE_OK);
  EXPECT_EQ(r.pose_color[0], 1);
  EXPECT_EQ(r.pose_status[1], r2d::pose_reply_t::POSE_RIGID_ONLY);
  EXPECT_EQ(r.pose_color[1], 0);
}
