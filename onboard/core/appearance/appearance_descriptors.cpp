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

AppearancePool AppearanceDescriptors::pool(const ElevationGrid& grid, const ColorGrid& color,
                                           int64_t gx, int64_t gy, int bin, int area) const {
  AppearancePool p;
  const auto& cells = cells_[static_cast<size_t>(bin)][static_cast<size_t>(area)];
  p.cells = cells.size();
  for (const auto& [dx, dy] : cells) {
    if (!grid.inside(gx + dx, gy + dy)) continue;
    const ColorCell& c = color.cell(grid.index(gx + dx, gy + dy));
    if (c.count == 0) continue;
    ++p.seen;
    const double k = c.count;
    p.n += k;
    p.r += k * c.r;
    p.g += k * c.g;
    p.e += k * c.e;
    p.m2_e += c.m2_e;
  }
  return p;
}

bool AppearanceDescriptors::finish(const AppearancePool (&pools)[kAppearanceAreas],
                                   const ColorReference& ref, double* out) {
  if (ref.pixels <= 0 || ref.texture < kMinReferenceTexture) return false;
  for (int a = 0; a < kAppearanceAreas; ++a) {
    const AppearancePool& p = pools[a];
    const double need = a == kAreaChassis ? kMinChassisShare : kMinWheelShare;
    if (p.cells == 0 || static_cast<double>(p.seen) < need * static_cast<double>(p.cells))
      return false;
  }
  for (int a = 0; a < kAppearanceAreas; ++a) {
    const AppearancePool& p = pools[a];
    double* o = out + a * kAppearancePerArea;
    o[0] = p.r / p.n - ref.r;
    o[1] = p.g / p.n - ref.g;
    o[2] = p.e / p.n;
    o[3] = std::sqrt(p.m2_e / p.n) / ref.texture;
  }
  return true;
}

bool AppearanceDescriptors::at_cell(const ElevationGrid& grid, const ColorGrid& color, int64_t gx,
                                    int64_t gy, int bin, double* out) const {
  if (bin < 0 || bin >= bins_) return false;
  const AppearancePool pools[kAppearanceAreas] = {pool(grid, color, gx, gy, bin, kAreaLeftWheels),
                                                  pool(grid, color, gx, gy, bin, kAreaRightWheels),
                                                  pool(grid, color, gx, gy, bin, kAreaChassis)};
  return finish(pools, color.reference(), out);
}

}  // namespace r2d
