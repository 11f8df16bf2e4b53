#include "dem_kin.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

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
  // Bogie: rear axle -> middle axle; rocker: bogie pivot -> front axle.
  const double bdx = g.middle_wheel_x - g.rear_wheel_x;
  bogie_len_ = bdx;  // both axles at axle_z: the line is level at the nominal pose
  const double fdx = g.front_wheel_x - g.bogie_pivot_x, fdz = g.axle_z - g.bogie_pivot_z;
  front_len_ = std::hypot(fdx, fdz);
  front_incl0_ = std::atan2(fdz, fdx);
}

bool DemKin::footprint_max(const ElevationGrid& grid, double x, double y, double c, double s,
                           double* h, int* known, int* total) const {
  double best = -std::numeric_limits<double>::infinity();
  for (const Eigen::Vector2d& o : offsets_) {
    const double px = x + c * o.x() - s * o.y(), py = y + s * o.x() + c * o.y();
    const int64_t gx = grid.gx_of(px), gy = grid.gy_of(py);
    ++*total;
    if (!grid.inside(gx, gy)) continue;
    const size_t i = grid.index(gx, gy);
    if (!grid.known(i)) continue;
    ++*known;
    best = std::max(best, static_cast<double>(grid.height(i)));
  }
  *h = best;
  return std::isfinite(best);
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
    all &= footprint_max(grid, wx, wy, c, s, &r.contact_z[i], &known, &total);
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

void DemKin::solve(DemKinResult* out) const {
  DemKinResult& r = *out;

  // Per side, in the vertical plane along the heading; heights of the axles.
  double pivot_z[2], rocker_incl[2], bogie_incl[2];
  for (int side = 0; side < 2; ++side) {
    const int b = 3 * side;
    const double zf = r.contact_z[b] + g_.wheel_radius;
    const double zm = r.contact_z[b + 1] + g_.wheel_radius;
    const double zr = r.contact_z[b + 2] + g_.wheel_radius;
    // Bogie: its two axles fix its inclination and so its pivot.
    const double gb = std::asin(std::clamp((zm - zr) / bogie_len_, -1.0, 1.0));
    const double px = g_.bogie_pivot_x - g_.rear_wheel_x, pz = g_.bogie_pivot_z - g_.axle_z;
    const double zp = zr + std::sin(gb) * px + std::cos(gb) * pz;
    // Rocker: its front axle and the bogie pivot fix its inclination.
    const double gr = std::asin(std::clamp((zf - zp) / front_len_, -1.0, 1.0)) - front_incl0_;
    // Rocker pivot: from the front axle back along the rocker.
    const double ox = -g_.front_wheel_x, oz = -g_.axle_z;
    pivot_z[side] = zf + std::sin(gr) * ox + std::cos(gr) * oz;
    rocker_incl[side] = gr;
    bogie_incl[side] = gb;
  }
  const double body_incl = 0.5 * (rocker_incl[0] + rocker_incl[1]);  // the differential
  r.pitch = -body_incl;
  r.roll = std::asin(std::clamp((pivot_z[0] - pivot_z[1]) / (2 * g_.half_track), -1.0, 1.0));
  r.rocker = 0.5 * (rocker_incl[0] - rocker_incl[1]);
  r.bogie_left = bogie_incl[0] - rocker_incl[0];
  r.bogie_right = bogie_incl[1] - rocker_incl[1];
  r.body_z = 0.5 * (pivot_z[0] + pivot_z[1]);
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
    float best = -std::numeric_limits<float>::infinity();
    for (const auto& [dx, dy] : plan.wheel[i]) {
      ++total;
      const int64_t rb = row[dy], cb = col[dx];
      if (rb < 0 || cb < 0) continue;
      const size_t k = static_cast<size_t>(rb + cb);
      if (!grid.known(k)) continue;
      ++known;
      best = std::max(best, grid.height(k));
    }
    all &= std::isfinite(best);
    r.contact_z[i] = best;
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
        float best = -std::numeric_limits<float>::infinity();
        for (const auto& [dx, dy] : plan_wheel_[i]) {
          ++total;
          const long k = local(lx + dx, ly + dy);
          if (k < 0 || !grid.known(static_cast<size_t>(k))) continue;
          ++known;
          best = std::max(best, grid.height(static_cast<size_t>(k)));
        }
        all &= std::isfinite(best);
        r.contact_z[i] = best;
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
