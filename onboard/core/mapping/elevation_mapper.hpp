// Depth frames to the elevation grid in one pass: pose interpolated to the
// frame's time, a per-pixel ray table (rebuilt only when the intrinsics
// change), world points binned per cell, then one gated Kalman update per
// touched cell. Every buffer is sized at construction; a frame allocates
// nothing.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <memory>
#include <vector>

#include "color_grid.hpp"
#include "color_image.hpp"
#include "core/config.hpp"
#include "core/inputs.hpp"
#include "depth_image.hpp"
#include "elevation_grid.hpp"
#include "frame_aligner.hpp"
#include "pose_buffer.hpp"

namespace r2d {

struct MapperParams {
  float gate = 3.0f;           // Mahalanobis gate of a cell update
  int reset_after = 3;         // disagreeing frames before a cell is re-initialised
  float min_std = 0.003f;      // m, floor of a cell's standard deviation
  size_t pose_capacity = 512;  // poses kept for interpolation (~10 s at 50 Hz)
};

enum class FrameResult { kFused, kNoPose, kBadImage };
// A colour frame: fused, or why not. kNoDepth: the depth frame of its utime
// is not the last one fused (skipped, refused, not yet here, or superseded);
// kNotRegistered: its size or intrinsics are not that frame's.
enum class ColorResult { kFused, kNoDepth, kNotRegistered, kBadImage };

struct FrameStats {
  int pixels = 0;  // with a return in range
  int cells = 0;   // touched
  int gated = 0;   // cell updates refused by the gate
  double ms = 0;   // processing time
  bool registration_tried = false;
  FrameAlignment alignment;  // when tried
};

// Frames registered to the map since start-up.
struct RegistrationCounters {
  int64_t tried = 0;
  int64_t by_verdict[kAlignVerdicts] = {};
  FrameAlignment last;          // the latest frame tried, whatever its verdict
  int64_t last_utime = 0;       // that frame's
  FrameAlignment last_aligned;  // the latest frame whose offset was applied
};

struct ColorFrameStats {
  int pixels = 0;            // coloured pixels fused (on a cell, not too dark to have a colour)
  int cells = 0;             // cells they fell in
  float mean_intensity = 0;  // the frame's, the normalised intensity's reference
};

class ElevationMapper {
 public:
  // With colour when the configuration names a colour channel: the colour
  // layer and its decoder are sized here, else there are none.
  ElevationMapper(const Config& cfg, const MapperParams& p = MapperParams{});

  void add_pose(const PoseSample& p) { poses_.push(p); }
  void clear_poses() { poses_.clear(); }  // the pose clock stepped back
  FrameResult add_frame(const DepthFrameView& f, FrameStats* stats = nullptr);

  // The colour frame registered to the last fused depth frame: its pixels
  // go to the cells that frame's pixels went to.
  ColorResult add_color(const ColorFrameView& f, ColorFrameStats* stats = nullptr);

  const ElevationGrid& grid() const { return grid_; }
  // The colour layer beside the grid (null without colour); has_color:
  // some colour frame was fused since start-up.
  const ColorGrid* color() const { return color_.get(); }
  bool has_color() const { return colors_fused_ > 0; }
  int64_t colors_fused() const { return colors_fused_; }  // colour frames fused since start-up
  // utime of the last depth frame fused (0: none).
  int64_t last_fused_utime() const { return last_.utime; }
  const RegistrationCounters& registration() const { return reg_; }
  // Freezes the cell under (x, y) if it is in the window (see
  // ElevationGrid::freeze): for the trainer, never on the rover.
  void freeze_at(double x, double y) {
    const int64_t gx = grid_.gx_of(x), gy = grid_.gy_of(y);
    if (grid_.inside(gx, gy)) grid_.freeze(grid_.index(gx, gy));
  }

  // World points of a frame (every `stride`-th pixel in both directions),
  // with the camera's position: for ground-station exports, which allocate;
  // the onboard path never calls this. False if the frame has no pose or
  // does not decode.
  bool world_points(const DepthFrameView& f, int stride, std::vector<float>* xyz,
                    Eigen::Vector3d* camera);
  // Bytes allocated at start-up: grid + scratch + decoder + ray table + poses.
  size_t bytes() const;
  const char* last_error() const { return decoder_.error(); }

 private:
  void build_rays(const DepthFrameView& f);

  Config cfg_;
  MapperParams p_;
  Eigen::Isometry3d optical_to_body_;
  PoseBuffer poses_;
  FrameAligner aligner_;
  RegistrationCounters reg_;
  DepthImageDecoder decoder_;
  ElevationGrid grid_;
  // Ray table (optical frame, z = 1) for the current intrinsics.
  std::vector<float> ray_x_, ray_y_;
  int ray_w_ = 0, ray_h_ = 0;
  double ray_fx_ = 0, ray_fy_ = 0, ray_cx_ = 0, ray_cy_ = 0;
  // Per-frame binning, indexed by grid storage index; one struct per cell
  // so that a point touches one cache line.
  struct Bin {
    float sum_z = 0;
    uint32_t n = 0;
  };
  std::vector<Bin> bins_;
  size_t n_touched_ = 0;
  // Per pixel of the current frame: its cell and height.
  std::vector<uint32_t> point_cell_;
  std::vector<float> point_z_;
  // The last fused depth frame (its payload not kept): what a colour frame
  // must be registered to; and per cell, the number of the last frame whose
  // height measurement it took (colour goes only with heights the map kept,
  // not with a measurement it gated out as another surface).
  DepthFrameView last_{};
  std::vector<uint32_t> taken_in_;
  uint32_t frame_no_ = 0;
  std::unique_ptr<ColorGrid> color_;
  std::unique_ptr<ColorImageDecoder> color_decoder_;
  // Per cell (and a spare, as bins_), one colour frame's pixel sums: count,
  // chromaticity r, g and r^2 + g^2, brightness s = R + G + B and s^2.
  struct PixelSums {
    double n = 0, r = 0, g = 0, rg2 = 0, s = 0, s2 = 0;
  };
  std::vector<PixelSums> color_bins_;
  std::vector<uint32_t> color_touched_;  // the cells a colour frame's pixels went to
  std::array<double, 766> inv_sum_{};    // 1 / s for every s = R + G + B (0 for 0)
  // Darker than this sum, a pixel's chromaticity is sensor noise: it
  // carries no colour.
  static constexpr int kColorMinSum = 12;
  int64_t colors_fused_ = 0;
};

}  // namespace r2d
