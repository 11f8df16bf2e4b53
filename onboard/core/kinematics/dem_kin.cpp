#include "dem_kin.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace r2d {

DemKin::DemKin(const RoverGeometry& g, double grid_resolution) : g_(g), res_(grid_resolution) {
  const double step = 0.5 * res_;
  const double half_w = 0.5 * g.wheel_width, r = g.wheel_radius;
  // A millimetre off the half-cell lattice, so that no sample sits exactly
  // on a cell boundary (where rounding would pick either cell).
  const double nudge = 1e-3;
  if (g.contact == WheelContact::kPatch) {
    // A flat ground patch a third of a diameter long, the wheel's width.
    const double half_l = r / 3.0;
    for (double a = -half_l; a <= half_l + 1e-9; a += step) {
      for (double c = -half_w; c <= half_w + 1e-9; c += step) {
        offsets_.emplace_back(a + nudge, c + nudge);
      }
    }
  } else {
    // The rim over the wheel's whole length (its width across), sampled at
    // half a cell: a rock a few centimetres ahead of the axle lifts the
    // wheel before the axle is over it, by its height less the rim's rise
    // there. On a 5 cm grid over steep-sided rocks this took a fifth off
    // DEM-Kin's bogie error against the simulator's contact solver (3.8 ->
    // 3.0 deg; the README's "DEM-Kin's wheel as a rim").
    const int along = static_cast<int>(std::floor(r / step - 1e-9));
    for (int k = -along; k <= along; ++k) {
      const double a = k * step;
      for (double c = -half_w; c <= half_w + 1e-9; c += step) {
        offsets_.emplace_back(a + nudge, c + nudge);
      }
    }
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

// Running moments of the known cells under one footprint, and the height
// the wheel rests on: the highest cell less the rim's rise over it.
struct Footprint {
  double best = -std::numeric_limits<double>::infinity(), best_var = 0;
  double sum = 0, sum2 = 0;
  int n = 0;
  void add(double h, double drop, double v) {
    if (h - drop > best) {
      best = h - drop;
      best_var = v;
    }
    sum += h;
    sum2 += h * h;
    ++n;
  }
  double spread() const { return n > 1 ? std::max(0.0, (sum2 - sum * sum / n) / (n - 1)) : 0.0; }
};

}  // namespace

double DemKin::rim_drop(double ex, double ey, double c, double s) const {
  if (g_.contact == WheelContact::kPatch) return 0.0;
  const double r = g_.wheel_radius;
  // A cell holds its mean height over its whole face: the rim meets it at
  // the face's nearest edge along the wheel (the cell's half extent on the
  // heading). Taking the centre instead fitted the training log's rigid
  // truth worse (bogies 1.78 / 1.95 against 1.68 / 1.89 deg).
  const double along = std::fabs(ex * c + ey * s);
  const double d = std::max(0.0, along - 0.5 * res_ * (std::fabs(c) + std::fabs(s)));
  return d >= r ? r : r - std::sqrt(r * r - d * d);
}

bool DemKin::footprint_max(const ElevationGrid& grid, double x, double y, double ax, double ay,
                           double c, double s, double* h, double* var, double* spread, int* known,
                           int* total) const {
  Footprint f;
  // Samples are half a cell apart, so most cells are met more than once;
  // each counts once, as plan() does. The rim's drop over a cell is
  // reckoned from the pose's cell, as plan() does for cell-centred poses.
  std::array<size_t, kMaxFootprintSamples> met;
  int n_met = 0;
  const int64_t pgx = grid.gx_of(x), pgy = grid.gy_of(y);
  const double fx = (static_cast<double>(pgx) + 0.5) * res_ - x;
  const double fy = (static_cast<double>(pgy) + 0.5) * res_ - y;
  const double wx = x + ax, wy = y + ay;
  for (const Eigen::Vector2d& o : offsets_) {
    const double px = wx + c * o.x() - s * o.y(), py = wy + s * o.x() + c * o.y();
    const int64_t gx = grid.gx_of(px), gy = grid.gy_of(py);
    ++*total;
    if (!grid.inside(gx, gy)) continue;
    const size_t i = grid.index(gx, gy);
    if (!grid.known(i)) continue;
    ++*known;
    if (std::find(met.begin(), met.begin() + n_met, i) != met.begin() + n_met) continue;
    met[static_cast<size_t>(n_met++)] = i;
    const double drop = rim_drop(static_cast<double>(gx - pgx) * res_ + fx - ax,
                                 static_cast<double>(gy - pgy) * res_ + fy - ay, c, s);
    f.add(grid.height(i), drop, grid.variance(i));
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
    const double ax = c * axles[i].x() - s * axles[i].y();
    const double ay = s * axles[i].x() + c * axles[i].y();
    all &= footprint_max(grid, x, y, ax, ay, c, s, &r.contact_z[i], &r.contact_var[i],
                         &r.footprint_var[i], &known, &total);
  }
  r.known_fraction = total ? static_cast<double>(known) / total : 0;
  if (!all) return r;
  solve(&r);
  // Belly: the highest known cell under the body footprint against the
  // belly plane (level chassis approximation).
  const BellyPlane belly = belly_plane(r);
  double worst = std::numeric_limits<double>::infinity();
  for (double a = -0.5 * g_.body_length; a <= 0.5 * g_.body_length + 1e-9; a += res_) {
    for (double b = -0.5 * g_.body_width; b <= 0.5 * g_.body_width + 1e-9; b += res_) {
      const float h = grid.height_at(x + c * a - s * b, y + s * a + c * b);
      if (!std::isnan(h)) worst = std::min(worst, belly.gap(a, b, h));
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
  // The pivots' heights are taken over the level chassis' track, so their
  // difference over it is the ground's cross slope, whose arctangent is the
  // roll on ground planar across the track - where large rolls come from.
  // (Its arcsine, the chassis' own rise over the track, assumed the tilted
  // track's horizontal span unchanged: 37 deg of cross slope read as 50.)
  ch.roll_arg = (ch.pivot_z[0] - ch.pivot_z[1]) / (2 * g_.half_track);
  return ch;
}

void DemKin::solve(DemKinResult* out) const {
  DemKinResult& r = *out;
  const Chain ch = chain(r.contact_z);
  const double body_incl = 0.5 * (ch.rocker_incl[0] + ch.rocker_incl[1]);  // the differential
  r.pitch = -body_incl;
  r.roll = std::atan(ch.roll_arg);
  r.rocker = 0.5 * (ch.rocker_incl[0] - ch.rocker_incl[1]);
  r.bogie_left = ch.bogie_incl[0] - ch.rocker_incl[0];
  r.bogie_right = ch.bogie_incl[1] - ch.rocker_incl[1];
  r.body_z = 0.5 * (ch.pivot_z[0] + ch.pivot_z[1]);
}

DemKinJacobian DemKin::jacobian(const DemKinResult& r) const {
  // The chain rule through chain(): each asin's derivative is 1 / cos of
  // its angle, and 0 where the argument was clamped (a link at its limit
  // does not follow its wheels); the roll's atan's is 1 / (1 + arg^2).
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
  const double kroll = 1.0 / ((1 + ch.roll_arg * ch.roll_arg) * 2 * g_.half_track);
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
    const double ax = c * axles[i].x() - s * axles[i].y();
    const double ay = s * axles[i].x() + c * axles[i].y();
    for (const Eigen::Vector2d& o : offsets_) {
      const double dx = c * (axles[i].x() + o.x()) - s * (axles[i].y() + o.y());
      const double dy = s * (axles[i].x() + o.x()) + c * (axles[i].y() + o.y());
      const std::pair<int, int> cell{static_cast<int>(std::floor(0.5 + dx / res_)),
                                     static_cast<int>(std::floor(0.5 + dy / res_))};
      if (std::find(p.wheel[i].begin(), p.wheel[i].end(), cell) == p.wheel[i].end()) {
        p.wheel[i].push_back(cell);
        p.drop[i].push_back(rim_drop(cell.first * res_ - ax, cell.second * res_ - ay, c, s));
        p.reach = std::max({p.reach, std::abs(cell.first), std::abs(cell.second)});
      }
    }
  }
  for (double a = -0.5 * g_.body_length; a <= 0.5 * g_.body_length + 1e-9; a += res_) {
    for (double b = -0.5 * g_.body_width; b <= 0.5 * g_.body_width + 1e-9; b += res_) {
      const BellyCell cell{static_cast<int>(std::floor(0.5 + (c * a - s * b) / res_)),
                           static_cast<int>(std::floor(0.5 + (s * a + c * b) / res_)), a, b};
      p.belly.push_back(cell);
      p.reach = std::max({p.reach, std::abs(cell.dgx), std::abs(cell.dgy)});
    }
  }
  return p;
}

double DemKin::belly_clearance_at(const ElevationGrid& grid, const DemKinPlan& plan,
                                  const int64_t* row, const int64_t* col,
                                  const DemKinResult& r) const {
  const BellyPlane belly = belly_plane(r);
  double worst = std::numeric_limits<double>::infinity();
  for (const BellyCell& b : plan.belly) {
    const int64_t rb = row[b.dgy], cb = col[b.dgx];
    if (rb < 0 || cb < 0) continue;
    const size_t k = static_cast<size_t>(rb + cb);
    if (!grid.known(k)) continue;
    worst = std::min(worst, belly.gap(b.a, b.b, grid.height(k)));
  }
  return worst;
}

void DemKin::wheels_at_cell(const ElevationGrid& grid, const DemKinPlan& plan, const int64_t* row,
                            const int64_t* col, DemKinResult* out) const {
  DemKinResult& r = *out;
  r = DemKinResult{};
  int known = 0, total = 0;
  bool all = true;
  for (int i = 0; i < kNumWheels; ++i) {
    Footprint f;
    for (size_t j = 0; j < plan.wheel[i].size(); ++j) {
      const auto& [dx, dy] = plan.wheel[i][j];
      ++total;
      const int64_t rb = row[dy], cb = col[dx];
      if (rb < 0 || cb < 0) continue;
      const size_t k = static_cast<size_t>(rb + cb);
      if (!grid.known(k)) continue;
      ++known;
      f.add(grid.height(k), plan.drop[i][j], grid.variance(k));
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
  plan_ = plan(yaw);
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
        for (size_t j = 0; j < plan_.wheel[i].size(); ++j) {
          const auto& [dx, dy] = plan_.wheel[i][j];
          ++total;
          const long k = local(lx + dx, ly + dy);
          if (k < 0 || !grid.known(static_cast<size_t>(k))) continue;
          ++known;
          f.add(grid.height(static_cast<size_t>(k)), plan_.drop[i][j],
                grid.variance(static_cast<size_t>(k)));
        }
        all &= std::isfinite(f.best);
        r.contact_z[i] = f.best;
        r.contact_var[i] = f.best_var;
        r.footprint_var[i] = f.spread();
      }
      r.known_fraction = total ? static_cast<double>(known) / total : 0;
      if (!all) continue;
      solve(&r);
      const BellyPlane belly = belly_plane(r);
      double worst = std::numeric_limits<double>::infinity();
      for (const BellyCell& b : plan_.belly) {
        const long k = local(lx + b.dgx, ly + b.dgy);
        if (k < 0 || !grid.known(static_cast<size_t>(k))) continue;
        worst = std::min(worst, belly.gap(b.a, b.b, grid.height(static_cast<size_t>(k))));
      }
      r.belly_clearance = worst;
      r.valid = true;
    }
  }
}

}  // namespace r2d
