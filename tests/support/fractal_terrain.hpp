// A known elevation grid for tests of the traversability stages: fractal
// relief (6 cm by default) around the origin, with a shadow (unobserved disc at
// (2.0, 0.5), r = 0.3 m) and nothing seen behind x = -1 m.
#pragma once

#include <cmath>

#include "core/config.hpp"
#include "core/mapping/elevation_grid.hpp"
#include "sim/noise.hpp"

namespace r2d::test {

inline ElevationGrid fractal_terrain(const Config& cfg, double amplitude = 0.06) {
  ElevationGrid g(cfg.map.resolution, cfg.map.size_cells);
  g.recenter(0, 0);
  const double res = cfg.map.resolution;
  for (int64_t gy = g.origin_gy(); gy < g.origin_gy() + g.size(); ++gy) {
    for (int64_t gx = g.origin_gx(); gx < g.origin_gx() + g.size(); ++gx) {
      const double x = (static_cast<double>(gx) + 0.5) * res,
                   y = (static_cast<double>(gy) + 0.5) * res;
      if (std::hypot(x - 2.0, y - 0.5) < 0.3) continue;  // a shadow
      if (x < -1.0) continue;                            // never seen
      g.fuse(g.index(gx, gy), static_cast<float>(amplitude * sim::fractal_noise(5, x, y, 0.8, 3)),
             1e-6f, 1, 3, 3, 1e-8f);
    }
  }
  return g;
}

}  // namespace r2d::test
