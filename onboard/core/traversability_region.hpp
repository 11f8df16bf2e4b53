// The traversability of a square region ahead of the rover, in fixed memory:
// DEM-Kin on every heading layer, Kin-GP-VE on the published headings, and
// R2D-TTE (when a model is loaded) at the published nodes - every
// publish_stride-th cell, every publish_heading_stride-th heading.
//
// A refresh is incremental. The region keeps its own copy of the map cells
// it rests on and takes a cell from the grid only when it changed (its
// height by more than traversability.height_tolerance, or it became known
// or unknown); from the cells taken it recomputes only what depends on
// them: the DEM-Kin poses a wheel of which stands on one, the Kin-GP-VE
// nodes whose window holds such a pose (or lost a sample as the region
// moved), the curvature and R2D-TTE of the published nodes beside those.
// Every layer is stored by global cell (a circular buffer), so what stays
// in view as the region moves with the rover keeps its values. The result
// is, bit for bit, that of a refresh from scratch on the region's copy of
// the map (tests), and that copy is within height_tolerance of the grid.
// Buffers are sized at construction; refresh() and lookup() allocate nothing.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <vector>

#include "core/appearance/appearance_descriptors.hpp"
#include "core/config.hpp"
#include "core/experience/appearance_memory.hpp"
#include "core/experience/experience_memory.hpp"
#include "core/kinematics/dem_kin.hpp"
#include "core/kinematics/kin_gp_ve.hpp"
#include "core/kinematics/terrain_descriptors.hpp"
#include "core/mapping/elevation_grid.hpp"
#include "core/r2d_tte.hpp"
#include "core/region_map_copy.hpp"

namespace r2d {

enum NodeStatus : uint8_t { kNodeOk = 0, kNodeUnknown = 1, kNodeStale = 2, kNodeRigidOnly = 3 };

struct NodeEstimate {
  std::array<float, kNumAngles> rigid{}, rigid_sd{}, deform{}, deform_sd{};
  float p_deform = 0;
  uint8_t status = kNodeUnknown;  // NodeStatus
  // 1: the estimate had colour under the node (its appearance descriptors
  // from the map's colour, taken by an appearance model's inputs or the
  // appearance experience); 0: it rests on geometry alone.
  uint8_t color = 0;
};

// What DEM-Kin places at a pose besides the four angles: the rest of the
// configuration a tip-over margin needs, and the belly's clearance.
struct PoseGeometry {
  double rocker = 0;     // rad, the left rocker relative to the body
  double clearance = 0;  // m, lowest gap between the belly and the terrain under it
};

struct RegionStats {
  long long r2d_evaluated = 0, r2d_reused = 0, gp_full = 0, gp_partial = 0, gp_none = 0;
  long long gp_solves = 0;      // partial Kin-GP-VE windows solved for
  long long cells_taken = 0;    // map cells taken from the grid (changed or new to the region)
  long long dem_kin = 0;        // DEM-Kin poses computed
  long long r2d_estimated = 0;  // published nodes re-estimated (the others kept as they were)
  bool full = false;            // recomputed from scratch
  // Milliseconds per stage of the last refresh (each stage timed once).
  float ms_take = 0, ms_dem_kin = 0, ms_kin_gp_ve = 0, ms_r2d = 0;
  float ms_appearance = 0;  // of ms_r2d: the appearance descriptors (appearance models)
  // The rigid layers (taking cells, DEM-Kin, Kin-GP-VE) and the published
  // nodes (curvature, R2D-TTE, experience), as status reports them.
  float rigid_ms() const { return ms_take + ms_dem_kin + ms_kin_gp_ve; }
  float r2d_ms() const { return ms_r2d; }
  long long conditioned = 0;             // R2D-TTE nodes the rover's experience moved
  long long conditioned_appearance = 0;  // of them, by the appearance experience
  long long r2d_nodes = 0;               // published nodes with an R2D-TTE estimate
  // Of the R2D-TTE nodes, the share experience conditioned.
  float conditioned_share() const {
    const long long n = r2d_nodes;
    return n > 0 ? static_cast<float>(static_cast<double>(conditioned) / static_cast<double>(n))
                 : 0.f;
  }
};

class TraversabilityRegion {
 public:
  // model may be null: rigid predictions only.
  TraversabilityRegion(const Config& cfg, const KinGpVeParams& gp, const R2dModel* model);

