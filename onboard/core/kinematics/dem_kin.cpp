#include "dem_kin.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace r2d {

DemKin::DemKin(const RoverGeometry& g, double grid_resolution) : g_(g), res_(grid_resolution) {
  // The footprint: the wheel's width across, its ground patch (a third of a
  // diameter) along, sampled at half a cell.
  const double step = 0.5 * res_;
  const double half_w = 0.5 * g.wheel_width, half_l = g.wheel_radius / 3.0;
  // A millimetre off the half-cell lattice, so that no sample sits exactly
  // on a cell boundary (where rounding would pick either cell).
  const double nudge = 1e-3;
  for (double a = -half_l; a <= half_l + 1e-9; a += step) {
    for (double c = -half_w; c <= half_w + 1e-9; c += step)
      offsets_.emplace_back(a + nudge, c + nudge);
  }
  if (offsets_.size() > kMaxFootprintSamples)
    throw std::invalid_argument("DemKin: a wheel footprint wider than " +
                                std::to_string(kMaxFootprintSamples) + " samples at this grid");
  // Bogie: rear axle -> middle axle; rocker: bogie pivot -> front axle.
  const double bdx = g.middle_wheel_x - g.rear_wheel_x;
  bogie_len_ = bdx;  // both axles at axle_z: the line is level at the nominal pose
  const double fdx = g.front_wheel_x - g.bogie_pivot_x, fdz = g.axle_z - g.bogie_pivot_z;
  front_len_ = std::hypot(fdx, fdz);
  front_incl0_ = std::atan2(fdz, fdx);
}

namespace {

// Running moments of the known cells under one footprint, and the highest.
struct Footprint {
  double best = -std::numeric_limits<double>::infinity(), best_var = 0;
  double sum = 0, sum2 = 0;
  int n = 0;
  void add(double h, double v) {
    if (h > best) {
      best = h;
      best_var = v;
    }
    sum += h;
    sum2 += h * h;
    ++n;
  }
  double spread() const { return n > 1 ? std::max(0.0, (sum2 - sum * sum / n) / (n - 1)) : 0.0; }
};

}  // namespace

bool DemKin::footprint_max(const ElevationGrid& grid, double x, double y, double c, double s,
                           double* h, double* var, double* spread, int* known, int* total) const {
  Footprint f;
  // Samples are half a cell apart, so most cells are met more than once;
  // the moments count each cell once, as layer()'s plans do.
  std::array<size_t, kMaxFootprintSamples> met;
  int n_met = 0;
  for (const Eigen::Vector2d& o : offsets_) {
    const double px = x + c * o.x() - s * o.y(), py = y + s * o.x() + c * o.y();
    const int64_t gx = grid.gx_of(px), gy = grid.gy_of(py);
    ++*total;
    if (!grid.inside(gx, gy)) continue;
    const size_t i = grid.index(gx, gy);
    if (!grid.known(i)) continue;
    ++*known;
    if (std::find(met.begin(), met.begin() + n_met, i) != met.begin() + n_met) continue;
    met[static_cast<size_t>(n_met++)] = i;
    f.add(grid.height(i), grid.variance(i));
  }
  *h = f.best;
  *var = f.best_var;
  *spread = f.spread();
  return std::isfinite(f.best);
}

