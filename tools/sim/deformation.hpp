// How the terrain gives way under the wheels.
//
// Soil: Bekker's pressure-sinkage law p = (k_c / b + k_phi) z^n for a rigid
// wheel of diameter D and width b under load W gives the static sinkage
//     z = ( 3 W / ((3 - n) (k_c + b k_phi) sqrt(D)) )^(2 / (2n + 1))
// (Bekker 1969; Wong, Theory of Ground Vehicles, ch. 2). Sinkage grows with
// load and with softness (a per-cell multiplier dividing k_c and k_phi).
// Soil remembers how far it has been compacted: a cell sinks only by what
// the current load adds beyond its previous sinkage, so ruts persist and a
// second pass with the same load sinks little. Loose sand pushes part of the
// displaced volume into berms beside the rut. Bedrock never deforms.
//
// Rocks: stable (embedded) rocks never move. A loose rock loaded by a wheel
// settles (sinks into what is under it), tips (loses height) and shifts
// along the wheel's travel; each disturbance uses up part of its mobility,
// so it comes to rest after a few loadings.
#pragma once

#include <Eigen/Core>
#include <array>

#include "terrain.hpp"

namespace r2d::sim {

struct BekkerParams {
  double n;      // sinkage exponent
  double k_c;    // cohesive modulus, N/m^(n+1)
  double k_phi;  // frictional modulus, N/m^(n+2)
};

struct SoilModel {
  BekkerParams compact_soil{0.8, 2.0e3, 3.0e6};
  BekkerParams loose_sand{1.1, 0.9e3, 1.5e6};  // dry sand (Wong)
  double sand_berm_fraction = 0.3;             // of the displaced volume
  double rock_settle = 0.35;  // fraction of exposed height a fresh loose rock can settle
  double rock_shift = 0.35;   // fraction of its radius a fresh loose rock can shift
};

// Static sinkage (m) of a rigid wheel; softness >= 1 makes the soil softer.
double bekker_sinkage(const BekkerParams& p, double load_n, double wheel_radius, double wheel_width,
                      double softness);

struct WheelLoad {
  Eigen::Vector3d contact;  // world contact point
  Eigen::Vector2d travel;   // unit direction the wheel moves in (x, y)
  double load;              // N
};

class Deformer {
 public:
  Deformer(const SoilModel& m, double wheel_radius, double wheel_width)
      : m_(m), r_(wheel_radius), b_(wheel_width) {}

  // Applies one wheel's load. Returns how far the surface under the contact
  // point dropped as a result (m, >= 0).
  double apply(Terrain& t, const WheelLoad& w) const;

 private:
  double sink_soil(Terrain& t, const WheelLoad& w) const;
  double disturb_rock(Terrain& t, int k, const WheelLoad& w) const;
  SoilModel m_;
  double r_, b_;
};

// Quasi-static normal loads on the six wheels (LF, LM, LR, RF, RM, RR) from
// the rover's weight acting at the body origin: the differential shares it
// between the sides by lever arms across, each rocker between its front
// wheel and bogie pivot, each bogie between its two wheels, by lever arms
// along the heading.
std::array<double, 6> wheel_loads(const std::array<Eigen::Vector3d, 6>& contacts,
                                  const std::array<Eigen::Vector3d, 6>& axles,
                                  const Eigen::Vector3d& body_origin,
                                  const Eigen::Vector3d& bogie_pivot_left,
                                  const Eigen::Vector3d& bogie_pivot_right, double heading,
                                  double weight_n);

}  // namespace r2d::sim
