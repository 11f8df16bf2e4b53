// The first layer of a traversability region: its own copy of the map cells
// it rests on, and which of them the last take changed. The window is the
// region plus `reach` cells on each side (what a pose there reads: its
// wheels, the terrain descriptors' window), from global cell (gx0 - reach,
// gy0 - reach). A cell is taken from the grid when it became known or
// unknown or its height moved by more than the tolerance (with none: when
// anything in it changed), so the copy stays within the tolerance of the
// grid and the layers above recompute only what reads a taken cell.
// Buffers are sized at construction; take() allocates nothing.
#pragma once

#include <cstdint>
#include <vector>

#include "core/mapping/elevation_grid.hpp"

namespace r2d {

class RegionMapCopy {
 public:
  RegionMapCopy(double resolution, int grid_cells, int region_cells, int reach,
                float height_tolerance);

  // Takes the changed cells of the window whose region starts at global
  // cell (gx0, gy0) (every cell when full); returns how many were taken.
  long long take(const ElevationGrid& grid, int64_t gx0, int64_t gy0, bool full);

  const ElevationGrid& map() const { return snap_; }
  int side() const { return side_; }
  int reach() const { return reach_; }
  // Window column i, row j, taken by the last take().
  bool taken(int i, int j) const { return taken_[static_cast<size_t>(j) * side_ + i] != 0; }
  // Storage of each window row (row * grid size) and column in the copy, -1
  // outside the grid: what DEM-Kin reads the cells by.
  const int64_t* row_storage() const { return win_row_.data(); }
  const int64_t* col_storage() const { return win_col_.data(); }
  // Cells taken in window columns [i0, i1) x rows [j0, j1), from a
  // summed-area table that sum_taken() builds after a take.
  void sum_taken();
  int32_t taken_in(int i0, int j0, int i1, int j1) const;

  size_t bytes() const;

 private:
  ElevationGrid snap_;
  float height_tol_;
  int reach_, side_;
  std::vector<uint8_t> taken_;  // side_ x side_
  std::vector<int64_t> win_row_, win_col_;
  std::vector<int32_t> taken_sum_;  // (side_ + 1)^2
};

}  // namespace r2d
