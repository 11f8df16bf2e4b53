// The static tip-over margin against closed forms (a level rover, a rover
// across a side slope and up a slope) and against a brute-force search over
// gravity's directions that knows nothing of cones or faces: for each
// direction, does the line through the centre of mass along it pass through
// the contacts' support polygon?
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "core/kinematics/tip_over.hpp"
#include "support/default_config.hpp"

namespace {

using r2d::kNumWheels;
using Contacts = std::array<Eigen::Vector3d, kNumWheels>;

const r2d::RoverGeometry& rover() { return r2d::test::default_config().rover; }

// Whether the line through c along direction g meets the convex hull of the
// contacts: seen along g, c must not be separable from them by any line
// through two contacts (every contact on one side, c strictly on the other).
bool stands(const Contacts& p, const Eigen::Vector3d& c, const Eigen::Vector3d& g) {
  const Eigen::Vector3d a = g.unitOrthogonal(), b = g.cross(a);
  std::array<Eigen::Vector2d, kNumWheels> q;
  for (int k = 0; k < kNumWheels; ++k) q[k] = {p[k].dot(a), p[k].dot(b)};
  const Eigen::Vector2d o(c.dot(a), c.dot(b));
  for (int i = 0; i < kNumWheels; ++i) {
    for (int j = 0; j < kNumWheels; ++j) {
      const Eigen::Vector2d e = q[j] - q[i];
      if (i == j || e.norm() < 1e-12) continue;
      auto side = [&](const Eigen::Vector2d& x) {
        return e.x() * (x.y() - q[i].y()) - e.y() * (x.x() - q[i].x());
      };
      bool all_left = true;
      for (int k = 0; k < kNumWheels; ++k) all_left = all_left && side(q[k]) >= -1e-12;
      if (all_left && side(o) < 0) return false;
    }
  }
  return true;
}

// The brute force: the smallest turn of gravity (from its direction at
// roll, pitch) that changes whether the rover stands, sweeping the turn's
// direction (0.25 deg apart) at each turn angle, stepped out coarsely and
// then within the first coarse step that changes it by `fine`; negative if
// it does not stand.
double brute_force_margin(const Contacts& p, const Eigen::Vector3d& c, double roll, double pitch,
                          double fine) {
  const Eigen::Matrix3d r = r2d::body_to_world(r2d::Attitude{roll, pitch, 0.0});
  const Eigen::Vector3d g = r.transpose() * Eigen::Vector3d(0, 0, -1);
  const bool now = stands(p, c, g);
  const Eigen::Vector3d a = g.unitOrthogonal(), b = g.cross(a);
  auto changes_at = [&](double t) {
    for (int k = 0; k < 1440; ++k) {
      const double az = 2 * M_PI * k / 1440;
      const Eigen::Vector3d axis = std::cos(az) * a + std::sin(az) * b;
      if (stands(p, c, Eigen::AngleAxisd(t, axis) * g) != now) return true;
    }
    return false;
  };
  const double coarse = 0.02;
  for (double t = coarse; t < M_PI / 2; t += coarse) {
    if (!changes_at(t)) continue;
    for (double s = t - coarse + fine; s <= t + fine / 2; s += fine) {
      if (changes_at(s)) return now ? s - fine / 2 : -(s - fine / 2);
    }
  }
  return now ? M_PI / 2 : -M_PI / 2;
}

TEST(TipOver, WheelsTouchTheGroundARadiusFromTheirAxlesSquareToTheirLink) {
  const r2d::RoverGeometry& g = rover();
  const Contacts level = r2d::wheel_contacts_body(g, r2d::Joints{});
  const auto axles = r2d::axle_centres_body(g, r2d::Joints{});
  for (int w = 0; w < kNumWheels; ++w) {
    EXPECT_NEAR((axles[w] - level[w]).norm(), g.wheel_radius, 1e-12);
    EXPECT_NEAR(level[w].z(), g.axle_z - g.wheel_radius, 1e-12) << w;
  }
  // An inclined bogie: both its contacts lie on the line parallel to it a
  // radius away, as on ground parallel to the bogie.
  r2d::Joints j;
  j.rocker = 0.1;
  j.bogie_left = 0.25;
  const Contacts p = r2d::wheel_contacts_body(g, j);
  const auto ax = r2d::axle_centres_body(g, j);
  const Eigen::Vector3d link = (ax[r2d::kLM] - ax[r2d::kLR]).normalized();
  EXPECT_NEAR((p[r2d::kLM] - p[r2d::kLR]).normalized().dot(link), 1.0, 1e-12);
  const Eigen::Vector3d off = p[r2d::kLR] - ax[r2d::kLR];
  EXPECT_NEAR(off.norm(), g.wheel_radius, 1e-12);
  EXPECT_NEAR(off.dot(link), 0.0, 1e-12);
  EXPECT_LT(off.z(), 0.0);
  // Lateral positions are the track's, whatever the joints.
  for (int w = 0; w < kNumWheels; ++w) {
    EXPECT_DOUBLE_EQ(std::fabs(p[w].y()), g.half_track);
  }
}

TEST(TipOver, ALevelRoverAndOneOnASideSlopeOrUpASlopeTipAtTheirClosedFormAngles) {
  const r2d::RoverGeometry& g = rover();
  const Contacts p = r2d::wheel_contacts_body(g, r2d::Joints{});
  const double ground = g.axle_z - g.wheel_radius;
  const Eigen::Vector3d com(-0.03, 0.0, 0.15);
  const double h = com.z() - ground;
  const double side = std::atan(g.half_track / h);
  const double front = std::atan((g.front_wheel_x - com.x()) / h);
  const double rear = std::atan((com.x() - g.rear_wheel_x) / h);
  ASSERT_LT(rear, side);  // this rover tips backwards first on level ground
  const r2d::TipOverMargin level = r2d::tip_over_margin(p, com, 0.0, 0.0);
  EXPECT_NEAR(level.angle, std::min({side, front, rear}), 1e-12);
  EXPECT_EQ(level.from, r2d::kLR);  // the rear axle, left to right seen from above
  EXPECT_EQ(level.to, r2d::kRR);

  // Across a side slope, left side up (positive roll): the right-hand edge,
  // whose margin falls by the roll.
  for (double roll : {0.1, 0.3, 0.6}) {
    const r2d::TipOverMargin m = r2d::tip_over_margin(p, com, roll, 0.0);
    const double expect = std::min({side - roll, front, rear});  // the fore/aft edges not square
    EXPECT_LE(m.angle, expect + 1e-12) << roll;
    if (side - roll < rear - 0.05) {
      EXPECT_NEAR(m.angle, side - roll, 1e-12) << roll;
      EXPECT_EQ(m.from, r2d::kRR);
      EXPECT_EQ(m.to, r2d::kRF);
    }
  }
  // Beyond the tip angle the margin is negative by as much.
  EXPECT_NEAR(r2d::tip_over_margin(p, com, -(side + 0.05), 0.0).angle, -0.05, 1e-12);
  // Nose up (negative pitch) brings the rear edge closer by the pitch.
  EXPECT_NEAR(r2d::tip_over_margin(p, com, 0.0, -0.2).angle, rear - 0.2, 1e-12);
  EXPECT_NEAR(r2d::tip_over_margin(p, com, 0.0, 0.2).angle, std::min(rear + 0.2, front - 0.2),
              1e-12);
}

// The default centre of mass is where this geometry gets the static
// stability NASA/JPL states for Curiosity's rocker-bogie, "at least 45
// degrees in any direction" (config/r2d-default.yaml): level, it tips at
// 45 deg sideways, forwards and backwards alike, by the closed form and by
// the brute force.
TEST(TipOver, TheDefaultCentreOfMassTipsAtTheStatedFortyFiveDegreesEveryWay) {
  const r2d::RoverGeometry& g = rover();
  const Contacts p = r2d::wheel_contacts_body(g, r2d::Joints{});
  const Eigen::Vector3d com(g.com_xyz[0], g.com_xyz[1], g.com_xyz[2]);
  const double h = com.z() - (g.axle_z - g.wheel_radius);
  const double quarter = M_PI / 4;
  EXPECT_NEAR(std::atan(g.half_track / h), quarter, 1e-9);
  EXPECT_NEAR(std::atan((g.front_wheel_x - com.x()) / h), quarter, 1e-9);
  EXPECT_NEAR(std::atan((com.x() - g.rear_wheel_x) / h), quarter, 1e-9);
  EXPECT_NEAR(r2d::tip_over_margin(p, com, 0.0, 0.0).angle, quarter, 1e-9);
  EXPECT_NEAR(brute_force_margin(p, com, 0.0, 0.0, 0.002), quarter, 0.003);
  // A 30 deg cross slope (the tilt limit the same source gives its fault
  // protection) leaves 15 deg; the 10 deg margin limit breaks past 35 deg.
  EXPECT_NEAR(r2d::tip_over_margin(p, com, M_PI / 6, 0.0).angle, M_PI / 12, 1e-9);
}

TEST(TipOver, MarginIsTheSmallestTurnOfGravityThatTipsTheRoverByBruteForce) {
  const r2d::RoverGeometry& g = rover();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double step = 0.001;
  int negative = 0, drawn = 0;
  double worst = 0;  // |margin - brute force| where the rover stands
  for (int trial = 0; trial < 40; ++trial) {
    r2d::Joints j;
    j.rocker = 0.3 * u(rng);
    j.bogie_left = 0.5 * u(rng);
    j.bogie_right = 0.5 * u(rng);
    const Eigen::Vector3d com(0.1 * u(rng), 0.05 * u(rng), 0.15 + 0.1 * u(rng));
    const double roll = 0.7 * u(rng), pitch = 0.7 * u(rng);
    const Contacts p = r2d::wheel_contacts_body(g, j);
    // Only a rover whose wheels are all below its centre of mass: the brute
    // force's line through it would meet the polygon above it otherwise.
    const Eigen::Vector3d down =
        r2d::body_to_world(r2d::Attitude{roll, pitch, 0.0}).transpose() * Eigen::Vector3d(0, 0, -1);
    bool below = true;
    for (const Eigen::Vector3d& c : p) below = below && (c - com).dot(down) > 0;
    if (!below) continue;
    ++drawn;
    const r2d::TipOverMargin m = r2d::tip_over_margin(p, com, roll, pitch);
    const double brute = brute_force_margin(p, com, roll, pitch, step);
    negative += brute < 0;
    ASSERT_GE(m.from, 0) << trial << " roll " << roll << " pitch " << pitch << " com "
                         << com.transpose() << " joints " << j.rocker << " " << j.bogie_left << " "
                         << j.bogie_right;
    if (brute > 0) {
      // Inside: the distance to the cone's nearest face is the distance to
      // its boundary (within the search's step).
      EXPECT_NEAR(m.angle, brute, step) << trial;  // brute: the midpoint of its step
      worst = std::max(worst, std::fabs(m.angle - brute));
    } else {
      // Outside: the signed distance to the faces' planes is negative and no
      // further from zero than the true distance back in.
      EXPECT_LT(m.angle, 0.0) << trial;
      EXPECT_GE(m.angle, brute - step) << trial;
    }
  }
  std::printf("%d configurations, %d tipped; worst |margin - brute force| standing %.5f rad\n",
              drawn, negative, worst);
  EXPECT_GE(drawn, 30);
  EXPECT_GT(negative, 0);  // the draw reaches tipped configurations too
  EXPECT_LT(negative, 15);
}

// The sigma a prediction's margin carries, against Monte Carlo: the four
// angles drawn independently about the prediction with their sigma, the
// margin's spread over the draws.
TEST(TipOver, TheMarginsSigmaIsTheSpreadOfTheMarginOverTheAnglesSigma) {
  const r2d::RoverGeometry& g = rover();
  std::mt19937 rng(3);
  std::normal_distribution<double> n01(0.0, 1.0);
  const std::array<std::array<double, 4>, 3> at = {
      {{0.10, -0.05, 0.08, -0.12}, {0.35, 0.10, -0.20, 0.15}, {-0.05, -0.30, 0.25, 0.05}}};
  const std::array<double, 4> sd = {0.01, 0.015, 0.03, 0.03};
  for (const auto& a : at) {
    const r2d::TipOverEstimate e = r2d::tip_over_estimate(g, a, sd, 0.04);
    ASSERT_GE(e.margin.from, 0);
    double s1 = 0, s2 = 0;
    const int draws = 20000;
    for (int k = 0; k < draws; ++k) {
      std::array<double, 4> d = a;
      for (int i = 0; i < 4; ++i) d[i] += sd[i] * n01(rng);
      const double m = r2d::tip_over_estimate(g, d, {0, 0, 0, 0}, 0.04).margin.angle;
      s1 += m;
      s2 += m * m;
    }
    const double mc = std::sqrt(s2 / draws - (s1 / draws) * (s1 / draws));
    EXPECT_NEAR(e.sd, mc, 0.05 * mc) << a[0] << " " << a[1];
    EXPECT_GT(e.sd, 0.5 * sd[0]);
  }
}

TEST(TipOver, OnALineTheRoverIsOnTheBrinkAndAroundItsCentreOfMassAsGoodAsTipped) {
  Contacts line;
  for (int w = 0; w < kNumWheels; ++w) line[w] = Eigen::Vector3d(0.1 * w, 0.0, -0.2);
  EXPECT_NEAR(r2d::tip_over_margin(line, Eigen::Vector3d(0.2, 0.0, 0.1), 0, 0).angle, 0.0, 1e-12);
  const Contacts around = {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(-1, 0, 0),
                           Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0, -1, 0),
                           Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0, 0, -1)};
  const r2d::TipOverMargin m = r2d::tip_over_margin(around, Eigen::Vector3d::Zero(), 0, 0);
  EXPECT_EQ(m.from, -1);
  EXPECT_DOUBLE_EQ(m.angle, -M_PI / 2);
  // Upside down: beyond every edge, by at least the level rover's margin.
  const Contacts level = r2d::wheel_contacts_body(rover(), r2d::Joints{});
  const Eigen::Vector3d com(0, 0, 0.15);
  EXPECT_LE(r2d::tip_over_margin(level, com, M_PI, 0).angle,
            -r2d::tip_over_margin(level, com, 0, 0).angle + 1e-12);
}

}  // namespace
