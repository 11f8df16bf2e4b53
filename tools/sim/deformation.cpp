#include "deformation.hpp"

#include <algorithm>
#include <cmath>

#include "noise.hpp"

namespace r2d::sim {

double bekker_sinkage(const BekkerParams& p, double load_n, double wheel_radius, double wheel_width,
                      double softness) {
  if (load_n <= 0) return 0;
  const double k = (p.k_c + wheel_width * p.k_phi) / std::max(softness, 1e-3);
  const double base = 3.0 * load_n / ((3.0 - p.n) * k * std::sqrt(2.0 * wheel_radius));
  return std::pow(base, 2.0 / (2.0 * p.n + 1.0));
}

double Deformer::apply(Terrain& t, const WheelLoad& w) const {
  const int k = t.rock_at(w.contact.x(), w.contact.y());
  if (k >= 0) return t.rocks()[static_cast<size_t>(k)].loose ? disturb_rock(t, k, w) : 0.0;
  return sink_soil(t, w);
}

double Deformer::sink_soil(Terrain& t, const WheelLoad& w) const {
  const GridSpec& s = t.spec();
  const Material centre = t.material_at(w.contact.x(), w.contact.y());
  if (centre == Material::kBedrock) return 0;
  const double before = t.height(w.contact.x(), w.contact.y());
  // Contact patch: wheel width across, the chord of the sunk wheel along.
  const Eigen::Vector2d f = w.travel, l(-f.y(), f.x());
  const double guess = bekker_sinkage(m_.loose_sand, w.load, r_, b_, 1.0);
  const double half_len = std::max(std::sqrt(2.0 * r_ * std::max(guess, 0.005)), 0.015);
  const double half_w = 0.5 * b_;
  const double reach = half_len + half_w + 0.04;
  const int i0 = std::max(0, s.i_of(w.contact.x() - reach)),
            i1 = std::min(s.nx - 1, s.i_of(w.contact.x() + reach));
  const int j0 = std::max(0, s.j_of(w.contact.y() - reach)),
            j1 = std::min(s.ny - 1, s.j_of(w.contact.y() + reach));
  double displaced = 0;  // m^3 of sand pushed aside
  for (int j = j0; j <= j1; ++j) {
    for (int i = i0; i <= i1; ++i) {
      const Eigen::Vector2d d(s.x_of(i) - w.contact.x(), s.y_of(j) - w.contact.y());
      const double along = d.dot(f), across = d.dot(l);
      if (std::fabs(along) > half_len || std::fabs(across) > half_w) continue;
      const size_t c = s.index(i, j);
      if (t.top_rock_[c] >= 0) continue;  // under a rock: the rock carries it
      const Material m = t.material_[c];
      if (m == Material::kBedrock) continue;
      const BekkerParams& p = m == Material::kLooseSand ? m_.loose_sand : m_.compact_soil;
      const double target = bekker_sinkage(p, w.load, r_, b_, t.softness_[c]);
      const double extra = target - t.compaction_[c];
      if (extra <= 0) continue;
      t.ground_.data()[c] -= static_cast<float>(extra);
      t.compaction_[c] += static_cast<float>(extra);
      if (m == Material::kLooseSand) displaced += extra * s.resolution * s.resolution;
    }
  }
  if (displaced > 0) {
    // Berms: a strip 3 cm wide on each side of the rut.
    const double berm_w = 0.03;
    const double area = 2.0 * berm_w * 2.0 * half_len;
    const double dz = m_.sand_berm_fraction * displaced / area;
    for (int j = j0; j <= j1; ++j) {
      for (int i = i0; i <= i1; ++i) {
        const Eigen::Vector2d d(s.x_of(i) - w.contact.x(), s.y_of(j) - w.contact.y());
        const double along = d.dot(f), across = std::fabs(d.dot(l));
        if (std::fabs(along) > half_len || across <= half_w || across > half_w + berm_w) continue;
        const size_t c = s.index(i, j);
        if (t.material_[c] == Material::kLooseSand && t.top_rock_[c] < 0) {
          t.ground_.data()[c] += static_cast<float>(dz);
        }
      }
    }
  }
  t.rebuild_surface(w.contact.x() - reach, w.contact.y() - reach, w.contact.x() + reach,
                    w.contact.y() + reach);
  return std::max(0.0, before - t.height(w.contact.x(), w.contact.y()));
}

double Deformer::disturb_rock(Terrain& t, int k, const WheelLoad& w) const {
  Rock& r = t.rocks_[static_cast<size_t>(k)];
  if (r.mobility < 0.02) return 0;
  const double before = t.height(w.contact.x(), w.contact.y());
  const double ox = r.x, oy = r.y, oe = r.extent();
  // Each disturbance draws from the rock's own stream: same seed, same motion.
  Rng rng(r.seed);
  r.seed = rng.next();
  // What is under the rock decides how far it can settle.
  const Material below =
      t.material_[t.spec().index(std::clamp(t.spec().i_of(r.x), 0, t.spec().nx - 1),
                                 std::clamp(t.spec().j_of(r.y), 0, t.spec().ny - 1))];
  const double give = below == Material::kBedrock ? 0.3 : below == Material::kLooseSand ? 1.3 : 1.0;
  const double mob = r.mobility;
  // Load above ~1/6 of a 25 kg rover's weight moves a fresh rock fully.
  const double load_factor = std::clamp(w.load / 40.0, 0.2, 1.5);
  const double settle =
      m_.rock_settle * mob * give * load_factor * rng.uniform(0.5, 1.0) * r.height;
  const double shift = m_.rock_shift * mob * load_factor * rng.uniform(0.3, 1.0) * r.extent();
  r.base_z -= settle;
  r.height *= 1.0 - 0.25 * mob * rng.uniform(0.0, 1.0);  // tips over: lower profile
  r.x += shift * w.travel.x() + 0.3 * shift * rng.normal() * -w.travel.y();
  r.y += shift * w.travel.y() + 0.3 * shift * rng.normal() * w.travel.x();
  r.yaw += 0.5 * mob * rng.normal();
  r.mobility *= rng.uniform(0.3, 0.6);
  t.unindex_rock(k);
  t.index_rock(k);
  const double reach = std::max(oe, r.extent()) + 0.02;
  t.rebuild_surface(std::min(ox, r.x) - reach, std::min(oy, r.y) - reach, std::max(ox, r.x) + reach,
                    std::max(oy, r.y) + reach);
  return std::max(0.0, before - t.height(w.contact.x(), w.contact.y()));
}

std::array<double, 6> wheel_loads(const std::array<Eigen::Vector3d, 6>& contacts,
                                  const std::array<Eigen::Vector3d, 6>& axles,
                                  const Eigen::Vector3d& body_origin,
                                  const Eigen::Vector3d& bogie_pivot_left,
                                  const Eigen::Vector3d& bogie_pivot_right, double heading,
                                  double weight_n) {
  const Eigen::Vector2d f(std::cos(heading), std::sin(heading)), l(-f.y(), f.x());
  auto along = [&](const Eigen::Vector3d& p) { return f.dot(p.head<2>()); };
  auto across = [&](const Eigen::Vector3d& p) { return l.dot(p.head<2>()); };
  // Sides: moment balance across the heading about each side's mean contact.
  const double yl = (across(contacts[0]) + across(contacts[1]) + across(contacts[2])) / 3;
  const double yr = (across(contacts[3]) + across(contacts[4]) + across(contacts[5])) / 3;
  const double wl = std::clamp((across(body_origin) - yr) / (yl - yr), 0.0, 1.0) * weight_n;
  const double side_load[2] = {wl, weight_n - wl};
  const Eigen::Vector3d* pivots[2] = {&bogie_pivot_left, &bogie_pivot_right};
  std::array<double, 6> out{};
  for (int s = 0; s < 2; ++s) {
    const int b = 3 * s;
    const double xf = along(axles[b]), xp = along(*pivots[s]), xo = along(body_origin);
    const double front = std::clamp((xo - xp) / (xf - xp), 0.0, 1.0) * side_load[s];
    const double bogie = side_load[s] - front;
    const double xm = along(axles[b + 1]), xr = along(axles[b + 2]);
    const double mid = std::clamp((xp - xr) / (xm - xr), 0.0, 1.0) * bogie;
    out[b] = front;
    out[b + 1] = mid;
    out[b + 2] = bogie - mid;
  }
  return out;
}

}  // namespace r2d::sim
