// Colour over a grid for the traversability tests, varying with position (a
// redder, grainier band across the region ahead), each cell a frame of 12
// pixels; only cells whose centre lies at x < x_max are painted (the rest
// of the ground was never seen in colour).
#pragma once

#include <cmath>
#include <limits>

#include "core/mapping/color_grid.hpp"
#include "core/mapping/elevation_grid.hpp"

namespace r2d::test {

inline void paint_colour(const ElevationGrid& g, ColorGrid* col, double shift = 0,
                         double x_max = std::numeric_limits<double>::infinity()) {
  const double res = g.resolution();
  for (int64_t gy = g.origin_gy(); gy < g.origin_gy() + g.size(); ++gy)
    for (int64_t gx = g.origin_gx(); gx < g.origin_gx() + g.size(); ++gx) {
      const double x = (static_cast<double>(gx) + 0.5) * res,
                   y = (static_cast<double>(gy) + 0.5) * res;
      if (x >= x_max) continue;
      const double band = std::exp(-(y - 0.3 * x) * (y - 0.3 * x) / 0.5);
      const double r = 0.38 + 0.02 * band + 0.003 * std::sin(7 * x + 3 * y) + shift;
      const double gg = 0.33 - 0.005 * band;
      const double e0 = 1.0 + 0.05 * std::cos(5 * x), d = 0.03 + 0.05 * band;
      ColorSums s;
      for (int k = 0; k < 12; ++k) {
        const double e = e0 + (k % 2 ? d : -d);
        s.n += 1;
        s.r += r;
        s.g += gg;
        s.i += 0.4 * e;
        s.e += e;
        s.rg2 += r * r + gg * gg;
        s.e2 += e * e;
      }
      col->fuse(g.index(gx, gy), s);
    }
}

}  // namespace r2d::test
