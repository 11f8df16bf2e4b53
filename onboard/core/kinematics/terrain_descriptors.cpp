#include "terrain_descriptors.hpp"

#include <algorithm>
#include <cmath>

namespace r2d {

const std::array<const char*, kTerrainDescriptors> kTerrainDescriptorNames = {
    "plane_residual", "texture", "max_step", "relief", "log_count", "disagreement"};

TerrainDescriptors::TerrainDescriptors(const RoverGeometry& g, double resolution) {
  const double reach =
      std::max({std::fabs(g.front_wheel_x), std::fabs(g.rear_wheel_x), g.half_track}) +
      g.wheel_radius;
  half_ = std::max(1, static_cast<int>(std::lround(reach / resolution)));
}

bool TerrainDescriptors::at(const ElevationGrid& grid, double x, double y, double* out) const {
  return at_cell(grid, grid.gx_of(x), grid.gy_of(y), out);
}

bool TerrainDescriptors::at_cell(const ElevationGrid& grid, int64_t gx, int64_t gy,
                                 double* out) const {
  const int h = half_, side = 2 * h + 1;
  auto height = [&](int64_t cx, int64_t cy, double* z) {
    if (!grid.inside(cx, cy)) return false;
    const size_t i = grid.index(cx, cy);
    if (!grid.known(i)) return false;
    *z = grid.height(i);
    return true;
  };
  // Plane fit z = a + b u + c v over the window's known cells (u, v in
  // cells from the centre), and the per-cell statistics, in one pass.
  double n = 0, su = 0, sv = 0, sz = 0, suu = 0, svv = 0, suv = 0, suz = 0, svz = 0, szz = 0;
  double log_count = 0, disagree = 0, step = 0, tex2 = 0, ntex = 0;
  for (int dv = -h; dv <= h; ++dv) {
    for (int du = -h; du <= h; ++du) {
      double z;
      if (!height(gx + du, gy + dv, &z)) continue;
      const size_t i = grid.index(gx + du, gy + dv);
      n += 1;
      su += du;
      sv += dv;
      sz += z;
      suu += du * du;
      svv += dv * dv;
      suv += du * dv;
      suz += du * z;
      svz += dv * z;
      szz += z * z;
      log_count += std::log1p(static_cast<double>(grid.count(i)));
      disagree += grid.disagreements(i);
      double zn;
      if (du < h && height(gx + du + 1, gy + dv, &zn)) step = std::max(step, std::fabs(zn - z));
      if (dv < h && height(gx + du, gy + dv + 1, &zn)) step = std::max(step, std::fabs(zn - z));
      double s8 = 0;
      int k8 = 0;
      for (int ev = -1; ev <= 1; ++ev)
        for (int eu = -1; eu <= 1; ++eu)
          if ((eu || ev) && height(gx + du + eu, gy + dv + ev, &zn)) {
            s8 += zn;
            ++k8;
          }
      if (k8 > 0) {
        const double d = z - s8 / k8;
        tex2 += d * d;
        ntex += 1;
      }
    }
  }
  if (n < kMinKnownShare * side * side) return false;
  // Least squares for (a, b, c): the 3 x 3 normal equations, solved by
  // Cramer's rule (a window of known cells is never degenerate in u, v).
  const double A[3][3] = {{n, su, sv}, {su, suu, suv}, {sv, suv, svv}};
  const double B[3] = {sz, suz, svz};
  auto det3 = [](const double m[3][3]) {
    return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
           m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
           m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
  };
  const double det = det3(A);
  double coef[3] = {sz / n, 0, 0};
  if (std::fabs(det) > 1e-9 * n * n * n) {
    for (int k = 0; k < 3; ++k) {
      double M[3][3];
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) M[r][c] = c == k ? B[r] : A[r][c];
      coef[k] = det3(M) / det;
    }
  }
  // Residual sum of squares from the sums: sum (z - a - b u - c v)^2.
  const double a = coef[0], b = coef[1], c = coef[2];
  double rss = szz - 2 * (a * sz + b * suz + c * svz) + a * a * n + b * b * suu + c * c * svv +
               2 * (a * b * su + a * c * sv + b * c * suv);
  rss = std::max(0.0, rss);
  // The ring around the window, out to twice its half-size.
  double ring = 0, nr = 0;
  for (int dv = -2 * h; dv <= 2 * h; ++dv) {
    for (int du = -2 * h; du <= 2 * h; ++du) {
      if (std::abs(du) <= h && std::abs(dv) <= h) continue;
      double z;
      if (!height(gx + du, gy + dv, &z)) continue;
      ring += z;
      nr += 1;
    }
  }
  out[0] = std::sqrt(rss / n);
  out[1] = ntex > 0 ? std::sqrt(tex2 / ntex) : 0;
  out[2] = step;
  out[3] = nr > 0 ? sz / n - ring / nr : 0;
  out[4] = log_count / n;
  out[5] = disagree / n;
  return true;
}

}  // namespace r2d
