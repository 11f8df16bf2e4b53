// What the ground looks like, per cell of the elevation grid: running
// statistics of the colour of the pixels that landed in the cell, in the
// grid's own circular layout and kept in step with it (cells that enter
// the window start empty; a cell whose height was re-initialised starts its
// colour again). Per cell: the mean chromaticity (r, g = R, G over R + G +
// B: free of brightness), mean intensity, mean exposure-normalised
// intensity (intensity over its frame's mean: free of exposure changes),
// and their spreads across pixels (texture). The statistics forget: past
// kColorMemory pixels a cell's old pixels weigh less and less, so
// lighting that changed over a drive is followed. The grid also keeps, as
// it goes, the pixel-weighted mean chromaticity and pooled texture of all
// its cells (reference()): what a camera's white balance and the sun shift
// together for every material, so that a cell can be described against it
// (the grey-world assumption, over the whole window). Fixed memory.
#pragma once

#include <cstdint>
#include <vector>

#include "elevation_grid.hpp"

namespace r2d {

// Pixel sums of one frame in one cell; double, because the spreads come
// from sums of squares less squared sums over hundreds of pixels.
struct ColorSums {
  double n = 0;                       // pixels
  double r = 0, g = 0, i = 0, e = 0;  // chromaticity r, g; intensity; normalised intensity
  double rg2 = 0, e2 = 0;             // sums of r^2 + g^2 and of e^2
};

struct ColorCell {
  float r = 0, g = 0;  // mean chromaticity
  float i = 0;         // mean intensity, (R + G + B) / (3 * 255)
  float e = 0;         // mean intensity over its frame's mean intensity
  float m2_rg = 0;     // sum of squared deviations of (r, g) from their means
  float m2_e = 0;      // ... of e
  uint16_t count = 0;  // pixels behind it (capped at kColorMemory)
  // Spreads across pixels: of the chromaticity (both components together)
  // and of the normalised intensity (texture).
  float chroma_spread() const;
  float texture() const;
};

// The whole window's colour (ColorGrid::reference()).
struct ColorReference {
  double pixels = 0;    // behind it (each cell's count)
  double r = 0, g = 0;  // pixel-weighted mean chromaticity
  double texture = 0;   // pooled spread of e within the cells
};

class ColorGrid {
 public:
  static constexpr int kColorMemory = 1024;  // pixels a cell's statistics remember at full weight

  // The layout of `grid` (size; origin followed by follow()).
  explicit ColorGrid(const ElevationGrid& grid);
  static size_t bytes_for(int size) {
    return static_cast<size_t>(size) * static_cast<size_t>(size) * sizeof(ColorCell);
  }

  // Moves to the grid's origin, clearing the cells that entered it.
  void follow(const ElevationGrid& grid);
  // One frame's pixels of cell i (storage index).
  void fuse(size_t i, const ColorSums& s);
  void clear(size_t i) {
    remove(cells_[i]);
    cells_[i] = ColorCell{};
  }
  // The window's colour now; pixels 0 when no cell has any.
  ColorReference reference() const;

  const ColorCell& cell(size_t i) const { return cells_[i]; }
  // The layout it follows.
  int size() const { return n_; }
  int64_t origin_gx() const { return ox_; }
  int64_t origin_gy() const { return oy_; }
  bool known(size_t i) const { return cells_[i].count > 0; }
  size_t cells_known() const;
  size_t bytes() const { return cells_.capacity() * sizeof(ColorCell); }

 private:
  void remove(const ColorCell& c);
  void add(const ColorCell& c);

  int n_;
  int64_t ox_, oy_;
  std::vector<ColorCell> cells_;
  // Sums over the cells of count, count r, count g and m2_e, kept as cells
  // change (double: millions of additions and removals).
  double sum_n_ = 0, sum_r_ = 0, sum_g_ = 0, sum_m2_e_ = 0;
};

}  // namespace r2d
