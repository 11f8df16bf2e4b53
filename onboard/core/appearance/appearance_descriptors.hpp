// What the ground under the rover looks like, from the colour the mapper
// fused per cell (core/mapping/color_grid.hpp), over three areas: the cells
// the left wheels' footprints cover, the right wheels', and the window
// under the chassis. The wheels' cells are DEM-Kin's plan for the state's
// heading bin (the same cells DEM-Kin places each wheel on); the chassis
// window is the terrain descriptors' (axis-aligned, whatever the heading).
// Loose sand and the ground that carries a wheel differ in colour and in
// grain, and it is the ground under each side's wheels that sinks each
// bogie; the chassis window is the wider patch, for contrast and for a
// footprint the map saw only in part. Computed in one place for the trainer
// (at each experienced state) and the onboard region. Allocation-free after
// construction.
#pragma once

#include <array>
#include <cstdint>
#include <utility>
#include <vector>

#include "core/config.hpp"
#include "core/mapping/color_grid.hpp"
#include "core/mapping/elevation_grid.hpp"

namespace r2d {

// Per area (left wheels, right wheels, chassis), in order, over the cells
// with colour, each weighted by its pixels:
//  r_rel, g_rel  mean chromaticity, R / (R + G + B) and G / (R + G + B),
//                less the whole map's (ColorGrid::reference()): colour free
//                of brightness and of what shifts every material alike (the
//                camera's white balance, the colour of the light)
//  e             mean exposure-normalised intensity (a pixel's intensity
//                over its frame's mean): brightness free of the exposure
//  texture_rel   the pooled spread of e across the pixels within each cell
//                (the grain at the scale of a few pixels: ripples, pebbles),
//                over the whole map's: free of how strongly the sun's angle
//                shades every grain
// Relative to the map, because a white-balance error a few times the
// difference between sand and soil moves every chromaticity of a log
// together (measured on the simulator's logs, README "Appearance inputs").
constexpr int kAppearanceAreas = 3;
constexpr int kAppearancePerArea = 4;
constexpr int kAppearanceDescriptors = kAppearanceAreas * kAppearancePerArea;
extern const std::array<const char*, kAppearanceDescriptors> kAppearanceDescriptorNames;
enum AppearanceArea : int { kAreaLeftWheels = 0, kAreaRightWheels = 1, kAreaChassis = 2 };

// An area's cells pooled: how many it has and how many had colour, and
// over those their pixels' sums.
struct AppearancePool {
  size_t cells = 0, seen = 0;
  double n = 0, r = 0, g = 0, e = 0, m2_e = 0;
};

class AppearanceDescriptors {
 public:
  // The wheels' cells of every heading bin (bins of 2 pi / heading_bins,
  // bin 0 along +x); the chassis window of half-side `chassis_half` cells
  // (TerrainDescriptors::half_cells()).
  AppearanceDescriptors(const RoverGeometry& g, double resolution, int heading_bins,
                        int chassis_half);

  // At the global cell (gx, gy), heading bin `bin`, from `color` (laid out
  // as `grid`, which it follows); false (out untouched) when an area has
  // colour in fewer than its share of cells (kMinWheelShare,
  // kMinChassisShare) or the map has no texture to compare with.
  bool at_cell(const ElevationGrid& grid, const ColorGrid& color, int64_t gx, int64_t gy, int bin,
               double* out) const;
  // The two steps of at_cell(), for a caller that pools the chassis window
  // once for every heading (the traversability region): an area's cells
  // pooled, and the descriptors from the three pools against the map's
  // reference colour (false: too little colour, out untouched).
  AppearancePool pool(const ElevationGrid& grid, const ColorGrid& color, int64_t gx, int64_t gy,
                      int bin, int area) const;
  static bool finish(const AppearancePool (&pools)[kAppearanceAreas], const ColorReference& ref,
                     double* out);
  // At the cell of (x, y), the heading bin nearest yaw.
  bool at(const ElevationGrid& grid, const ColorGrid& color, double x, double y, double yaw,
          double* out) const;

  int heading_bins() const { return bins_; }
  int bin_of(double yaw) const;
  // The cells of an area at a heading bin, as (dx, dy) offsets from the
  // state's cell (each once).
  const std::vector<std::pair<int, int>>& area_cells(int bin, int area) const;

  static constexpr double kMinWheelShare = 0.5;
  static constexpr double kMinChassisShare = 0.3;
  static constexpr double kMinReferenceTexture = 1e-4;

 private:
  int bins_;
  double bin_w_;
  std::vector<std::array<std::vector<std::pair<int, int>>, kAppearanceAreas>> cells_;  // per bin
};

}  // namespace r2d
