#include "core/model/r2d_bounds.hpp"

#include <cmath>

namespace r2d {

const std::array<const char*, kBoundQuantities> kBoundQuantityNames = {
    "roll", "pitch", "bogie_left", "bogie_right", "tip_margin"};

const char* bound_kind_name(BoundKind k) {
  return k == BoundKind::kWorstGround ? "worst_ground" : "marginal";
}

bool parse_bound_kind(const std::string& name, BoundKind* out) {
  for (BoundKind k : {BoundKind::kMarginal, BoundKind::kWorstGround})
    if (name == bound_kind_name(k)) {
      *out = k;
      return true;
    }
  return false;
}

int bound_level(double confidence) {
  for (int l = 0; l < kBoundLevels; ++l)
    if (std::fabs(confidence - kBoundConfidence[l]) < 1e-9) return l;
  return -1;
}

double normal_bound_multiplier(int level, int quantity) {
  // Standard normal quantiles: two-sided 95 / 99 %, one-sided 95 / 99 %.
  static constexpr double kTwo[kBoundLevels] = {1.959963984540054, 2.5758293035489004};
  static constexpr double kOne[kBoundLevels] = {1.6448536269514722, 2.3263478740408408};
  return quantity == kBoundMargin ? kOne[level] : kTwo[level];
}

R2dBounds R2dBounds::normal() {
  R2dBounds b;
  for (int kind = 0; kind < kBoundKinds; ++kind)
    for (int l = 0; l < kBoundLevels; ++l)
      for (int q = 0; q < kBoundQuantities; ++q) {
        const double k = normal_bound_multiplier(l, q);
        b.rigid[kind][l][q] = k;
        for (int g = 0; g < kBoundGroups; ++g) b.deform[kind][l][g][q] = k;
      }
  return b;
}

R2dBounds R2dBounds::for_com(const std::array<double, 3>& com) const {
  R2dBounds b = *this;
  bool same = true;
  for (int i = 0; i < 3; ++i) same &= std::fabs(com[i] - com_xyz[i]) < 1e-9;
  if (same && margin_calibrated) return b;
  b.margin_calibrated = false;
  for (int kind = 0; kind < kBoundKinds; ++kind)
    for (int l = 0; l < kBoundLevels; ++l) {
      b.rigid[kind][l][kBoundMargin] = normal_bound_multiplier(l, kBoundMargin);
      for (int g = 0; g < kBoundGroups; ++g)
        b.deform[kind][l][g][kBoundMargin] = normal_bound_multiplier(l, kBoundMargin);
    }
  return b;
}

}  // namespace r2d
