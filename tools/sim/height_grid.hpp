// A regular grid of heights with bilinear lookup: the simulator's fine
// terrain representation (1 cm cells by default).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace r2d::sim {

struct GridSpec {
  double origin_x = 0, origin_y = 0;  // world position of cell (0, 0)'s centre
  double resolution = 0.01;
  int nx = 0, ny = 0;

  size_t cells() const { return static_cast<size_t>(nx) * static_cast<size_t>(ny); }
  double x_of(int i) const { return origin_x + i * resolution; }
  double y_of(int j) const { return origin_y + j * resolution; }
  int i_of(double x) const {
    return static_cast<int>(std::floor((x - origin_x) / resolution + 0.5));
  }
  int j_of(double y) const {
    return static_cast<int>(std::floor((y - origin_y) / resolution + 0.5));
  }
  bool inside(int i, int j) const { return i >= 0 && j >= 0 && i < nx && j < ny; }
  size_t index(int i, int j) const { return static_cast<size_t>(j) * nx + i; }
  double max_x() const { return x_of(nx - 1); }
  double max_y() const { return y_of(ny - 1); }
};

class HeightGrid {
 public:
  HeightGrid() = default;
  explicit HeightGrid(const GridSpec& s, float fill = 0.f) : spec_(s), h_(s.cells(), fill) {}

  const GridSpec& spec() const { return spec_; }
  float& at(int i, int j) { return h_[spec_.index(i, j)]; }
  float at(int i, int j) const { return h_[spec_.index(i, j)]; }
  float at_clamped(int i, int j) const {
    return at(std::clamp(i, 0, spec_.nx - 1), std::clamp(j, 0, spec_.ny - 1));
  }
  std::vector<float>& data() { return h_; }
  const std::vector<float>& data() const { return h_; }

  // Bilinear interpolation between cell centres; clamped at the border.
  double height(double x, double y) const {
    const double fx = (x - spec_.origin_x) / spec_.resolution;
    const double fy = (y - spec_.origin_y) / spec_.resolution;
    const double flx = std::floor(fx), fly = std::floor(fy);
    const int i = static_cast<int>(flx), j = static_cast<int>(fly);
    const double ax = fx - flx, ay = fy - fly;
    if (i >= 0 && j >= 0 && i + 1 < spec_.nx && j + 1 < spec_.ny) {
      const float* p = &h_[spec_.index(i, j)];
      const float* q = p + spec_.nx;
      return (1 - ay) * ((1 - ax) * p[0] + ax * p[1]) + ay * ((1 - ax) * q[0] + ax * q[1]);
    }
    const double h00 = at_clamped(i, j), h10 = at_clamped(i + 1, j);
    const double h01 = at_clamped(i, j + 1), h11 = at_clamped(i + 1, j + 1);
    return (1 - ay) * ((1 - ax) * h00 + ax * h10) + ay * ((1 - ax) * h01 + ax * h11);
  }

  // Upward unit normal from central differences.
  Eigen::Vector3d normal(double x, double y) const {
    const double d = spec_.resolution;
    const double gx = (height(x + d, y) - height(x - d, y)) / (2 * d);
    const double gy = (height(x, y + d) - height(x, y - d)) / (2 * d);
    return Eigen::Vector3d(-gx, -gy, 1.0).normalized();
  }

 private:
  GridSpec spec_;
  std::vector<float> h_;
};

}  // namespace r2d::sim
