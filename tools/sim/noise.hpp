// Deterministic value noise: smooth random fields for terrain shape and
// material layout, reproducible from a seed on any machine.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace r2d::sim {

inline uint64_t mix64(uint64_t z) {
  z += 0x9e3779b97f4a7c15ull;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

// A value in [-1, 1] at integer lattice point (i, j).
inline double lattice_value(uint64_t seed, int64_t i, int64_t j) {
  const uint64_t h = mix64(
      seed ^ mix64(static_cast<uint64_t>(i) * 0x632be59bd9b4e019ull ^ static_cast<uint64_t>(j)));
  return static_cast<double>(h >> 11) * (2.0 / 9007199254740992.0) - 1.0;
}

// Smoothly interpolated lattice noise of unit wavelength, in [-1, 1].
inline double value_noise(uint64_t seed, double x, double y) {
  const double fx = std::floor(x), fy = std::floor(y);
  const auto i = static_cast<int64_t>(fx), j = static_cast<int64_t>(fy);
  const double ax = x - fx, ay = y - fy;
  const double sx = ax * ax * (3 - 2 * ax), sy = ay * ay * (3 - 2 * ay);
  const double v00 = lattice_value(seed, i, j), v10 = lattice_value(seed, i + 1, j);
  const double v01 = lattice_value(seed, i, j + 1), v11 = lattice_value(seed, i + 1, j + 1);
  return (1 - sy) * ((1 - sx) * v00 + sx * v10) + sy * ((1 - sx) * v01 + sx * v11);
}

// Sum of `octaves` octaves starting at `wavelength` (m), each half the
// wavelength and `gain` times the amplitude of the previous; roughly [-1, 1].
inline double fractal_noise(uint64_t seed, double x, double y, double wavelength, int octaves,
                            double gain = 0.5) {
  double sum = 0, amp = 1, norm = 0, f = 1.0 / wavelength;
  for (int o = 0; o < octaves; ++o) {
    sum += amp * value_noise(seed + static_cast<uint64_t>(o) * 7919, x * f, y * f);
    norm += amp;
    amp *= gain;
    f *= 2;
  }
  return sum / norm;
}

// Small deterministic generator for per-object randomness.
class Rng {
 public:
  explicit Rng(uint64_t seed) : s_(mix64(seed)) {}
  uint64_t next() { return s_ = mix64(s_); }
  double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  double normal() {
    // Box-Muller; two uniforms per call keeps the stream simple.
    const double u1 = std::max(uniform(), 1e-300), u2 = uniform();
    return std::sqrt(-2 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
  bool chance(double p) { return uniform() < p; }

 private:
  uint64_t s_;
};

}  // namespace r2d::sim
