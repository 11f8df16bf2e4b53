// A pose's verdict against the rover's limits (LimitsConfig): safe only
// where every limit holds on the configuration's conservative bounds - the
// worst tilt inside the roll and pitch bounds, each bogie's bound, the
// tip-over margin's lower bound - unsafe where one of them breaks, and the
// limit that binds with how much of it is left. The rocker and the belly
// clearance are DEM-Kin's on the rigid map: nothing learnt predicts them
// and they carry no bound (sinkage lowers the clearance; the limit should
// leave room for it). Whether a pose can be judged at all (known, fresh) is
// the caller's: judge() is told only what to compare.
#pragma once

#include <array>
#include <cstdint>

#include "core/config.hpp"
#include "core/kinematics/kin_gp_ve.hpp"

namespace r2d {

enum class Verdict : int8_t { kSafe = 0, kUnsafe = 1, kUnknown = 2 };
enum class Limit : int8_t {
  kNone = -1,
  kTilt = 0,
  kBogieLeft = 1,
  kBogieRight = 2,
  kRocker = 3,
  kClearance = 4,
  kTipMargin = 5,
};
constexpr int kLimits = 6;
extern const std::array<const char*, kLimits> kLimitNames;

// What a verdict reads at a pose.
struct PoseBounds {
  // Roll, pitch, bogie left and right: the mean and the bound's half-width
  // (rad).
  std::array<double, kNumAngles> angle{}, half{};
  double rocker = 0;            // rad, DEM-Kin's
  double clearance = 0;         // m, DEM-Kin's belly clearance
  double tip_margin_lower = 0;  // rad, the margin's lower bound
};

struct PoseVerdict {
  Verdict verdict = Verdict::kUnknown;
  Limit binding = Limit::kNone;
  // Each limit's slack: what is left of it at the worst the bounds allow,
  // over the limit itself (at least 0.05 rad or 0.01 m, so that a limit of
  // 0 still has a scale); < 0: broken. slack is the binding limit's, the
  // smallest.
  double slack = 0;
  std::array<double, kLimits> slack_of{};
};

// The largest tilt of the body from vertical with roll and pitch anywhere
// within their bounds: acos(cos r cos p) at r = |roll| + roll_half,
// p = |pitch| + pitch_half (each capped at pi/2).
double worst_tilt(double roll, double pitch, double roll_half, double pitch_half);

PoseVerdict judge(const LimitsConfig& lim, const PoseBounds& b);

}  // namespace r2d
