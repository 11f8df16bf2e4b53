// Terrain descriptors from the elevation grid at the scale of the chassis:
// what the paper's inputs (rigid angles and their curvature) do not see -
// how rough, how textured, how stepped the ground under the rover is, how
// far it stands proud of its surroundings, and how well and how
// consistently the camera has seen it. Computed in one place for the
// trainer (at each experienced state) and the onboard region (at each
// published node), over an axis-aligned window around the state's cell, so
// that they are the same whatever the heading. Allocation-free.
#pragma once

#include <array>

#include "core/config.hpp"
#include "core/mapping/elevation_grid.hpp"

namespace r2d {

// In order:
//  plane_residual  RMS of the known heights about their least-squares plane (m)
//  texture         RMS of each known height minus the mean of its known
//                  8-neighbours (m): ripples, gravel, rock edges
//  max_step        the largest height difference between 4-neighbour known cells (m)
//  relief          mean height of the window minus that of the ring around
//                  it, out to twice the window (m): piles and mounds stand proud
//  log_count       mean log(1 + observations) of the known cells: how often seen
//  disagreement    mean count of recent measurements a cell rejected (0-3):
//                  how consistently it was seen (moving rocks, occlusion edges)
constexpr int kTerrainDescriptors = 6;
extern const std::array<const char*, kTerrainDescriptors> kTerrainDescriptorNames;

class TerrainDescriptors {
 public:
  // The window: a square of side 2 * half + 1 cells, half the cells of the
  // rover's half-length (front axle to rear axle, or the half-track, the
  // larger) plus a wheel radius.
  TerrainDescriptors(const RoverGeometry& g, double resolution);

  // At the cell of (x, y); false (out untouched) when fewer than
  // kMinKnownShare of the window's cells are known.
  bool at(const ElevationGrid& grid, double x, double y, double* out) const;
  // At the global cell (gx, gy).
  bool at_cell(const ElevationGrid& grid, int64_t gx, int64_t gy, double* out) const;

  int half_cells() const { return half_; }
  static constexpr double kMinKnownShare = 0.3;

 private:
  int half_;
};

}  // namespace r2d
