// DEM-Kin: the rocker-bogie chassis placed on the rigid elevation grid, in
// closed form (after Tarokh & McDermott). Each wheel rests on the known
// cells under it: the highest cell less the rim's rise over it, a rigid
// circle on the cells' mean heights (or, `rover.wheel_contact: patch`, the
// highest cell under a flat patch); each bogie takes the inclination its two
// wheels give it, each rocker the one its front wheel and bogie pivot give
// it, and the body sits between the rockers (the differential) with the
// roll their pivot heights give (the arctangent of their difference over the
// level track: exact on a cross slope however steep). Horizontal wheel
// positions are those of the level chassis at the pose: a few millimetres
// off under 10 deg of tilt; on a 30 deg flank the true contacts sit about
// 0.1 m downhill of them, which moves nothing where the ground is planar
// across the track and the wheelbase.
//
// Where a wheel's footprint holds no known cell, the result is unknown; where
// only part of it is known, it is flagged by the known fraction - never
// filled in.
#pragma once

#include <array>
#include <utility>
#include <vector>

#include "core/config.hpp"
#include "core/mapping/elevation_grid.hpp"
#include "core/rocker_bogie.hpp"

namespace r2d {

struct DemKinResult {
  bool valid = false;          // every wheel found ground
  double known_fraction = 0;   // of the footprint cells, over all wheels
  double roll = 0, pitch = 0;  // Z-Y-X, as the rest of r2d
  double bogie_left = 0, bogie_right = 0;
  double rocker = 0;  // left rocker relative to the body (rocker_diff = 2x)
  double body_z = 0;
  std::array<double, 6> contact_z{};  // terrain height each wheel stands on
  double belly_clearance = 0;         // lowest gap between the belly and the terrain under it
  // What the map leaves uncertain, per wheel (m^2): the variance the map
  // gives the cell each wheel stands on, and the spread of the known cell
  // heights under its footprint (where a cell-mean map and a wheel of finite
  // size part ways: rock edges, ripples). Carried to the four angles (rad^2)
  // through the closed form's derivatives by propagate(), the wheels' errors
  // taken as independent.
  std::array<double, 6> contact_var{}, footprint_var{};
  std::array<double, 4> map_var{}, footprint_angle_var{};
};

// d(roll, pitch, bogie L, bogie R) / d(contact height of each wheel).
using DemKinJacobian = std::array<std::array<double, 6>, 4>;

// The cells each wheel's footprint covers for one heading, as offsets from
// the pose's cell (poses sit at cell centres, so they are the same for
// every pose at that heading).
// A cell under the belly: its offset from the pose's cell and where it lies
// in the body frame (along, across; m).
struct BellyCell {
  int dgx, dgy;
  double a, b;
};

struct DemKinPlan {
  std::array<std::vector<std::pair<int, int>>, kNumWheels> wheel;
  std::vector<BellyCell> belly;  // the cells under the body's footprint
  // Per cell of `wheel`, how far below the axle's lowest point the rim
  // passes over it (m): the wheel rests on the highest height - drop.
  std::array<std::vector<double>, kNumWheels> drop;
  int reach = 0;  // the largest |offset| in x or y (wheels and belly), cells
};

class DemKin {
 public:
  DemKin(const RoverGeometry& g, double grid_resolution);

  DemKinResult at(const ElevationGrid& grid, double x, double y, double yaw) const;

  // One heading layer over a region: results for rows x cols cells starting
  // at global cell (gx0, gy0), row-major, into out (sized by the caller).
  // Not thread-safe: it reuses per-heading scratch held by this object.
  void layer(const ElevationGrid& grid, int64_t gx0, int64_t gy0, int rows, int cols, double yaw,
             DemKinResult* out) const;

  // For the traversability region: the plan of a heading (allocates; at
  // start-up), and the pose on a cell with it - the four angles and
  // validity as layer() gives them, without the belly clearance (the region
  // does not publish it, and without it a pose depends on its wheels' cells
  // alone). Allocation-free. The grid's storage is addressed through tables
  // around the pose's cell: the cell at offset (dx, dy) is at row[dy] +
  // col[dx] (-1 in either: outside the grid); they must cover the plan's
  // reach.
  DemKinPlan plan(double yaw) const;
  void wheels_at_cell(const ElevationGrid& grid, const DemKinPlan& plan, const int64_t* row,
                      const int64_t* col, DemKinResult* out) const;
  // The belly clearance of a pose wheels_at_cell() placed (valid; its
  // body_z, roll and pitch), addressed alike: the lowest gap between the
  // belly plane and the known cells under it (+inf: none known), as at()
  // and layer() give it. Allocation-free.
  double belly_clearance_at(const ElevationGrid& grid, const DemKinPlan& plan, const int64_t* row,
                            const int64_t* col, const DemKinResult& r) const;

  // The angles' derivatives with respect to each wheel's contact height at
  // a valid result (the closed form's, analytic), and map_var and
  // footprint_angle_var from contact_var and footprint_var.
  // Left to the caller (at(), layer() and wheels_at_cell() fill only the
  // per-wheel parts): most poses a region evaluates need no σ.
  DemKinJacobian jacobian(const DemKinResult& r) const;
  void propagate(DemKinResult* r) const;

 private:
  // From the six contact heights to the configuration, through the links'
  // inclinations and pivot heights (chain; jacobian() differentiates it).
  struct Chain {
    double bogie_arg[2], rocker_arg[2];  // the asin arguments, clamped
    double roll_arg;                     // the roll's tangent
    double bogie_incl[2], rocker_incl[2], pivot_z[2];
  };
  Chain chain(const std::array<double, 6>& contact_z) const;
  void solve(DemKinResult* r) const;
  // The belly plane of a placed pose (level chassis approximation): its
  // height over the terrain height h at body-frame (a, b).
  struct BellyPlane {
    double z0, si, sr;
    double gap(double a, double b, double h) const { return z0 - a * si + b * sr - h; }
  };
  BellyPlane belly_plane(const DemKinResult& r) const {
    return {r.body_z + g_.belly_z, std::sin(-r.pitch), std::sin(r.roll)};
  }
  // The height a wheel centred at (x, y), heading yaw, rests on (the
  // highest known cell less the rim's rise there); also that cell's
  // variance and the spread of the footprint's cell heights.
  // (x, y): the pose; (ax, ay): the wheel's axle from it, world frame.
  bool footprint_max(const ElevationGrid& g, double x, double y, double ax, double ay, double c,
                     double s, double* h, double* var, double* spread, int* known,
                     int* total) const;
  // The rim's rise above its lowest point over a cell whose centre lies
  // (ex, ey) from the axle, heading (c, s); 0 for the patch.
  double rim_drop(double ex, double ey, double c, double s) const;

  static constexpr size_t kMaxFootprintSamples = 1024;
  RoverGeometry g_;
  double res_;
  std::vector<Eigen::Vector2d> offsets_;  // footprint sample points, wheel frame (along, across)
  // Fixed lengths and nominal inclinations of the links.
  double bogie_len_;                // rear axle -> middle axle (level at the nominal pose)
  double front_len_, front_incl0_;  // bogie pivot -> front axle
  mutable DemKinPlan plan_;
};

}  // namespace r2d