  // Places the region ahead of the pose (x, y, yaw) and recomputes it from
  // the grid. stale: the pose it rests on is older than allowed.
  // abort (optional): checked between layers; returns false if it stopped
  // early (the region is then not valid until the next full refresh).
  // experience (optional): the rover's own, conditioning every R2D-TTE node
  // with sites near it. color (optional): the colour laid out as grid, for a
  // model that takes the appearance descriptors (without it, such a model's
  // nodes are rigid only). appearance (optional, with color): the rover's
  // experience by the ground's look, conditioning the R2D-TTE nodes the
  // positional experience does not reach.
  bool refresh(const ElevationGrid& grid, double x, double y, double yaw, int64_t utime, bool stale,
               const std::atomic<bool>* abort = nullptr, ExperienceMemory* experience = nullptr,
               const ColorGrid* color = nullptr, const AppearanceMemory* appearance = nullptr);

  // The next refresh recomputes everything (as after construction).
  void invalidate() { full_next_ = true; }
  // Another model (null: rigid only) with its Kin-GP-VE parameters; the
  // next refresh recomputes everything.
  void set_model(const KinGpVeParams& gp, const R2dModel* model);
  // The map as the region last took it (for tests: a refresh from scratch
  // on it gives this region's values).
  const ElevationGrid& map_copy() const { return map_.map(); }

  bool valid() const { return refreshed_; }
  int64_t utime() const { return utime_; }
  // The published lattice: rows x cols cells of size stride * resolution
  // from (origin_x, origin_y) (the first published cell's corner), at
  // headings h * stride_h * 2 pi / bins.
  int pub_rows() const { return pub_n_; }
  int pub_cols() const { return pub_n_; }
  int pub_headings() const { return pub_b_; }
  double pub_origin_x() const;
  double pub_origin_y() const;
  double pub_resolution() const { return res_ * stride_; }
  // The estimate at published node (h, r, c), region-relative.
  const NodeEstimate& at(int h, int r, int c) const;
  // The estimate at the published node nearest (x, y, yaw); false (and an
  // unknown estimate) outside the region.
  bool lookup(double x, double y, double yaw, NodeEstimate* out) const;
  // The estimate at (x, y, yaw) itself: trilinear between the eight
  // published nodes around it (the 2 x 2 cells either side in x and y, the
  // two headings either side of yaw), what a planner's pose needs where the
  // lattice is coarser than its steps. Means and P(deform) are weighted;
  // the variance is the weighted nodes' own plus their spread about the
  // mean (a mixture's); an unknown node drops out and the others' weights are
  // renormalised; the status is the worst of the nodes that count and the
  // colour flag is set if any of them had colour. The footprint is
  // lookup()'s: false (unknown) where the nearest node is unknown or the
  // pose is outside the region; between the outermost nodes and the
  // region's edge the estimate is that of the edge. geom, if given, gets
  // DEM-Kin's rocker weighted alike and the smallest belly clearance of the
  // nodes that count (the conservative one).
  bool interpolate(double x, double y, double yaw, NodeEstimate* out,
                   PoseGeometry* geom = nullptr) const;
  // DEM-Kin's rocker and the belly's clearance at published node (h, r, c)
  // (+inf where no cell under the belly is known); meaningful where the
  // node is known.
  PoseGeometry node_geometry(int h, int r, int c) const;

  bool has_model() const { return tte_ != nullptr; }
  // The last refresh computed the appearance descriptors from colour for
  // the model's inputs or the appearance experience (NodeEstimate::color
  // says where they had colour).
  bool color_used() const { return color_used_; }
  const RegionStats& last_stats() const { return stats_; }
  size_t bytes() const;

 private:
  // Storage of the full-resolution lattice at region-relative (b, r, c):
  // by global cell, circular.
  size_t local(int b, int r, int c) const {
    const int rr = r + row0_ - (r + row0_ >= n_ ? n_ : 0);
    const int cc = c + col0_ - (c + col0_ >= n_ ? n_ : 0);
    return (static_cast<size_t>(b) * n_ + rr) * n_ + cc;
  }
  // Storage slot of a published node by its global cell (circular).
  size_t slot(int hb, int64_t gx, int64_t gy) const;
  // What a DEM-Kin pose needs this refresh: nothing, to be placed again
  // because a cell it reads was taken (what depends on it follows only if
  // it changed), or everything (new to the region).
  enum PoseDirty : uint8_t { kPoseClean = 0, kPoseReread = 1, kPoseNew = 2 };
  // Whether a published node holds R2D-TTE inputs it was evaluated on (a
  // later refresh may reuse that evaluation).
  enum Features : uint8_t { kNoFeatures = 0, kFeaturesHeld = 1 };

  // The layers, in refresh order; false if stop() said abort.
  template <typename Stop>
  bool run_dem_kin(bool full, const Stop& stop);
  template <typename Stop>
  bool run_published(bool full, bool moved, bool stale, const Stop& stop);
  void place(double x, double y, double yaw);
  void mark_dem_kin(bool full);
  void mark_and_run_kin_gp_ve(bool full, bool moved, int64_t old_gx0, int64_t old_gy0);
  void mark_published(bool full);
  void mark_appearance();
  void estimate_node(int b, int r, int c, size_t s);
  void finish_nodes(bool stale);
  void condition_on_experience();
  void set_model_inputs(const R2dModel* model);

