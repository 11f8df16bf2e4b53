#include "terrain.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace r2d::sim {

const char* material_name(Material m) {
  switch (m) {
    case Material::kBedrock: return "bedrock";
    case Material::kCompactSoil: return "compact_soil";
    case Material::kLooseSand: return "loose_sand";
    case Material::kStableRock: return "stable_rock";
    case Material::kUnstableRock: return "unstable_rock";
  }
  return "?";
}

double Rock::top_at(double px, double py) const {
  const double c = std::cos(yaw), s = std::sin(yaw);
  const double u = (c * (px - x) + s * (py - y)) / rx;
  const double v = (-s * (px - x) + c * (py - y)) / ry;
  const double q = 1.0 - u * u - v * v;
  if (q <= 0) return -std::numeric_limits<double>::infinity();
  return base_z + height * std::pow(q, 0.5 * shape);
}

Terrain::Terrain(const GridSpec& spec)
    : ground_(spec),
      surface_(spec),
      material_(spec.cells(), Material::kCompactSoil),
      softness_(spec.cells(), 1.f),
      compaction_(spec.cells(), 0.f),
      top_rock_(spec.cells(), -1) {
  const double w = spec.nx * spec.resolution, h = spec.ny * spec.resolution;
  bx_ = static_cast<int>(std::ceil(w / kBucket)) + 1;
  by_ = static_cast<int>(std::ceil(h / kBucket)) + 1;
  buckets_.resize(static_cast<size_t>(bx_) * by_);
}

void Terrain::index_rock(int k) {
  const Rock& r = rocks_[static_cast<size_t>(k)];
  const GridSpec& s = spec();
  const int b0 =
      std::clamp(static_cast<int>((r.x - r.extent() - s.origin_x) / kBucket), 0, bx_ - 1);
  const int b1 =
      std::clamp(static_cast<int>((r.x + r.extent() - s.origin_x) / kBucket), 0, bx_ - 1);
  const int c0 =
      std::clamp(static_cast<int>((r.y - r.extent() - s.origin_y) / kBucket), 0, by_ - 1);
  const int c1 =
      std::clamp(static_cast<int>((r.y + r.extent() - s.origin_y) / kBucket), 0, by_ - 1);
  for (int b = b0; b <= b1; ++b) {
    for (int c = c0; c <= c1; ++c) buckets_[static_cast<size_t>(c) * bx_ + b].push_back(k);
  }
}

void Terrain::unindex_rock(int k) {
  for (auto& bucket : buckets_)
    bucket.erase(std::remove(bucket.begin(), bucket.end(), k), bucket.end());
}

void Terrain::add_rock(const Rock& r) {
  rocks_.push_back(r);
  index_rock(static_cast<int>(rocks_.size()) - 1);
}

void Terrain::rebuild_surface() { rebuild_cells(0, 0, spec().nx - 1, spec().ny - 1); }

void Terrain::rebuild_surface(double x0, double y0, double x1, double y1) {
  const GridSpec& s = spec();
  rebuild_cells(std::max(0, s.i_of(x0) - 1), std::max(0, s.j_of(y0) - 1),
                std::min(s.nx - 1, s.i_of(x1) + 1), std::min(s.ny - 1, s.j_of(y1) + 1));
}

void Terrain::rebuild_cells(int i0, int j0, int i1, int j1) {
  const GridSpec& s = spec();
  for (int j = j0; j <= j1; ++j) {
    for (int i = i0; i <= i1; ++i) {
      const size_t c = s.index(i, j);
      surface_.data()[c] = ground_.data()[c];
      top_rock_[c] = -1;
    }
  }
  // Stamp every rock whose bucket touches the box.
  const double x0 = s.x_of(i0), x1 = s.x_of(i1), y0 = s.y_of(j0), y1 = s.y_of(j1);
  const int b0 = std::clamp(static_cast<int>((x0 - s.origin_x) / kBucket), 0, bx_ - 1);
  const int b1 = std::clamp(static_cast<int>((x1 - s.origin_x) / kBucket), 0, bx_ - 1);
  const int c0 = std::clamp(static_cast<int>((y0 - s.origin_y) / kBucket), 0, by_ - 1);
  const int c1 = std::clamp(static_cast<int>((y1 - s.origin_y) / kBucket), 0, by_ - 1);
  std::vector<int32_t> seen;
  for (int b = b0; b <= b1; ++b) {
    for (int cb = c0; cb <= c1; ++cb) {
      for (int32_t k : buckets_[static_cast<size_t>(cb) * bx_ + b]) {
        if (std::find(seen.begin(), seen.end(), k) != seen.end()) continue;
        seen.push_back(k);
        const Rock& r = rocks_[static_cast<size_t>(k)];
        const int ri0 = std::max(i0, s.i_of(r.x - r.extent()));
        const int ri1 = std::min(i1, s.i_of(r.x + r.extent()));
        const int rj0 = std::max(j0, s.j_of(r.y - r.extent()));
        const int rj1 = std::min(j1, s.j_of(r.y + r.extent()));
        for (int j = rj0; j <= rj1; ++j) {
          for (int i = ri0; i <= ri1; ++i) {
            const double z = r.top_at(s.x_of(i), s.y_of(j));
            const size_t c = s.index(i, j);
            if (z > surface_.data()[c]) {
              surface_.data()[c] = static_cast<float>(z);
              top_rock_[c] = k;
            }
          }
        }
      }
    }
  }
}

int Terrain::rock_at(double x, double y) const {
  const GridSpec& s = spec();
  const int i = std::clamp(s.i_of(x), 0, s.nx - 1), j = std::clamp(s.j_of(y), 0, s.ny - 1);
  return top_rock_[s.index(i, j)];
}

Material Terrain::material_at(double x, double y) const {
  const int k = rock_at(x, y);
  if (k >= 0)
    return rocks_[static_cast<size_t>(k)].loose ? Material::kUnstableRock : Material::kStableRock;
  const GridSpec& s = spec();
  const int i = std::clamp(s.i_of(x), 0, s.nx - 1), j = std::clamp(s.j_of(y), 0, s.ny - 1);
  return material_[s.index(i, j)];
}

}  // namespace r2d::sim
