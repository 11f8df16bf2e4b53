// Verdicts against the rover's limits (core/verdict.hpp): the worst tilt
// inside the roll and pitch bounds against a brute-force search over the
// box, each limit binding in turn with the slack worked by hand, a broken
// limit unsafe, nothing to compare unknown.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "core/verdict.hpp"

namespace {

// The body's tilt from vertical: the angle between its z axis and the
// world's, with the body at (roll, pitch) (Z-Y-X, any yaw).
double tilt_of(double roll, double pitch) {
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  return std::acos(std::clamp((R * Eigen::Vector3d::UnitZ()).z(), -1.0, 1.0));
}

r2d::PoseBounds level() {
  r2d::PoseBounds b;
  b.clearance = 0.17;
  b.tip_margin_lower = 0.8;
  return b;
}

}  // namespace

TEST(Verdict, WorstTiltIsTheLargestOverTheBoundsBox) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.5, 0.5), h(0, 0.2), t(-1, 1);
  for (int k = 0; k < 200; ++k) {
    const double r = u(rng), p = u(rng), hr = h(rng), hp = h(rng);
    double brute = 0;
    for (int i = 0; i <= 40; ++i)
      for (int j = 0; j <= 40; ++j)
        brute = std::max(brute, tilt_of(r + hr * (i / 20.0 - 1), p + hp * (j / 20.0 - 1)));
    const double w = r2d::worst_tilt(r, p, hr, hp);
    EXPECT_NEAR(w, brute, 1e-9) << r << " " << p;  // a corner of the grid is the box's corner
    // A pose inside the box is never tilted more.
    EXPECT_LE(tilt_of(r + hr * t(rng), p + hp * t(rng)), w + 1e-12);
  }
  EXPECT_DOUBLE_EQ(r2d::worst_tilt(0, 0, 0, 0), 0);
  EXPECT_NEAR(r2d::worst_tilt(0.3, 0, 0, 0), 0.3, 1e-12);
}

TEST(Verdict, EachLimitBindsInTurnWithItsSlack) {
  const r2d::LimitsConfig lim;  // the defaults: 30 deg tilt, 0.6 rad bogie, 0.35 rad rocker, ...
  {
    const r2d::PoseVerdict v = r2d::judge(lim, level());
    EXPECT_EQ(v.verdict, r2d::Verdict::kSafe);
    // Level: tilt, bogies and rocker keep all of theirs (slack 1); the
    // clearance (0.17 - 0.03) / 0.03, the margin (0.8 - 0.1745) / 0.1745.
    EXPECT_DOUBLE_EQ(v.slack_of[0], 1);
    EXPECT_DOUBLE_EQ(v.slack_of[3], 1);
    EXPECT_NEAR(v.slack_of[4], (0.17 - 0.03) / 0.03, 1e-12);
    EXPECT_NEAR(v.slack_of[5], (0.8 - 0.1745) / 0.1745, 1e-12);
    EXPECT_EQ(v.binding, r2d::Limit::kTilt);  // the first of the ties at 1
  }
  struct Case {
    const char* what;
    r2d::PoseBounds b;
    r2d::Limit binds;
    double slack;
  };
  std::vector<Case> cases;
  {
    r2d::PoseBounds b = level();
    b.angle[0] = 0.30;
    b.half[0] = 0.05;
    b.angle[1] = -0.2;
    b.half[1] = 0.1;
    cases.push_back({"tilt", b, r2d::Limit::kTilt,
                     (lim.max_tilt - std::acos(std::cos(0.35) * std::cos(0.3))) / lim.max_tilt});
  }
  {
    r2d::PoseBounds b = level();
    b.angle[2] = -0.5;
    b.half[2] = 0.15;  // |-0.5| + 0.15 = 0.65 > 0.6
    cases.push_back({"bogie left", b, r2d::Limit::kBogieLeft, (0.6 - 0.65) / 0.6});
  }
  {
    r2d::PoseBounds b = level();
    b.angle[3] = 0.4;
    b.half[3] = 0.1;
    cases.push_back({"bogie right", b, r2d::Limit::kBogieRight, (0.6 - 0.5) / 0.6});
  }
  {
    r2d::PoseBounds b = level();
    b.rocker = -0.3;
    cases.push_back({"rocker", b, r2d::Limit::kRocker, (0.35 - 0.3) / 0.35});
  }
  {
    r2d::PoseBounds b = level();
    b.clearance = 0.02;
    cases.push_back({"clearance", b, r2d::Limit::kClearance, (0.02 - 0.03) / 0.03});
  }
  {
    r2d::PoseBounds b = level();
    b.tip_margin_lower = 0.2;
    cases.push_back({"tip margin", b, r2d::Limit::kTipMargin, (0.2 - 0.1745) / 0.1745});
  }
  for (const Case& c : cases) {
    const r2d::PoseVerdict v = r2d::judge(lim, c.b);
    EXPECT_EQ(v.binding, c.binds) << c.what;
    EXPECT_NEAR(v.slack, c.slack, 1e-12) << c.what;
    EXPECT_EQ(v.verdict, c.slack < 0 ? r2d::Verdict::kUnsafe : r2d::Verdict::kSafe) << c.what;
    EXPECT_STREQ(r2d::kLimitNames[static_cast<int>(v.binding)],
                 std::string(c.what) == "bogie left"    ? "bogie_left"
                 : std::string(c.what) == "bogie right" ? "bogie_right"
                 : std::string(c.what) == "tip margin"  ? "tip_margin"
                                                        : c.what);
  }
}

TEST(Verdict, ABoundThatCrossesTheLimitIsUnsafeEvenWhenTheMeanIsNot) {
  const r2d::LimitsConfig lim;
  r2d::PoseBounds b = level();
  b.angle[2] = 0.55;  // the mean keeps 0.05 of the 0.6
  b.half[2] = 0.0;
  EXPECT_EQ(r2d::judge(lim, b).verdict, r2d::Verdict::kSafe);
  b.half[2] = 0.06;
  const r2d::PoseVerdict v = r2d::judge(lim, b);
  EXPECT_EQ(v.verdict, r2d::Verdict::kUnsafe);
  EXPECT_EQ(v.binding, r2d::Limit::kBogieLeft);
  // A limit of 0 has the floor's scale: 0.01 m of clearance.
  r2d::LimitsConfig zero = lim;
  zero.min_clearance = 0;
  r2d::PoseBounds c = level();
  c.clearance = -0.005;  // the belly in the ground
  const r2d::PoseVerdict z = r2d::judge(zero, c);
  EXPECT_EQ(z.binding, r2d::Limit::kClearance);
  EXPECT_NEAR(z.slack, -0.5, 1e-12);
}

TEST(Verdict, NothingToCompareIsUnknown) {
  r2d::PoseBounds b = level();
  b.half[1] = NAN;
  const r2d::PoseVerdict v = r2d::judge(r2d::LimitsConfig{}, b);
  EXPECT_EQ(v.verdict, r2d::Verdict::kUnknown);
  EXPECT_EQ(v.binding, r2d::Limit::kNone);
}
