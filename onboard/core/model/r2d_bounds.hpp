// Conservative bounds of a predicted configuration at a stated confidence:
// what a planner checks its limits against. A bound is mean +- k * sigma
// (the four angles, two-sided) and margin - k * sigma (the tip-over
// margin, one-sided: only a smaller margin than predicted is a hazard), the
// multiplier k chosen by split-conformal calibration (Vovk, Gammerman &
// Shafer, "Algorithmic Learning in a Random World", 2005; Lei, G'Sell,
// Rinaldo, Tibshirani & Wasserman, JASA 113, 2018; normalised scores as
// Papadopoulos et al., JAIR 40, 2011): on training states held out of the
// fit (the calibration's folds), the score |truth - mean| / sigma of each
// state, and k its ceil((n + 1) c) / n-th smallest - then a new state
// exchangeable with those lies outside with probability at most 1 - c. The
// calibration is per ground type the rover can tell apart (Mondrian: the
// model's own P(deform) below or above kBoundGroupSplit), so that a bound
// that is too wide on rigid ground and too narrow on sand is not averaged
// into one that is right for neither. Whatever widens sigma (inputs outside
// training, a thin map) widens the bound alike.
//
// Two kinds of bound. kMarginal holds its confidence over ground mixed as
// the training logs mixed it; where the rover cannot tell deformable ground
// from rigid (the paper's inputs: P(deform) ranks it no better than chance)
// it is too narrow on sand and too wide on rock, and a traverse with more
// sand than training sees more violations. kWorstGround holds it on each
// kind of ground separately, so on any mix: within a group, the largest of
// the multipliers calibrated on the states that deformed and on those that
// did not (the deformation label, the rover's own experience: |Kin-GP-VE -
// experienced| > the model's threshold; label-conditional calibration,
// Vovk, "Conditional validity of inductive conformal predictors", ACML
// 2012) - wider everywhere the rover cannot tell the two apart.
//
// Kin-GP-VE's own multipliers (the same scores on its residuals) bound a
// rigid-only answer. Without a calibration (a model before format 6, or
// none) the multipliers are the normal distribution's and say so
// (calibrated = false).
#pragma once

#include <array>
#include <string>

#include "core/kinematics/kin_gp_ve.hpp"

namespace r2d {

constexpr int kBoundLevels = 2;
constexpr std::array<double, kBoundLevels> kBoundConfidence = {0.95, 0.99};
constexpr int kBoundGroups = 2;  // the model's P(deform) below / at or above the split
constexpr double kBoundGroupSplit = 0.5;
constexpr int kBoundQuantities = kNumAngles + 1;  // roll, pitch, bogies, tip-over margin
constexpr int kBoundMargin = kNumAngles;
extern const std::array<const char*, kBoundQuantities> kBoundQuantityNames;
enum class BoundKind : int { kMarginal = 0, kWorstGround = 1 };
constexpr int kBoundKinds = 2;
const char* bound_kind_name(BoundKind k);
// false for an unknown name ("marginal", "worst_ground").
bool parse_bound_kind(const std::string& name, BoundKind* out);

// The level of a confidence (one of kBoundConfidence, to 1e-9); -1 if none.
int bound_level(double confidence);
inline int bound_group(double p_deform) { return p_deform >= kBoundGroupSplit ? 1 : 0; }
// The normal distribution's multiplier: two-sided for the angles, one-sided
// for the margin.
double normal_bound_multiplier(int level, int quantity);

using BoundMultipliers = std::array<double, kBoundQuantities>;

struct R2dBounds {
  bool calibrated = false;
  // [kind][level][group] for R2D-TTE's answers; [kind][level] for
  // Kin-GP-VE's.
  std::array<std::array<std::array<BoundMultipliers, kBoundGroups>, kBoundLevels>, kBoundKinds>
      deform{};
  std::array<std::array<BoundMultipliers, kBoundLevels>, kBoundKinds> rigid{};
  // Held-out states behind each group's and Kin-GP-VE's multipliers, and
  // of them those labelled deformed; a group (or, for kWorstGround, a
  // label within it) with fewer than kMinBoundRows takes the pooled ones.
  std::array<long long, kBoundGroups> rows{}, deformed_rows{};
  long long rigid_rows = 0;
  static constexpr long long kMinBoundRows = 200;
  // The centre of mass the margin's multipliers were calibrated with
  // (rover.com_xyz then; not part of the model's hash).
  std::array<double, 3> com_xyz{0, 0, 0};
  bool margin_calibrated = false;

  // The normal distribution's everywhere (calibrated false).
  static R2dBounds normal();
  // These bounds for a rover whose centre of mass is com: the margin's
  // multipliers revert to the normal distribution's unless it is the one
  // they were calibrated with.
  R2dBounds for_com(const std::array<double, 3>& com) const;
  // The multiplier of an answer's sigma; rigid_only: Kin-GP-VE's answer.
  double multiplier(BoundKind kind, int level, bool rigid_only, double p_deform,
                    int quantity) const {
    const int k = static_cast<int>(kind);
    return rigid_only ? rigid[k][level][quantity]
                      : deform[k][level][bound_group(p_deform)][quantity];
  }
};

}  // namespace r2d