DemKinResult DemKin::at(const ElevationGrid& grid, double x, double y, double yaw) const {
  DemKinResult r;
  const double c = std::cos(yaw), s = std::sin(yaw);
  const auto axles = axle_centres_body(g_, Joints{});
  int known = 0, total = 0;
  bool all = true;
  for (int i = 0; i < kNumWheels; ++i) {
    const double wx = x + c * axles[i].x() - s * axles[i].y();
    const double wy = y + s * axles[i].x() + c * axles[i].y();
    all &= footprint_max(grid, wx, wy, c, s, &r.contact_z[i], &r.contact_var[i],
                         &r.footprint_var[i], &known, &total);
  }
  r.known_fraction = total ? static_cast<double>(known) / total : 0;
  if (!all) return r;
  solve(&r);
  // Belly: the highest known cell under the body footprint against the
  // belly plane (level chassis approximation).
  const double body_incl = -r.pitch;
  double worst = std::numeric_limits<double>::infinity();
  for (double a = -0.5 * g_.body_length; a <= 0.5 * g_.body_length + 1e-9; a += res_) {
    for (double b = -0.5 * g_.body_width; b <= 0.5 * g_.body_width + 1e-9; b += res_) {
      const double bz = r.body_z + g_.belly_z - a * std::sin(body_incl) + b * std::sin(r.roll);
      const float h = grid.height_at(x + c * a - s * b, y + s * a + c * b);
      if (!std::isnan(h)) worst = std::min(worst, bz - h);
    }
  }
  r.belly_clearance = worst;
  r.valid = true;
  return r;
}

DemKin::Chain DemKin::chain(const std::array<double, 6>& contact_z) const {
  // Per side, in the vertical plane along the heading; heights of the axles.
  Chain ch;
  for (int side = 0; side < 2; ++side) {
    const int b = 3 * side;
    const double zf = contact_z[b] + g_.wheel_radius;
    const double zm = contact_z[b + 1] + g_.wheel_radius;
    const double zr = contact_z[b + 2] + g_.wheel_radius;
    // Bogie: its two axles fix its inclination and so its pivot.
    ch.bogie_arg[side] = std::clamp((zm - zr) / bogie_len_, -1.0, 1.0);
    const double gb = std::asin(ch.bogie_arg[side]);
    const double px = g_.bogie_pivot_x - g_.rear_wheel_x, pz = g_.bogie_pivot_z - g_.axle_z;
    const double zp = zr + std::sin(gb) * px + std::cos(gb) * pz;
    // Rocker: its front axle and the bogie pivot fix its inclination.
    ch.rocker_arg[side] = std::clamp((zf - zp) / front_len_, -1.0, 1.0);
    const double gr = std::asin(ch.rocker_arg[side]) - front_incl0_;
    // Rocker pivot: from the front axle back along the rocker.
    const double ox = -g_.front_wheel_x, oz = -g_.axle_z;
    ch.pivot_z[side] = zf + std::sin(gr) * ox + std::cos(gr) * oz;
    ch.rocker_incl[side] = gr;
    ch.bogie_incl[side] = gb;
  }
  ch.roll_arg = std::clamp((ch.pivot_z[0] - ch.pivot_z[1]) / (2 * g_.half_track), -1.0, 1.0);
  return ch;
}

void DemKin::solve(DemKinResult* out) const {
  DemKinResult& r = *out;
  const Chain ch = chain(r.contact_z);
  const double body_incl = 0.5 * (ch.rocker_incl[0] + ch.rocker_incl[1]);  // the differential
  r.pitch = -body_incl;
  r.roll = std::asin(ch.roll_arg);
  r.rocker = 0.5 * (ch.rocker_incl[0] - ch.rocker_incl[1]);
  r.bogie_left = ch.bogie_incl[0] - ch.rocker_incl[0];
  r.bogie_right = ch.bogie_incl[1] - ch.rocker_incl[1];
  r.body_z = 0.5 * (ch.pivot_z[0] + ch.pivot_z[1]);
}

