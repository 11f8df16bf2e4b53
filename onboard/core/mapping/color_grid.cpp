#include "color_grid.hpp"

#include <algorithm>
#include <cmath>

namespace r2d {

float ColorCell::chroma_spread() const {
  return count > 0 ? std::sqrt(m2_rg / static_cast<float>(count)) : 0.f;
}

float ColorCell::texture() const {
  return count > 0 ? std::sqrt(m2_e / static_cast<float>(count)) : 0.f;
}

ColorGrid::ColorGrid(const ElevationGrid& grid)
    : n_(grid.size()),
      ox_(grid.origin_gx()),
      oy_(grid.origin_gy()),
      cells_(static_cast<size_t>(grid.size()) * grid.size()) {}

void ColorGrid::follow(const ElevationGrid& grid) {
  each_cell_entering(n_, ox_, oy_, grid.origin_gx(), grid.origin_gy(),
                     [this](size_t i) { clear(i); });
  ox_ = grid.origin_gx();
  oy_ = grid.origin_gy();
}

void ColorGrid::remove(const ColorCell& c) {
  const double k = c.count;
  sum_n_ -= k;
  sum_r_ -= k * c.r;
  sum_g_ -= k * c.g;
  sum_m2_e_ -= c.m2_e;
}

void ColorGrid::add(const ColorCell& c) {
  const double k = c.count;
  sum_n_ += k;
  sum_r_ += k * c.r;
  sum_g_ += k * c.g;
  sum_m2_e_ += c.m2_e;
}

ColorReference ColorGrid::reference() const {
  ColorReference ref;
  // Sums that went to (almost) nothing by removals are empty, not a
  // rounding residue to divide by.
  if (sum_n_ < 0.5) return ref;
  ref.pixels = sum_n_;
  ref.r = sum_r_ / sum_n_;
  ref.g = sum_g_ / sum_n_;
  ref.texture = std::sqrt(std::max(0.0, sum_m2_e_) / sum_n_);
  return ref;
}

void ColorGrid::fuse(size_t i, const ColorSums& s) {
  if (s.n <= 0) return;
  ColorCell& c = cells_[i];
  remove(c);
  // The frame's own means and squared deviations, then the two sets
  // combined (the pairwise update of Chan, Golub and LeVeque).
  const double nb = s.n;
  const double rb = s.r / nb, gb = s.g / nb, ib = s.i / nb, eb = s.e / nb;
  const double m2_rg_b = std::max(0.0, s.rg2 - nb * (rb * rb + gb * gb));
  const double m2_e_b = std::max(0.0, s.e2 - nb * eb * eb);
  const double na = c.count, n = na + nb, wb = nb / n;
  const double dr = rb - c.r, dg = gb - c.g, de = eb - c.e;
  double m2_rg = c.m2_rg + m2_rg_b + (dr * dr + dg * dg) * na * wb;
  double m2_e = c.m2_e + m2_e_b + de * de * na * wb;
  // Past its memory a cell keeps its means and spreads and weighs what it
  // holds as kColorMemory pixels: older pixels fade geometrically.
  const double cap = kColorMemory;
  if (n > cap) {
    m2_rg *= cap / n;
    m2_e *= cap / n;
  }
  c.r = static_cast<float>(c.r + dr * wb);
  c.g = static_cast<float>(c.g + dg * wb);
  c.i = static_cast<float>(c.i + (ib - c.i) * wb);
  c.e = static_cast<float>(c.e + de * wb);
  c.m2_rg = static_cast<float>(m2_rg);
  c.m2_e = static_cast<float>(m2_e);
  c.count = static_cast<uint16_t>(std::lround(std::min(n, cap)));
  add(c);
}

size_t ColorGrid::cells_known() const {
  size_t n = 0;
  for (const ColorCell& c : cells_) n += c.count > 0;
  return n;
}

}  // namespace r2d
