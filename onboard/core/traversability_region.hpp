// The traversability of a square region ahead of the rover, in fixed memory:
// DEM-Kin on every heading layer, Kin-GP-VE on the published headings, and
// R2D-TTE (when a model is loaded) at the published nodes - every
// publish_stride-th cell, every publish_heading_stride-th heading. R2D-TTE is
// re-evaluated only at nodes whose inputs changed since they were last
// evaluated: published nodes are stored by global cell (a circular buffer),
// so the part of the region that stays in view keeps its results as the
// region moves with the rover. Buffers are sized at construction; refresh()
// and lookup() allocate nothing.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <vector>

#include "core/config.hpp"
#include "core/experience/experience_memory.hpp"
#include "core/kinematics/dem_kin.hpp"
#include "core/kinematics/kin_gp_ve.hpp"
#include "core/kinematics/terrain_descriptors.hpp"
#include "core/mapping/elevation_grid.hpp"
#include "core/perf_counter.hpp"
#include "core/r2d_tte.hpp"

namespace r2d {

enum NodeStatus : uint8_t { kNodeOk = 0, kNodeUnknown = 1, kNodeStale = 2, kNodeRigidOnly = 3 };

struct NodeEstimate {
  std::array<float, kNumAngles> rigid{}, rigid_sd{}, deform{}, deform_sd{};
  float p_deform = 0;
  uint8_t status = kNodeUnknown;  // NodeStatus
};

struct RegionStats {
  long long r2d_evaluated = 0, r2d_reused = 0, gp_full = 0, gp_partial = 0, gp_none = 0;
  long long conditioned = 0;  // R2D-TTE nodes the rover's experience moved
  // Of the R2D-TTE nodes, the share experience conditioned.
  float conditioned_share() const {
    const long long n = r2d_evaluated + r2d_reused;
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
  // with sites near it.
  bool refresh(const ElevationGrid& grid, double x, double y, double yaw, int64_t utime, bool stale,
               const std::atomic<bool>* abort = nullptr, ExperienceMemory* experience = nullptr);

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

  bool has_model() const { return tte_ != nullptr; }
  const RegionStats& last_stats() const { return stats_; }
  const PerfCounter& rigid_perf() const { return rigid_perf_; }
  const PerfCounter& r2d_perf() const { return r2d_perf_; }
  size_t bytes() const;

 private:
  size_t local(int b, int r, int c) const { return (static_cast<size_t>(b) * n_ + r) * n_ + c; }
  // Storage slot of a published node by its global cell (circular).
  size_t slot(int hb, int64_t gx, int64_t gy) const;
  void estimate_node(int b, int r, int c, size_t s, bool stale);
  void condition_on_experience();

  const Config& cfg_;
  double res_;
  int n_, bins_, stride_, stride_h_, pub_n_, pub_b_;
  DemKin kin_;
  TerrainDescriptors descriptors_;
  KinGpVe gp_;
  KinGpVeParams gp_params_;
  std::unique_ptr<R2dTte> tte_;
  // Full-resolution region lattice (region-relative, row-major per layer).
  std::vector<DemKinResult> layer_;
  std::array<std::vector<float>, kNumAngles> dem_, mean_, var_;
  std::vector<uint8_t> dem_ok_, support_;
  // Published nodes, stored by global cell: what each was computed for and from.
  std::vector<NodeEstimate> est_;
  std::vector<int64_t> key_gx_, key_gy_;
  std::vector<std::array<float, kR2dMaxOnboardInputs>> feat_;
  // R2D-TTE's correction to the rigid mean, kept so that a reused node
  // still follows a fresh Kin-GP-VE.
  std::vector<std::array<float, kNumAngles>> corr_;
  // ... and its offline sigma and P(deform), before any experience.
  std::vector<std::array<float, kNumAngles>> off_sd_;
  std::vector<float> off_p_;
  ExperienceMemory* experience_ = nullptr;  // during a refresh
  std::vector<uint8_t> feat_ok_;
  // Terrain descriptors per published cell (extended models only).
  std::vector<std::array<double, kTerrainDescriptors>> terrain_;
  std::vector<uint8_t> terrain_ok_;
  std::array<float, kR2dMaxOnboardInputs> reuse_tol_{};  // per input, in its own units
  int inputs_ = 0;                                       // the model's input count
  int64_t gx0_ = 0, gy0_ = 0;                            // the region's first cell
  int64_t utime_ = 0;
  bool refreshed_ = false;
  RegionStats stats_;
  PerfCounter rigid_perf_, r2d_perf_;
  NodeEstimate unknown_;
};

}  // namespace r2d
