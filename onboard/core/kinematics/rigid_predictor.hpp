// The rigid-terrain prediction at one state (x, y, heading), as the rover
// and the trainer both compute it: DEM-Kin at the state itself; Kin-GP-VE
// at the state from the DEM-Kin lattice around it; the curvature features
// of each angle's Kin-GP-VE field over the 3 x 3 lattice nodes around the
// state's node, at its heading bin (paper Eqs. 1-3); and the terrain
// descriptors at its cell. Buffers are
// sized at construction; a query allocates nothing.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <vector>

#include "core/appearance/appearance_descriptors.hpp"
#include "core/config.hpp"
#include "core/kinematics/dem_kin.hpp"
#include "core/kinematics/kin_gp_ve.hpp"
#include "core/kinematics/terrain_descriptors.hpp"
#include "core/mapping/elevation_grid.hpp"

namespace r2d {

struct RigidFeatures {
  DemKinResult dem;  // at the exact state
  GpPrediction gp;   // Kin-GP-VE at the exact state (samples 0: no lattice data)
  bool curv_valid = false;
  std::array<double, kNumAngles> curv{};  // combined curvature of each angle's field
  // The terrain descriptors at the state's cell (terrain_descriptors.hpp).
  bool terrain_valid = false;
  std::array<double, kTerrainDescriptors> terrain{};
  // The appearance descriptors at the state (appearance_descriptors.hpp),
  // filled by the caller that holds the colour grid.
  bool appearance_valid = false;
  std::array<double, kAppearanceDescriptors> appearance{};
  // The lattice node the state falls in.
  int64_t gx = 0, gy = 0;
  int bin = 0;
  // The squared gradient of each angle's DEM-Kin field at the state's node
  // (central differences over the cells beside it, rad^2/m^2; 0 where one
  // is unknown): what a position error moves the angle by.
  std::array<double, kNumAngles> grad2{};
  // The kernel's σ model term (map_sd_var) when the caller holds it already
  // (the region keeps it per pose); otherwise it is computed from dem.
  bool has_map_sd = false;
  std::array<double, kNumAngles> map_sd{};
};

// The four cells beside a node, as (dx, dy) cell offsets, in the order
// field_grad2 reads them: x-, x+, y-, y+.
constexpr int kBesideNode[4][2] = {{-1, 0}, {1, 0}, {0, -1}, {0, 1}};

// The squared gradient from DEM-Kin at the four cells beside a node
// (kBesideNode; ok: each known), cell size res.
inline double field_grad2(const double v[4], const bool ok[4], double res) {
  const double gx = ok[0] && ok[1] ? (v[1] - v[0]) / (2 * res) : 0.0;
  const double gy = ok[2] && ok[3] ? (v[3] - v[2]) / (2 * res) : 0.0;
  return gx * gx + gy * gy;
}

// DEM-Kin's configuration as the four angles Kin-GP-VE models.
inline std::array<double, kNumAngles> angles_of(const DemKinResult& r) {
  return {r.roll, r.pitch, r.bogie_left, r.bogie_right};
}

// The σ model's map and footprint part at a DEM-Kin result (rad^2; 0 where
// DEM-Kin found no ground).
inline double map_sd_var(const StateKernel& k, const DemKinResult& d, int a) {
  return d.valid ? k.map_gain * d.map_var[a] + k.footprint_gain * d.footprint_angle_var[a] : 0.0;
}
// Kin-GP-VE's variance at a state (rad^2): the GP's own, plus the σ model
// of its kernel - where the map under the wheels is uncertain, rougher than
// a wheel on cell means can follow, or the angle changes fast with
// position, the prediction says so.
inline double rigid_var(const StateKernel& k, const RigidFeatures& rf, int a) {
  const double map = rf.has_map_sd ? rf.map_sd[a] : map_sd_var(k, rf.dem, a);
  return rf.gp.var[a] + k.base_var() + map + k.pose_gain * rf.grad2[a];
}
inline bool has_sd_terms(const KinGpVeParams& p) {
  for (const StateKernel& k : p.kernel)
    if (k.map_gain > 0 || k.footprint_gain > 0 || k.pose_gain > 0) return true;
  return false;
}

class RigidPredictor {
 public:
  // Without Kin-GP-VE parameters only DEM-Kin is computed (the trainer's
  // first pass, before the kernel is learnt).
  RigidPredictor(const Config& cfg, const std::optional<KinGpVeParams>& gp);

  void at(const ElevationGrid& grid, double x, double y, double yaw, RigidFeatures* out);

  bool has_gp() const { return gp_ != nullptr; }
  int heading_bins() const { return bins_; }
  double bin_width() const { return bin_w_; }
  // The heading bin nearest yaw, in [0, bins).
  int bin_of(double yaw) const;

 private:
  DemKin dem_;
  TerrainDescriptors terrain_;
  std::unique_ptr<KinGpVe> gp_;
  double res_, bin_w_;
  int bins_;
  int hc_ = 0, hb_ = 0;      // window half sizes
  int side_ = 0;             // the union of the 3 x 3 nodes' windows: side x side x (2 hb + 1)
  std::vector<double> val_;  // kNumAngles x union, DEM-Kin angles
  std::vector<uint8_t> ok_;  // union
  std::vector<double> y_;    // one window's samples
  std::vector<uint8_t> known_;
};

}  // namespace r2d