DemKinJacobian DemKin::jacobian(const DemKinResult& r) const {
  // The chain rule through chain(): each asin's derivative is 1 / cos of
  // its angle, and 0 where the argument was clamped (a link at its limit
  // does not follow its wheels).
  const Chain ch = chain(r.contact_z);
  auto dasin = [](double arg) {
    return std::fabs(arg) < 1.0 ? 1.0 / std::sqrt(1 - arg * arg) : 0.0;
  };
  const double px = g_.bogie_pivot_x - g_.rear_wheel_x, pz = g_.bogie_pivot_z - g_.axle_z;
  const double ox = -g_.front_wheel_x, oz = -g_.axle_z;
  // d(rocker inclination) and d(pivot height) per side, over that side's
  // front, middle and rear wheels.
  double dgr[2][3], dpiv[2][3], dgb[2][3];
  for (int side = 0; side < 2; ++side) {
    const double gb = ch.bogie_incl[side], gr = ch.rocker_incl[side];
    const double kb = dasin(ch.bogie_arg[side]) / bogie_len_;
    dgb[side][0] = 0;
    dgb[side][1] = kb;
    dgb[side][2] = -kb;
    const double lever = std::cos(gb) * px - std::sin(gb) * pz;  // d zp / d gb
    const double dzp[3] = {0, lever * dgb[side][1], 1 + lever * dgb[side][2]};
    const double kr = dasin(ch.rocker_arg[side]) / front_len_;
    const double arm = std::cos(gr) * ox - std::sin(gr) * oz;  // d pivot / d gr
    for (int w = 0; w < 3; ++w) {
      dgr[side][w] = kr * ((w == 0 ? 1.0 : 0.0) - dzp[w]);
      dpiv[side][w] = (w == 0 ? 1.0 : 0.0) + arm * dgr[side][w];
    }
  }
  const double kroll = dasin(ch.roll_arg) / (2 * g_.half_track);
  DemKinJacobian j{};
  for (int side = 0; side < 2; ++side)
    for (int w = 0; w < 3; ++w) {
      const int i = 3 * side + w;
      j[0][i] = kroll * (side == 0 ? dpiv[0][w] : -dpiv[1][w]);
      j[1][i] = -0.5 * dgr[side][w];
      j[2 + side][i] = dgb[side][w] - dgr[side][w];
    }
  return j;
}

void DemKin::propagate(DemKinResult* r) const {
  const DemKinJacobian j = jacobian(*r);
  for (int a = 0; a < 4; ++a) {
    double m = 0, f = 0;
    for (int w = 0; w < kNumWheels; ++w) {
      m += j[a][w] * j[a][w] * r->contact_var[w];
      f += j[a][w] * j[a][w] * r->footprint_var[w];
    }
    r->map_var[a] = m;
    r->footprint_angle_var[a] = f;
  }
}

DemKinPlan DemKin::plan(double yaw) const {
  const double c = std::cos(yaw), s = std::sin(yaw);
  const auto axles = axle_centres_body(g_, Joints{});
  DemKinPlan p;
  for (int i = 0; i < kNumWheels; ++i) {
    for (const Eigen::Vector2d& o : offsets_) {
      const double dx = c * (axles[i].x() + o.x()) - s * (axles[i].y() + o.y());
      const double dy = s * (axles[i].x() + o.x()) + c * (axles[i].y() + o.y());
      const std::pair<int, int> cell{static_cast<int>(std::floor(0.5 + dx / res_)),
                                     static_cast<int>(std::floor(0.5 + dy / res_))};
      if (std::find(p.wheel[i].begin(), p.wheel[i].end(), cell) == p.wheel[i].end()) {
        p.wheel[i].push_back(cell);
        p.reach = std::max({p.reach, std::abs(cell.first), std::abs(cell.second)});
      }
    }
  }
  return p;
}

void DemKin::wheels_at_cell(const ElevationGrid& grid, const DemKinPlan& plan, const int64_t* row,
                            const int64_t* col, DemKinResult* out) const {
  DemKinResult& r = *out;
  r = DemKinResult{};
  int known = 0, total = 0;
  bool all = true;
  for (int i = 0; i < kNumWheels; ++i) {
    Footprint f;
    for (const auto& [dx, dy] : plan.wheel[i]) {
      ++total;
      const int64_t rb = row[dy], cb = col[dx];
      if (rb < 0 || cb < 0) continue;
      const size_t k = static_cast<size_t>(rb + cb);
      if (!grid.known(k)) continue;
      ++known;
      f.add(grid.height(k), grid.variance(k));
    }
    all &= std::isfinite(f.best);
    r.contact_z[i] = f.best;
    r.contact_var[i] = f.best_var;
    r.footprint_var[i] = f.spread();
  }
  r.known_fraction = total ? static_cast<double>(known) / total : 0;
  if (!all) return;
  solve(&r);
  r.valid = true;
}

