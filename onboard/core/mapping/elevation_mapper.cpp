#include "elevation_mapper.hpp"

#include <chrono>
#include <cmath>

#include "core/camera_model.hpp"

namespace r2d {

ElevationMapper::ElevationMapper(const Config& cfg, const MapperParams& p)
    : cfg_(cfg),
      p_(p),
      optical_to_body_(optical_to_body(cfg.camera)),
      poses_(p.pose_capacity),
      decoder_(cfg.onboard.max_depth_width, cfg.onboard.max_depth_height),
      grid_(cfg.map.resolution, cfg.map.size_cells) {
  const size_t max_px =
      static_cast<size_t>(cfg.onboard.max_depth_width) * cfg.onboard.max_depth_height;
  ray_x_.resize(max_px);
  ray_y_.resize(max_px);
  const size_t cells = static_cast<size_t>(cfg.map.size_cells) * cfg.map.size_cells;
  bins_.assign(cells, Bin{});
  touched_.resize(cells);
}

size_t ElevationMapper::bytes() const {
  const size_t cells = static_cast<size_t>(grid_.size()) * grid_.size();
  return ElevationGrid::bytes_for(grid_.size()) + cells * (sizeof(Bin) + sizeof(uint32_t)) +
         (ray_x_.capacity() + ray_y_.capacity()) * sizeof(float) + decoder_.bytes() +
         p_.pose_capacity * sizeof(PoseSample);
}

void ElevationMapper::build_rays(const DepthFrameView& f) {
  for (int v = 0; v < f.height; ++v) {
    for (int u = 0; u < f.width; ++u) {
      const size_t k = static_cast<size_t>(v) * f.width + u;
      ray_x_[k] = static_cast<float>((u - f.cx) / f.fx);
      ray_y_[k] = static_cast<float>((v - f.cy) / f.fy);
    }
  }
  ray_w_ = f.width;
  ray_h_ = f.height;
  ray_fx_ = f.fx;
  ray_fy_ = f.fy;
  ray_cx_ = f.cx;
  ray_cy_ = f.cy;
}

bool ElevationMapper::world_points(const DepthFrameView& f, int stride, std::vector<float>* xyz,
                                   Eigen::Vector3d* camera) {
  RigidPose pose;
  const int64_t max_gap = static_cast<int64_t>(cfg_.map.pose_max_gap * 1e6);
  if (!poses_.interpolate(f.utime, max_gap, &pose) || !decoder_.decode(f)) return false;
  Eigen::Isometry3d body = Eigen::Isometry3d::Identity();
  body.linear() = pose.orientation.toRotationMatrix();
  body.translation() = pose.position;
  const Eigen::Isometry3d cam = body * optical_to_body_;
  *camera = cam.translation();
  xyz->clear();
  for (int v = 0; v < f.height; v += stride) {
    for (int u = 0; u < f.width; u += stride) {
      const double d = decoder_.counts()[static_cast<size_t>(v) * f.width + u] * f.metres_per_unit;
      if (!(d >= cfg_.camera.min_range && d <= cfg_.camera.max_range)) continue;
      const Eigen::Vector3d p = cam * (d * optical_ray(u, v, f.fx, f.fy, f.cx, f.cy));
      xyz->insert(xyz->end(), {static_cast<float>(p.x()), static_cast<float>(p.y()),
                               static_cast<float>(p.z())});
    }
  }
  return true;
}

FrameResult ElevationMapper::add_frame(const DepthFrameView& f, FrameStats* stats) {
  const auto t0 = std::chrono::steady_clock::now();
  RigidPose pose;
  const int64_t max_gap = static_cast<int64_t>(cfg_.map.pose_max_gap * 1e6);
  if (!poses_.interpolate(f.utime, max_gap, &pose)) return FrameResult::kNoPose;
  if (!decoder_.decode(f)) return FrameResult::kBadImage;
  if (f.width != ray_w_ || f.height != ray_h_ || f.fx != ray_fx_ || f.fy != ray_fy_ ||
      f.cx != ray_cx_ || f.cy != ray_cy_) {
    build_rays(f);
  }
  grid_.recenter(pose.position.x(), pose.position.y());

  Eigen::Isometry3d body = Eigen::Isometry3d::Identity();
  body.linear() = pose.orientation.toRotationMatrix();
  body.translation() = pose.position;
  const Eigen::Isometry3d cam = body * optical_to_body_;
  const Eigen::Matrix3f R = cam.linear().cast<float>();
  const Eigen::Vector3f o = cam.translation().cast<float>();
  const float mpu = static_cast<float>(f.metres_per_unit);
  const float zmin = static_cast<float>(cfg_.camera.min_range),
              zmax = static_cast<float>(cfg_.camera.max_range);
  const float k = static_cast<float>(cfg_.map.depth_noise_k);
  const float inv_res = static_cast<float>(1.0 / grid_.resolution());
  const int64_t ox = grid_.origin_gx(), oy = grid_.origin_gy();
  const int n = grid_.size();
  const uint16_t* counts = decoder_.counts();
  int pixels = 0;

  // Pass 1: bin points per cell. Coordinates are taken relative to the
  // window's corner, so a cell's storage index needs no modulo per pixel.
  n_touched_ = 0;
  const size_t npx = static_cast<size_t>(f.width) * f.height;
  const float corner_x = static_cast<float>(static_cast<double>(ox) * grid_.resolution());
  const float corner_y = static_cast<float>(static_cast<double>(oy) * grid_.resolution());
  const int wx =
      static_cast<int>(grid_.index(ox, oy) % static_cast<size_t>(n));  // storage column of ox
  const int wy = static_cast<int>(grid_.index(ox, oy) / static_cast<size_t>(n));
  const float fn = static_cast<float>(n);
  for (size_t i = 0; i < npx; ++i) {
    const uint16_t c = counts[i];
    if (c == 0) continue;
    const float d = c * mpu;
    if (!(d >= zmin && d <= zmax)) continue;
    const float rx = ray_x_[i], ry = ray_y_[i];
    const float wz = R(2, 0) * rx + R(2, 1) * ry + R(2, 2);  // vertical part of the ray
    const float lx = (o.x() - corner_x + d * (R(0, 0) * rx + R(0, 1) * ry + R(0, 2))) * inv_res;
    const float ly = (o.y() - corner_y + d * (R(1, 0) * rx + R(1, 1) * ry + R(1, 2))) * inv_res;
    if (!(lx >= 0.f && ly >= 0.f && lx < fn && ly < fn)) continue;
    int col = static_cast<int>(lx) + wx, row = static_cast<int>(ly) + wy;
    if (col >= n) col -= n;
    if (row >= n) row -= n;
    const size_t cell =
        static_cast<size_t>(row) * static_cast<size_t>(n) + static_cast<size_t>(col);
    Bin& b = bins_[cell];
    if (b.n == 0) touched_[n_touched_++] = static_cast<uint32_t>(cell);
    const float sd = k * d * d * wz;  // depth noise seen vertically
    b.sum_z += o.z() + d * wz;
    b.sum_var += sd * sd;
    ++b.n;
    ++pixels;
  }

  // Pass 2: one measurement per cell. Points of one frame share its pose
  // error, so that part of the variance does not shrink with their number.
  const double att = pose.attitude_std.head<2>().norm();
  const float pose_var_z = static_cast<float>(pose.position_std.z() * pose.position_std.z());
  int gated = 0;
  const float min_var = p_.min_std * p_.min_std;
  for (size_t t = 0; t < n_touched_; ++t) {
    const size_t cell = touched_[t];
    Bin& b = bins_[cell];
    const float m = static_cast<float>(b.n);
    const float z = b.sum_z / m;
    // Horizontal range from the camera to this cell's points, for the
    // attitude error's lever arm.
    const int64_t gx = ox + (static_cast<int64_t>(cell % static_cast<size_t>(n)) - wx + n) % n;
    const int64_t gy = oy + (static_cast<int64_t>(cell / static_cast<size_t>(n)) - wy + n) % n;
    const double cx = (static_cast<double>(gx) + 0.5) * grid_.resolution() - o.x();
    const double cy = (static_cast<double>(gy) + 0.5) * grid_.resolution() - o.y();
    const float lever_var = static_cast<float>((cx * cx + cy * cy) * att * att);
    const float v = b.sum_var / (m * m) + pose_var_z + lever_var;
    if (!grid_.fuse(cell, z, v, f.utime, p_.gate, p_.reset_after, min_var)) ++gated;
    b = Bin{};
  }
  if (stats) {
    stats->pixels = pixels;
    stats->cells = static_cast<int>(n_touched_);
    stats->gated = gated;
    stats->ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
  return FrameResult::kFused;
}

}  // namespace r2d
