// A depth frame's small height and tilt offset against the map it overlaps.
//
// The localisation's attitude error (about 1 degree, correlated over
// seconds) tilts a whole frame: at 1.5 m it lifts or lowers the ground by
// 2.6 cm, and the map averages a few such tilts per cell. Before a frame is
// fused, its offset is estimated against the cells that many earlier frames
// already agree on: a few Gauss-Newton steps on (dz, tilt about world x,
// tilt about world y) of the camera, over a subsample of the frame's points,
// with the pose's own standard deviations as the prior, Huber-weighted and
// gated so that rocks that moved or mixed pixels at edges do not pull it.
// The map is itself built from such frames, so matching it in full locks
// every frame to the map's own slow errors, and any bias in it (ground seen
// at grazing angles ahead sits a little high) is fed back into each frame:
// measured on simulated logs, the map then climbs by 1-5 cm over a few
// minutes. Tilt, which ground seen at many ranges pins, is applied in full;
// height, which only the map's own (drifting) level pins, in part (gains).
// The offset is applied only when the overlap constrains every direction
// and stays within the pose's error bounds; otherwise the frame is fused as
// it came. Allocation-free and deterministic: a pure function of the frame,
// its pose and the grid.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>

#include "core/config.hpp"
#include "elevation_grid.hpp"

namespace r2d {

enum class AlignVerdict : uint8_t {
  kAligned,        // offset estimated and applied
  kTooFewPoints,   // the frame overlaps too few well-observed cells
  kUnconstrained,  // the overlap leaves some direction to the prior (e.g. a narrow strip)
  kOutOfBounds,    // the estimate lies beyond what the pose's error makes plausible
  kPoseExact,      // the pose states no error: nothing to estimate
};
constexpr int kAlignVerdicts = 5;
const char* align_verdict_name(AlignVerdict v);

struct FrameAlignment {
  AlignVerdict verdict = AlignVerdict::kTooFewPoints;
  // The camera's correction: raise it by dz (m), then rotate it about world
  // x by tilt_x and about world y by tilt_y (rad), about its own centre.
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();       // (dz, tilt_x, tilt_y), applied
  Eigen::Vector3d against_map = Eigen::Vector3d::Zero();  // the same, to match the map in full
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();   // posterior of the offset
  int points = 0;                                         // inliers at the last step
  double rms_before = 0, rms_after = 0;                   // m, inlier residuals
};

// What the mapper hands the aligner: the decoded frame and its ray table.
struct FramePixels {
  const uint16_t* counts;
  const float* ray_x;  // optical frame, z = 1
  const float* ray_y;
  int width, height;
  float metres_per_unit;
  float min_range, max_range;
};

class FrameAligner {
 public:
  FrameAligner(const RegistrationConfig& p, double depth_noise_k, float min_std)
      : p_(p), k_(depth_noise_k), min_var_(min_std * min_std) {}

  // `camera`: optical frame to world from the frame's pose; `z_std` and
  // `tilt_std`: that pose's standard deviations.
  FrameAlignment estimate(const FramePixels& px, const Eigen::Isometry3d& camera,
                          const ElevationGrid& grid, double z_std, double tilt_std) const;
  // The camera corrected by an offset.
  static Eigen::Isometry3d apply(const Eigen::Isometry3d& camera, const Eigen::Vector3d& offset);

 private:
  RegistrationConfig p_;
  double k_;
  float min_var_;
};

}  // namespace r2d