  const Config& cfg_;
  double res_;
  int n_, bins_, stride_, stride_h_, pub_n_, pub_b_;
  DemKin kin_;
  std::vector<DemKinPlan> plans_;  // per heading bin
  // Per heading bin: every cell offset any wheel reads (the union of plans_).
  std::vector<std::vector<std::pair<int, int>>> reads_;
  TerrainDescriptors descriptors_;
  std::unique_ptr<KinGpVe> gp_;
  KinGpVeParams gp_params_;
  std::unique_ptr<R2dTte> tte_;
  int reach_ = 0;  // cells a pose reads around its own (wheels; descriptors)
  // The map cells the region rests on, as it last took them from the grid.
  RegionMapCopy map_;
  // Full-resolution region lattice, by global cell: what each column of
  // storage holds (per cell, all headings), the DEM-Kin angles and validity,
  // Kin-GP-VE's mean, variance and support.
  std::vector<int64_t> cell_gx_, cell_gy_;
  std::array<std::vector<float>, kNumAngles> dem_, mean_, var_;
  // The kernel's σ model at each DEM-Kin pose: the variance the map under
  // its wheels adds (rad^2; rigid_var), kept only when the kernel has one.
  std::array<std::vector<float>, kNumAngles> dem_sd_;
  bool sd_terms_ = false;
  std::vector<uint8_t> dem_ok_, support_;
  // DEM-Kin's rocker at each pose (the four angles' chain leaves it out):
  // the tip-over margin of an answer needs the whole configuration.
  std::vector<float> dem_rocker_;
  // ... and, at published poses, the belly's clearance (a verdict checks
  // it): a cell taken under a published pose's belly re-places that pose.
  std::vector<float> dem_clearance_;
  // Region-relative work lists of a refresh: DEM-Kin poses to compute
  // (bins x n x n), Kin-GP-VE nodes to compute (published headings, n x n),
  // and a scratch plane with a margin of the window's half-size.
  std::vector<uint8_t> dk_dirty_, gp_dirty_, plane_, plane2_;  // dk_dirty_: PoseDirty
  int plane_side_ = 0, plane_pad_ = 0;
  int row0_ = 0, col0_ = 0;  // storage row/column of the region's first cell
  bool full_next_ = true;
  std::vector<uint8_t> kind_;  // per published node: kNodeUnknown/kNodeRigidOnly/kNodeOk
  std::vector<uint8_t> cond_;  // per published node: experience moved it last refresh
  // Published nodes, stored by global cell: what each was computed for and from.
  std::vector<NodeEstimate> est_;
  std::vector<int64_t> key_gx_, key_gy_;
  // The inputs each node was evaluated on, feat_stride_ per node (the most
  // inputs a model the configuration allows takes).
  std::vector<double> feat_;
  int feat_stride_ = 0;
  // R2D-TTE's correction to the rigid mean, kept so that a reused node
  // still follows a fresh Kin-GP-VE.
  std::vector<std::array<float, kNumAngles>> corr_;
  // ... and its offline sigma and P(deform), before any experience.
  std::vector<std::array<float, kNumAngles>> off_sd_;
  std::vector<float> off_p_;
  ExperienceMemory* experience_ = nullptr;  // during a refresh
  const AppearanceMemory* appearance_exp_ = nullptr;
  std::vector<uint8_t> feat_ok_;  // Features
  // Terrain descriptors per published cell (extended models only).
  std::vector<std::array<double, kTerrainDescriptors>> terrain_;
  std::vector<uint8_t> terrain_ok_, terrain_dirty_;
  // Appearance descriptors per published node (appearance models only; sized
  // when the configuration's model.inputs is appearance), recomputed every
  // refresh from the colour grid (the map's reference colour moves with
  // every frame), a node re-estimated where they changed.
  AppearanceDescriptors appearance_;
  bool appearance_sized_ = false;
  const ColorGrid* color_ = nullptr;  // during a refresh
  bool color_used_ = false;           // by the last refresh
  std::vector<std::array<double, kAppearanceDescriptors>> app_;
  std::vector<uint8_t> app_ok_, app_dirty_;
  std::array<float, kR2dMaxInputs> reuse_tol_{};  // per input, in its own units
  int inputs_ = 0;                                // the model's input count
  int64_t gx0_ = 0, gy0_ = 0;                     // the region's first cell
  int64_t utime_ = 0;
  bool refreshed_ = false;
  RegionStats stats_;
  NodeEstimate unknown_;
};

}  // namespace r2d
