#include "terrain_gen.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "mesh_import.hpp"
#include "noise.hpp"

namespace r2d::sim {

namespace {

constexpr double kMargin = 3.0;  // m of plain soil around the areas

double smoothstep(double e0, double e1, double x) {
  if (!std::isfinite(e0)) return e0 < 0 ? 1.0 : 0.0;  // fraction 1 or 0: all or nothing
  const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

// Threshold above which a fraction `f` of the noise field lies in the area.
double quantile_threshold(uint64_t seed, const AreaSpec& a, double wavelength, double f) {
  if (f <= 0) return std::numeric_limits<double>::infinity();
  if (f >= 1) return -std::numeric_limits<double>::infinity();
  Rng rng(seed ^ 0xabcdef);
  std::vector<double> v(4096);
  for (double& x : v) {
    x = fractal_noise(seed, a.x0 + rng.uniform() * a.size_x, a.y0 + rng.uniform() * a.size_y,
                      wavelength, 3);
  }
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>((1.0 - f) * static_cast<double>(v.size() - 1))];
}

struct AreaFields {
  const AreaSpec* a;
  uint64_t seed;
  double sand_thr, rock_thr;
};

double ripple_profile(double phase) {
  // Asymmetric ripple: gentle stoss side, steeper lee side, range ~[-1, 1].
  return (std::sin(2 * M_PI * phase) + 0.25 * std::sin(4 * M_PI * phase)) / 1.2;
}

// The rise per metre along y at x: slope_y, or from slope_y at x0 to
// slope_y_end at the far edge.
double cross_slope(const AreaSpec& a, double x) {
  if (std::isnan(a.slope_y_end)) return a.slope_y;
  const double u = std::clamp((x - a.x0) / a.size_x, 0.0, 1.0);
  return a.slope_y + (a.slope_y_end - a.slope_y) * u;
}

void lay_ground(Terrain& t, const ScenarioSpec& s, const std::vector<AreaFields>& areas) {
  const GridSpec& g = t.spec();
  for (int j = 0; j < g.ny; ++j) {
    for (int i = 0; i < g.nx; ++i) {
      const double x = g.x_of(i), y = g.y_of(j);
      const size_t c = g.index(i, j);
      // Outside every area: gently undulating compact soil.
      const double outside = 0.02 * fractal_noise(s.seed * 31 + 7, x, y, 3.0, 3);
      double h = outside;
      Material m = Material::kCompactSoil;
      double soft = 1.0;
      for (const AreaFields& f : areas) {
        const AreaSpec& a = *f.a;
        if (x < a.x0 || y < a.y0 || x > a.x0 + a.size_x || y > a.y0 + a.size_y) continue;
        const double base =
            a.undulation_amp * fractal_noise(f.seed + 1, x, y, a.undulation_wavelength, 4) +
            a.slope_x * (x - a.x0) + cross_slope(a, x) * (y - a.y0);
        const double ns = fractal_noise(f.seed + 2, x, y, 1.5 * a.patch_scale, 3);
        const double nb = fractal_noise(f.seed + 3, x, y, 1.2 * a.patch_scale, 3);
        const double soft_noise = 0.5 * (1 + fractal_noise(f.seed + 4, x, y, 1.0, 2));
        if (ns > f.sand_thr) {
          m = Material::kLooseSand;
          const double inside = smoothstep(f.sand_thr, f.sand_thr + 0.08, ns);
          const double dir = a.ripple_direction + 0.3 * value_noise(f.seed + 5, x * 0.5, y * 0.5);
          const double phase = (x * std::cos(dir) + y * std::sin(dir)) / a.ripple_wavelength +
                               0.6 * value_noise(f.seed + 6, x * 2, y * 2);
          const double rip = ripple_profile(phase);
          h = base - 0.01 * inside + a.ripple_amp * inside * rip;
          // Crests are loose, troughs packed: the visible part of softness.
          soft = (a.sand_softness_min + (a.sand_softness_max - a.sand_softness_min) * soft_noise) *
                 (1.0 + 0.5 * std::max(0.0, rip));
        } else if (nb > f.rock_thr) {
          m = Material::kBedrock;
          const double proud = 0.03 * smoothstep(f.rock_thr, f.rock_thr + 0.1, nb);
          h = base + proud + a.bedrock_roughness * fractal_noise(f.seed + 7, x, y, 0.25, 4);
        } else {
          m = Material::kCompactSoil;
          h = base + 0.003 * fractal_noise(f.seed + 8, x, y, 0.1, 2);
          soft = a.soil_softness_min + (a.soil_softness_max - a.soil_softness_min) * soft_noise;
        }
        // Blend into the surroundings over the area's outer half metre.
        const double inset =
            std::min({x - a.x0, y - a.y0, a.x0 + a.size_x - x, a.y0 + a.size_y - y});
        const double w = smoothstep(0.0, 0.5, inset);
        h = w * h + (1 - w) * outside;
        break;
      }
      t.ground().at(i, j) = static_cast<float>(h);
      t.ground_material()[c] = m;
      t.softness()[c] = static_cast<float>(soft * s.soil_softness_scale);
    }
  }
}

void apply_meshes(Terrain& t, const ScenarioSpec& s, WorldStats& st) {
  for (const AreaSpec& a : s.areas) {
    if (a.base_mesh.empty()) continue;
    const MeshRaster m = rasterise_mesh(a.base_mesh, t.spec(), a.x0, a.y0, 0.0);
    for (size_t c = 0; c < m.height.size(); ++c) {
      if (m.covered[c]) t.ground().data()[c] += m.height[c];
    }
    st.mesh_cells += m.covered_cells;
  }
}

// Height the surface has at (x, y) counting ground and the rocks so far.
double surface_at(const Terrain& t, const std::vector<Rock>& placed, double x, double y) {
  double h = t.ground().height(x, y);
  for (const Rock& r : placed) h = std::max(h, r.top_at(x, y));
  return h;
}

void place_rocks(Terrain& t, const AreaFields& f, WorldStats& st) {
  const AreaSpec& a = *f.a;
  Rng rng(f.seed + 99);
  const int singles = static_cast<int>(std::lround(a.rock_density * a.size_x * a.size_y));
  for (int k = 0; k < singles; ++k) {
    Rock r;
    const double u = rng.uniform();
    r.rx = a.rock_min * std::pow(a.rock_max / a.rock_min, u * u);  // many small, few large
    r.ry = r.rx * rng.uniform(0.6, 1.0);
    r.x = a.x0 + r.rx + rng.uniform() * (a.size_x - 2 * r.rx);
    r.y = a.y0 + r.rx + rng.uniform() * (a.size_y - 2 * r.rx);
    r.yaw = rng.uniform(0, M_PI);
    r.loose = rng.chance(a.loose_single_fraction);
    const double g = t.ground().height(r.x, r.y);
    if (r.loose) {  // perched, round
      r.height = r.rx * rng.uniform(0.6, 1.0);
      r.shape = rng.uniform(0.9, 1.3);
      r.base_z = g - 0.05 * r.height;
      r.mobility = 1.0;
    } else {  // embedded, flatter
      r.height = r.rx * rng.uniform(0.45, 0.9);
      r.shape = rng.uniform(0.6, 1.0);
      r.base_z = g - r.height * rng.uniform(0.25, 0.5);
    }
    r.seed = rng.next();
    t.add_rock(r);
    ++st.rocks;
    st.loose_rocks += r.loose;
  }
  for (int p = 0; p < a.piles; ++p) {
    const bool loose = rng.chance(a.pile_loose_probability);
    double cx = a.x0 + a.pile_radius + rng.uniform() * (a.size_x - 2 * a.pile_radius);
    double cy = a.y0 + a.pile_radius + rng.uniform() * (a.size_y - 2 * a.pile_radius);
    if (static_cast<size_t>(p) < a.pile_sites.size()) {
      cx = a.x0 + a.pile_sites[static_cast<size_t>(p)][0];
      cy = a.y0 + a.pile_sites[static_cast<size_t>(p)][1];
    }
    std::vector<Rock> pile;
    for (int k = 0; k < a.pile_rocks; ++k) {
      Rock r;
      r.rx = rng.uniform(a.pile_rock_min, a.pile_rock_max);
      r.ry = r.rx * rng.uniform(0.7, 1.0);
      const double rad = 0.5 * a.pile_radius * std::fabs(rng.normal());
      const double ang = rng.uniform(0, 2 * M_PI);
      r.x = cx + std::min(rad, a.pile_radius) * std::cos(ang);
      r.y = cy + std::min(rad, a.pile_radius) * std::sin(ang);
      r.yaw = rng.uniform(0, M_PI);
      r.loose = loose;
      r.height = r.rx * rng.uniform(0.6, 0.95);
      r.shape = loose ? rng.uniform(0.9, 1.3) : rng.uniform(0.7, 1.0);
      // Resting on what is already there; cemented piles sit more packed.
      r.base_z = surface_at(t, pile, r.x, r.y) - r.height * (loose ? 0.25 : 0.45);
      r.mobility = loose ? 1.0 : 0.0;
      r.seed = rng.next();
      pile.push_back(r);
    }
    for (const Rock& r : pile) t.add_rock(r);
    st.rocks += pile.size();
    if (loose) st.loose_rocks += pile.size();
    ++st.piles;
    st.loose_piles += loose;
  }
}

}  // namespace

std::unique_ptr<Terrain> generate_world(const ScenarioSpec& s, WorldStats* stats_out) {
  double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
  for (const AreaSpec& a : s.areas) {
    x0 = std::min(x0, a.x0);
    y0 = std::min(y0, a.y0);
    x1 = std::max(x1, a.x0 + a.size_x);
    y1 = std::max(y1, a.y0 + a.size_y);
  }
  GridSpec g;
  g.resolution = s.resolution;
  g.origin_x = x0 - kMargin;
  g.origin_y = y0 - kMargin;
  g.nx = static_cast<int>(std::ceil((x1 - x0 + 2 * kMargin) / s.resolution)) + 1;
  g.ny = static_cast<int>(std::ceil((y1 - y0 + 2 * kMargin) / s.resolution)) + 1;
  auto t = std::make_unique<Terrain>(g);

  std::vector<AreaFields> fields;
  for (size_t k = 0; k < s.areas.size(); ++k) {
    const AreaSpec& a = s.areas[k];
    const uint64_t seed = mix64(s.seed * 1000003 + k);
    fields.push_back(
        AreaFields{&a, seed, quantile_threshold(seed + 2, a, 1.5 * a.patch_scale, a.sand_fraction),
                   quantile_threshold(seed + 3, a, 1.2 * a.patch_scale, a.bedrock_fraction)});
  }
  WorldStats st;
  lay_ground(*t, s, fields);
  apply_meshes(*t, s, st);
  for (const AreaFields& f : fields) place_rocks(*t, f, st);
  t->rebuild_surface();
  for (float h : t->surface().data()) {
    if (!std::isfinite(h))
      throw std::runtime_error("terrain generation produced a non-finite height");
  }

  st.cells = g.cells();
  for (int j = 0; j < g.ny; ++j) {
    for (int i = 0; i < g.nx; ++i) {
      ++st.cells_by_material[static_cast<int>(t->material_at(g.x_of(i), g.y_of(j)))];
    }
  }
  if (stats_out) *stats_out = st;
  return t;
}

}  // namespace r2d::sim
