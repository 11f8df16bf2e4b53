#include "appearance_descriptors.hpp"

#include <algorithm>
#include <cmath>

#include "core/kinematics/dem_kin.hpp"
#include "core/rocker_bogie.hpp"

namespace r2d {

const std::array<const char*, kAppearanceDescriptors> kAppearanceDescriptorNames = {
    "left_r_rel",    "left_g_rel",    "left_e",    "left_texture_rel",
    "right_r_rel",   "right_g_rel",   "right_e",   "right_texture_rel",
    "chassis_r_rel", "chassis_g_rel", "chassis_e", "chassis_texture_rel"};

AppearanceDescriptors::AppearanceDescriptors(const RoverGeometry& g, double resolution,
                                             int heading_bins, int chassis_half)
    : bins_(heading_bins), bin_w_(2.0 * M_PI / heading_bins), cells_(heading_bins) {
  const DemKin dem(g, resolution);
  for (int b = 0; b < bins_; ++b) {
    const DemKinPlan p = dem.plan(b * bin_w_);
    for (int w = 0; w < kNumWheels; ++w) {
      auto& side = cells_[b][w < kRF ? kAreaLeftWheels : kAreaRightWheels];
      for (const auto& c : p.wheel[w])
        if (std::find(side.begin(), side.end(), c) == side.end()) side.push_back(c);
    }
    auto& chassis = cells_[b][kAreaChassis];
    for (int dy = -chassis_half; dy <= chassis_half; ++dy)
      for (int dx = -chassis_half; dx <= chassis_half; ++dx) chassis.emplace_back(dx, dy);
  }
}

int AppearanceDescriptors::bin_of(double yaw) const {
  const long b = std::lround(yaw / bin_w_) % bins_;
  return static_cast<int>(b < 0 ? b + bins_ : b);
}

const std::vector<std::pair<int, int>>& AppearanceDescriptors::area_cells(int bin, int area) const {
  return cells_[static_cast<size_t>(bin)][static_cast<size_t>(area)];
}

bool AppearanceDescriptors::at(const ElevationGrid& grid, const ColorGrid& color, double x,
                               double y, double yaw, double* out) const {
  return at_cell(grid, color, grid.gx_of(x), grid.gy_of(y), bin_of(yaw), out);
}

bool AppearanceDescriptors::at_cell(const ElevationGrid& grid, const ColorGrid& color, int64_t gx,
                                    int64_t gy, int bin, double* out) const {
  if (bin < 0 || bin >= bins_) return false;
  const ColorReference ref = color.reference();
  if (ref.pixels <= 0 || ref.texture < kMinReferenceTexture) return false;
  double v[kAppearanceDescriptors];
  for (int a = 0; a < kAppearanceAreas; ++a) {
    const auto& cells = cells_[static_cast<size_t>(bin)][static_cast<size_t>(a)];
    double n = 0, r = 0, g = 0, e = 0, m2 = 0;
    size_t seen = 0;
    for (const auto& [dx, dy] : cells) {
      if (!grid.inside(gx + dx, gy + dy)) continue;
      const ColorCell& c = color.cell(grid.index(gx + dx, gy + dy));
      if (c.count == 0) continue;
      ++seen;
      const double k = c.count;
      n += k;
      r += k * c.r;
      g += k * c.g;
      e += k * c.e;
      m2 += c.m2_e;
    }
    const double need = a == kAreaChassis ? kMinChassisShare : kMinWheelShare;
    if (cells.empty() || static_cast<double>(seen) < need * static_cast<double>(cells.size()))
      return false;
    double* o = v + a * kAppearancePerArea;
    o[0] = r / n - ref.r;
    o[1] = g / n - ref.g;
    o[2] = e / n;
    o[3] = std::sqrt(m2 / n) / ref.texture;
  }
  std::copy(v, v + kAppearanceDescriptors, out);
  return true;
}

}  // namespace r2d
