#include "region_map_copy.hpp"

#include <cmath>

namespace r2d {

RegionMapCopy::RegionMapCopy(double resolution, int grid_cells, int region_cells, int reach,
                             float height_tolerance)
    : snap_(resolution, grid_cells),
      height_tol_(height_tolerance),
      reach_(reach),
      side_(region_cells + 2 * reach),
      taken_(static_cast<size_t>(side_) * side_, 0),
      win_row_(side_, -1),
      win_col_(side_, -1),
      taken_sum_(static_cast<size_t>(side_ + 1) * (side_ + 1), 0) {}

long long RegionMapCopy::take(const ElevationGrid& grid, int64_t gx0, int64_t gy0, bool full) {
  if (snap_.origin_gx() != grid.origin_gx() || snap_.origin_gy() != grid.origin_gy())
    snap_.recenter_origin(grid.origin_gx(), grid.origin_gy());
  const int64_t wx0 = gx0 - reach_, wy0 = gy0 - reach_;
  const int64_t size = snap_.size();
  for (int i = 0; i < side_; ++i) {
    const int64_t gx = wx0 + i, gy = wy0 + i;
    const bool in_x = gx >= snap_.origin_gx() && gx < snap_.origin_gx() + size;
    const bool in_y = gy >= snap_.origin_gy() && gy < snap_.origin_gy() + size;
    // ElevationGrid::index(gx, gy) = wrap(gy) * size + wrap(gx).
    win_col_[i] = in_x ? floor_mod(gx, size) : -1;
    win_row_[i] = in_y ? floor_mod(gy, size) * size : -1;
  }
  long long taken = 0;
  for (int j = 0; j < side_; ++j) {
    const int64_t gy = wy0 + j;
    for (int i = 0; i < side_; ++i) {
      const int64_t gx = wx0 + i;
      uint8_t t = 0;
      if (grid.inside(gx, gy)) {  // snap_ has the grid's window
        const size_t k = grid.index(gx, gy);
        bool differ = full;
        if (!differ && height_tol_ <= 0) {
          differ = !snap_.same_cell(grid, k);
        } else if (!differ) {
          const bool kg = grid.known(k), ks = snap_.known(k);
          differ = kg != ks || (kg && std::fabs(grid.height(k) - snap_.height(k)) > height_tol_);
        }
        if (differ) {
          snap_.copy_cell(grid, k);
          t = 1;
          ++taken;
        }
      }
      taken_[static_cast<size_t>(j) * side_ + i] = t;
    }
  }
  return taken;
}

void RegionMapCopy::sum_taken() {
  const int S = side_ + 1;
  for (int j = 0; j < side_; ++j)
    for (int i = 0; i < side_; ++i)
      taken_sum_[static_cast<size_t>(j + 1) * S + i + 1] =
          taken_[static_cast<size_t>(j) * side_ + i] +
          taken_sum_[static_cast<size_t>(j) * S + i + 1] +
          taken_sum_[static_cast<size_t>(j + 1) * S + i] -
          taken_sum_[static_cast<size_t>(j) * S + i];
}

int32_t RegionMapCopy::taken_in(int i0, int j0, int i1, int j1) const {
  const size_t S = static_cast<size_t>(side_) + 1;
  return taken_sum_[j1 * S + i1] - taken_sum_[j0 * S + i1] - taken_sum_[j1 * S + i0] +
         taken_sum_[j0 * S + i0];
}

size_t RegionMapCopy::bytes() const {
  return ElevationGrid::bytes_for(snap_.size()) + taken_.size() +
         (win_row_.size() + win_col_.size()) * sizeof(int64_t) +
         taken_sum_.size() * sizeof(int32_t);
}

}  // namespace r2d
