#include "depth_renderer.hpp"

#include <algorithm>
#include <cmath>
#include <thread>

#include "core/camera_model.hpp"
#include "noise.hpp"

namespace r2d::sim {

DepthRenderer::DepthRenderer(const CameraConfig& cam, const SensorSpec& sensor, int threads)
    : cam_(cam), sensor_(sensor), threads_(std::max(1, threads)) {
  rays_.resize(static_cast<size_t>(cam.width) * cam.height);
  for (int v = 0; v < cam.height; ++v) {
    for (int u = 0; u < cam.width; ++u) {
      rays_[static_cast<size_t>(v) * cam.width + u] =
          optical_ray(u, v, cam.fx, cam.fy, cam.cx, cam.cy);
    }
  }
}

void DepthRenderer::update_surface(const HeightGrid& surface) {
  surface_ = &surface;
  const GridSpec& g = surface.spec();
  bnx_ = (g.nx + kBlock - 1) / kBlock;
  bny_ = (g.ny + kBlock - 1) / kBlock;
  blocks_.assign(static_cast<size_t>(bnx_) * bny_, -1e30f);
  slopes_.assign(blocks_.size(), 0.f);
  const float inv = static_cast<float>(1.0 / g.resolution);
  for (int bj = 0; bj < bny_; ++bj) {
    for (int bi = 0; bi < bnx_; ++bi) {
      // The bilinear patches inside a block reach one cell beyond it.
      const int i0 = std::max(0, bi * kBlock - 1), i1 = std::min(g.nx - 1, bi * kBlock + kBlock);
      const int j0 = std::max(0, bj * kBlock - 1), j1 = std::min(g.ny - 1, bj * kBlock + kBlock);
      float mx = -1e30f, sl = 0.f;
      for (int j = j0; j <= j1; ++j) {
        for (int i = i0; i <= i1; ++i) {
          const float h = surface.at(i, j);
          mx = std::max(mx, h);
          if (i < i1) sl = std::max(sl, std::fabs(surface.at(i + 1, j) - h));
          if (j < j1) sl = std::max(sl, std::fabs(surface.at(i, j + 1) - h));
        }
      }
      const size_t b = static_cast<size_t>(bj) * bnx_ + bi;
      blocks_[b] = mx;
      // |grad| <= sqrt(2) * max finite difference / resolution on a bilinear patch.
      slopes_[b] = 1.4143f * sl * inv;
    }
  }
  top_ = *std::max_element(blocks_.begin(), blocks_.end());
}

float DepthRenderer::march(const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                           float* cos_inc) const {
  const HeightGrid& h = *surface_;
  const GridSpec& g = h.spec();
  const double res = g.resolution, inv_res = 1.0 / res;
  const double dxy = std::hypot(d.x(), d.y());
  const double t_end = cam_.max_range * 1.05;
  const double block_size = kBlock * res;
  const double min_step = 5e-4;  // m along the ray: well below the sensor's noise
  // Nothing is above the highest block: start where the ray comes down to it.
  double t = cam_.min_range * 0.95;
  if (d.z() < -1e-12 && o.z() > top_) t = std::max(t, (top_ - o.z()) / d.z());
  const double ix = std::fabs(d.x()) > 1e-12 ? 1.0 / d.x() : 0.0;
  const double iy = std::fabs(d.y()) > 1e-12 ? 1.0 / d.y() : 0.0;
  const double wall_x = d.x() > 0 ? block_size : 0.0, wall_y = d.y() > 0 ? block_size : 0.0;
  for (int iter = 0; iter < 4000 && t < t_end; ++iter) {
    const Eigen::Vector3d p = o + t * d;
    const double fx = (p.x() - g.origin_x) * inv_res + 0.5,
                 fy = (p.y() - g.origin_y) * inv_res + 0.5;
    if (fx < 0 || fy < 0 || fx >= g.nx || fy >= g.ny) return 0.f;  // the world ends here
    const int bi = static_cast<int>(fx) / kBlock, bj = static_cast<int>(fy) / kBlock;
    // Distance along the ray to the block's side walls.
    double t_exit = 1e30;
    if (ix != 0.0) t_exit = (g.origin_x - 0.5 * res + bi * block_size + wall_x - p.x()) * ix;
    if (iy != 0.0)
      t_exit = std::min(t_exit, (g.origin_y - 0.5 * res + bj * block_size + wall_y - p.y()) * iy);
    t_exit = std::max(t_exit, 0.0) + 1e-6;
    const double top = block_max(bi, bj);
    if (p.z() > top) {
      // Above everything here: jump to the block's wall or down to its top.
      double step = t_exit;
      if (d.z() < -1e-12) step = std::min(step, (top - p.z()) / d.z());
      t += std::max(step, 1e-6);
      continue;
    }
    const double gap = p.z() - h.height(p.x(), p.y());
    // The surface cannot rise faster than the block's slope bound, so a step
    // of this length cannot pass through it.
    const double closing = -d.z() + block_slope(bi, bj) * dxy;
    const double safe = closing > 1e-12 ? 0.95 * gap / closing : t_exit;
    if (gap <= 0 || safe < min_step) {
      if (cos_inc)
        *cos_inc = static_cast<float>(std::fabs(h.normal(p.x(), p.y()).dot(d.normalized())));
      return static_cast<float>(t + std::max(safe, 0.0));
    }
    t += std::min(safe, t_exit);
  }
  return 0.f;
}

void DepthRenderer::render_true(const Eigen::Isometry3d& optical_to_world,
                                std::vector<float>* depth,
                                std::vector<float>* cos_incidence) const {
  const size_t n = rays_.size();
  depth->assign(n, 0.f);
  cos_incidence->assign(n, 0.f);
  const Eigen::Matrix3d R = optical_to_world.linear();
  const Eigen::Vector3d o = optical_to_world.translation();
  auto work = [&](int row0, int row1) {
    for (int v = row0; v < row1; ++v) {
      for (int u = 0; u < cam_.width; ++u) {
        const size_t k = static_cast<size_t>(v) * cam_.width + u;
        float c = 0;
        const float z = march(o, R * rays_[k], &c);
        if (z >= cam_.min_range && z <= cam_.max_range) {
          (*depth)[k] = z;
          (*cos_incidence)[k] = c;
        }
      }
    }
  };
  std::vector<std::thread> pool;
  const int rows = cam_.height;
  for (int k = 0; k < threads_; ++k) {
    // Interleaved bands balance near (cheap) and far (costly) rows.
    pool.emplace_back([&, k] {
      for (int r = k * 8; r < rows; r += threads_ * 8) work(r, std::min(rows, r + 8));
    });
  }
  for (auto& th : pool) th.join();
}

void DepthRenderer::render(const Eigen::Isometry3d& optical_to_world, uint64_t frame_seed,
                           std::vector<uint16_t>* counts) const {
  render_true(optical_to_world, &depth_, &cos_);
  const int w = cam_.width, hgt = cam_.height;
  counts->assign(depth_.size(), 0);
  for (int v = 0; v < hgt; ++v) {
    for (int u = 0; u < w; ++u) {
      const size_t k = static_cast<size_t>(v) * w + u;
      const double z = depth_[k];
      if (z <= 0) continue;
      // Every pixel draws from its own hash: the same frame seed gives the
      // same image whatever the thread count.
      Rng rng(frame_seed ^ (k * 0x9e3779b97f4a7c15ull));
      if (rng.chance(sensor_.dropout)) continue;
      // Grazing incidence: speckle is lost below ~15 degrees, fades to ~5.
      const double c = cos_[k];
      if (c < 0.08 || (c < 0.25 && rng.chance((0.25 - c) / 0.17))) continue;
      // Depth edges: the projector's shadow and mixed pixels.
      bool edge = false;
      for (const auto& [du, dv] :
           {std::pair{1, 0}, std::pair{-1, 0}, std::pair{0, 1}, std::pair{0, -1}}) {
        const int uu = u + du, vv = v + dv;
        if (uu < 0 || vv < 0 || uu >= w || vv >= hgt) continue;
        const double zn = depth_[static_cast<size_t>(vv) * w + uu];
        if (zn <= 0 || zn < z * 0.96) edge = true;  // a nearer neighbour occludes the pattern
      }
      if (edge && rng.chance(0.6)) continue;
      double zn = z + sensor_.depth_noise_k * z * z * rng.normal();
      if (sensor_.disparity_step > 0) {
        const double disp = sensor_.disparity_fb / zn;
        const double q = std::round(disp / sensor_.disparity_step) * sensor_.disparity_step;
        if (q <= 0) continue;
        zn = sensor_.disparity_fb / q;
      }
      if (zn < cam_.min_range || zn > cam_.max_range) continue;
      const double cnt = std::round(zn / cam_.metres_per_unit);
      (*counts)[k] = static_cast<uint16_t>(std::clamp(cnt, 1.0, 65535.0));
    }
  }
}

}  // namespace r2d::sim
