#include "core/verdict.hpp"

#include <algorithm>
#include <cmath>

namespace r2d {

const std::array<const char*, kLimits> kLimitNames = {"tilt",   "bogie_left", "bogie_right",
                                                      "rocker", "clearance",  "tip_margin"};

double worst_tilt(double roll, double pitch, double roll_half, double pitch_half) {
  // Tilt grows with |roll| and |pitch| (cos is falling on [0, pi/2]): the
  // corner of the box farthest from level.
  const double r = std::min(std::fabs(roll) + roll_half, M_PI / 2);
  const double p = std::min(std::fabs(pitch) + pitch_half, M_PI / 2);
  return std::acos(std::clamp(std::cos(r) * std::cos(p), -1.0, 1.0));
}

PoseVerdict judge(const LimitsConfig& lim, const PoseBounds& b) {
  auto below = [](double worst, double limit, double floor) {  // worst must stay <= limit
    return (limit - worst) / std::max(limit, floor);
  };
  auto above = [](double worst, double limit, double floor) {  // worst must stay >= limit
    return (worst - limit) / std::max(limit, floor);
  };
  constexpr double kAngleFloor = 0.05, kLengthFloor = 0.01;
  PoseVerdict v;
  v.slack_of[0] =
      below(worst_tilt(b.angle[0], b.angle[1], b.half[0], b.half[1]), lim.max_tilt, kAngleFloor);
  v.slack_of[1] = below(std::fabs(b.angle[2]) + b.half[2], lim.max_bogie, kAngleFloor);
  v.slack_of[2] = below(std::fabs(b.angle[3]) + b.half[3], lim.max_bogie, kAngleFloor);
  v.slack_of[3] = below(std::fabs(b.rocker), lim.max_rocker, kAngleFloor);
  v.slack_of[4] = above(b.clearance, lim.min_clearance, kLengthFloor);
  v.slack_of[5] = above(b.tip_margin_lower, lim.min_tip_margin, kAngleFloor);
  int worst = 0;
  for (int i = 1; i < kLimits; ++i)
    if (v.slack_of[i] < v.slack_of[worst]) worst = i;
  v.binding = static_cast<Limit>(worst);
  v.slack = v.slack_of[worst];
  // A NaN anywhere (nothing to compare) is no verdict.
  bool finite = true;
  for (double s : v.slack_of) finite &= std::isfinite(s);
  v.verdict = !finite ? Verdict::kUnknown : v.slack < 0 ? Verdict::kUnsafe : Verdict::kSafe;
  if (!finite) v.binding = Limit::kNone;
  return v;
}

}  // namespace r2d