void DemKin::layer(const ElevationGrid& grid, int64_t gx0, int64_t gy0, int rows, int cols,
                   double yaw, DemKinResult* out) const {
  // Poses sit at cell centres, so for one heading every wheel's footprint
  // and the belly cover the same cells relative to the pose's cell: work
  // those out once, then each pose is lookups and the closed form.
  const double c = std::cos(yaw), s = std::sin(yaw);
  plan_wheel_ = plan(yaw).wheel;
  plan_belly_.clear();
  for (double a = -0.5 * g_.body_length; a <= 0.5 * g_.body_length + 1e-9; a += res_) {
    for (double b = -0.5 * g_.body_width; b <= 0.5 * g_.body_width + 1e-9; b += res_) {
      plan_belly_.push_back(BellyCell{static_cast<int>(std::floor(0.5 + (c * a - s * b) / res_)),
                                      static_cast<int>(std::floor(0.5 + (s * a + c * b) / res_)), a,
                                      b});
    }
  }
  const int n = grid.size();
  const int64_t ox = grid.origin_gx(), oy = grid.origin_gy();
  const int wx = static_cast<int>(grid.index(ox, oy) % static_cast<size_t>(n));
  const int wy = static_cast<int>(grid.index(ox, oy) / static_cast<size_t>(n));
  // Storage index of the cell at window-local (lx, ly), or -1 outside.
  auto local = [&](int lx, int ly) -> long {
    if (lx < 0 || ly < 0 || lx >= n || ly >= n) return -1;
    int col = lx + wx, row = ly + wy;
    col -= col >= n ? n : 0;
    row -= row >= n ? n : 0;
    return static_cast<long>(row) * n + col;
  };
  for (int rr = 0; rr < rows; ++rr) {
    for (int cc = 0; cc < cols; ++cc) {
      DemKinResult& r = out[static_cast<size_t>(rr) * cols + cc];
      r = DemKinResult{};
      const int lx = static_cast<int>(gx0 + cc - ox), ly = static_cast<int>(gy0 + rr - oy);
      int known = 0, total = 0;
      bool all = true;
      for (int i = 0; i < kNumWheels; ++i) {
        Footprint f;
        for (const auto& [dx, dy] : plan_wheel_[i]) {
          ++total;
          const long k = local(lx + dx, ly + dy);
          if (k < 0 || !grid.known(static_cast<size_t>(k))) continue;
          ++known;
          f.add(grid.height(static_cast<size_t>(k)), grid.variance(static_cast<size_t>(k)));
        }
        all &= std::isfinite(f.best);
        r.contact_z[i] = f.best;
        r.contact_var[i] = f.best_var;
        r.footprint_var[i] = f.spread();
      }
      r.known_fraction = total ? static_cast<double>(known) / total : 0;
      if (!all) continue;
      solve(&r);
      const double si = std::sin(-r.pitch), sr = std::sin(r.roll);
      double worst = std::numeric_limits<double>::infinity();
      for (const BellyCell& b : plan_belly_) {
        const long k = local(lx + b.dgx, ly + b.dgy);
        if (k < 0 || !grid.known(static_cast<size_t>(k))) continue;
        worst = std::min(worst, r.body_z + g_.belly_z - b.a * si + b.b * sr -
                                    grid.height(static_cast<size_t>(k)));
      }
      r.belly_clearance = worst;
      r.valid = true;
    }
  }
}

}  // namespace r2d
