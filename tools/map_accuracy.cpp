#include "map_accuracy.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <r2d/pose_t.hpp>
#include <r2d/sim_truth_t.hpp>
#include <stdexcept>

#include "core/camera_model.hpp"
#include "io/log_reader.hpp"
#include "io/onboard_process.hpp"
#include "sim/terrain.hpp"
#include "sim/terrain_io.hpp"

namespace r2d {

namespace {

struct Acc {
  double s2 = 0, sum = 0, var = 0;
  long long n = 0, seen = 0, all = 0, in1 = 0, in2 = 0;
  // This snapshot's, for the error left once its mean is removed.
  double snap_sum = 0, snap_s2 = 0, shape_s2 = 0;
  long long snap_n = 0;
  void close_snapshot() {
    if (snap_n > 0) shape_s2 += snap_s2 - snap_sum * snap_sum / static_cast<double>(snap_n);
    snap_sum = snap_s2 = 0;
    snap_n = 0;
  }
};

bool is_rock(uint8_t m) {
  const auto mat = static_cast<sim::Material>(m);
  return mat == sim::Material::kStableRock || mat == sim::Material::kUnstableRock;
}

bool rigid(uint8_t m) {
  const auto mat = static_cast<sim::Material>(m);
  return mat == sim::Material::kBedrock || mat == sim::Material::kCompactSoil ||
         mat == sim::Material::kStableRock;
}

Eigen::Isometry3d body_of(const double* position, const double* q) {
  Eigen::Isometry3d b = Eigen::Isometry3d::Identity();
  b.linear() = Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
  b.translation() = Eigen::Vector3d(position[0], position[1], position[2]);
  return b;
}

// The pose the rover had and the true one at the same step, recent ones kept
// to meet the frame the mapper fused last (it may have waited for a pose).
struct PosePair {
  int64_t utime;
  Eigen::Isometry3d noisy, truth;
};

}  // namespace

const char* MapAccuracy::class_name(int c) {
  static const char* const n[kClasses] = {"bedrock",     "compact_soil",  "loose_sand",
                                          "stable_rock", "unstable_rock", "rock_edge",
                                          "shadow_edge"};
  return c >= 0 && c < kClasses ? n[c] : "?";
}

MapAccuracy evaluate_map_accuracy(const Config& cfg, const std::string& log) {
  const sim::TerrainSnapshot before = sim::load_terrain(log + ".before.r2dterrain");
  const sim::TerrainSnapshot after = sim::load_terrain(log + ".after.r2dterrain");
  LogReader in(log);
  OnboardProcess proc(cfg, status_t::MODE_REPLAY, nullptr);
  const ElevationGrid& g = proc.mapper().grid();
  const sim::GridSpec& fs = before.spec;
  const int sub = std::max(1, static_cast<int>(std::lround(g.resolution() / fs.resolution)));
  std::array<Acc, MapAccuracy::kBands> rig{}, all{};
  std::array<double, MapAccuracy::kClasses> cls_sum{}, cls_s2{};
  int64_t next_eval = 0;
  pose_t last_pose{};
  bool have_pose = false;
  MapAccuracy out;
  const Eigen::Isometry3d cam_in_body = optical_to_body(cfg.camera);
  std::array<double, 4> true2{}, left2{};
  std::deque<PosePair> pairs;
  bool truth_pending = false;
  sim_truth_t truth{};
  int64_t tried = 0;
  LogEvent ev;
  while (in.next(&ev)) {
    proc.handle(ev.channel, ev.data, ev.size);
    if (cfg.channels.pose == ev.channel &&
        last_pose.decode(ev.data, 0, static_cast<int>(ev.size)) > 0) {
      have_pose = true;
      if (truth_pending && truth.utime == last_pose.utime) {
        pairs.push_back({truth.utime, body_of(last_pose.position, last_pose.orientation),
                         body_of(truth.position, truth.orientation)});
        if (pairs.size() > 64) pairs.pop_front();
      }
    }
    if (cfg.channels.truth == ev.channel && truth.decode(ev.data, 0, static_cast<int>(ev.size)) > 0)
      truth_pending = true;
    const RegistrationCounters& reg = proc.mapper().registration();
    if (reg.tried != tried) {
      tried = reg.tried;
      // The nearest step: the pose error changes over seconds, a step is 20 ms.
      const PosePair* best = nullptr;
      for (const PosePair& pp : pairs)
        if (!best ||
            std::llabs(pp.utime - reg.last_utime) < std::llabs(best->utime - reg.last_utime))
          best = &pp;
      if (best && std::llabs(best->utime - reg.last_utime) <= 50'000) {
        const Eigen::Isometry3d cn = best->noisy * cam_in_body, ct = best->truth * cam_in_body;
        const Eigen::AngleAxisd err(ct.linear() * cn.linear().transpose());
        const Eigen::Vector3d rv = err.angle() * err.axis();
        const Eigen::Vector3d want(ct.translation().z() - cn.translation().z(), rv.x(), rv.y());
        const Eigen::Vector3d left = want - reg.last.offset;
        for (int i = 0; i < 3; ++i) {
          true2[i] += want[i] * want[i];
          left2[i] += left[i] * left[i];
        }
        // What it does to the ground 1.5 m ahead, about where the wheels'
        // cells are last seen: dz + tilt_x y - tilt_y x.
        const Eigen::Vector2d ahead = 1.5 * cn.linear().col(2).head<2>().normalized();
        const Eigen::Vector3d lever(1.0, ahead.y(), -ahead.x());
        true2[3] += std::pow(lever.dot(want), 2);
        left2[3] += std::pow(lever.dot(left), 2);
        ++out.frames_scored;
      }
    }
    const int64_t t = ev.timestamp;
    if (!have_pose || proc.frames_fused() == 0) continue;
    if (next_eval == 0) next_eval = t;
    if (t < next_eval) continue;
    next_eval += 1'000'000;
    ++out.snapshots;
    // Camera position and heading from the (noisy) pose the rover itself has.
    const Eigen::Isometry3d body = body_of(last_pose.position, last_pose.orientation);
    const Eigen::Isometry3d world_to_optical = (body * cam_in_body).inverse();
    const Eigen::Vector3d cam = (body * cam_in_body).translation();
    const CameraConfig& k = cfg.camera;
    for (int64_t gy = g.origin_gy(); gy < g.origin_gy() + g.size(); ++gy) {
      for (int64_t gx = g.origin_gx(); gx < g.origin_gx() + g.size(); ++gx) {
        const double cx = (static_cast<double>(gx) + 0.5) * g.resolution();
        const double cy = (static_cast<double>(gy) + 0.5) * g.resolution();
        const double dx = cx - cam.x(), dy = cy - cam.y();
        const double r = std::hypot(dx, dy);
        if (r < MapAccuracy::kEdges[0] || r >= MapAccuracy::kEdges[MapAccuracy::kBands]) continue;
        // In view: the cell centre (at the terrain's height) projects into the image.
        const Eigen::Vector3d pc =
            world_to_optical *
            Eigen::Vector3d(cx, cy,
                            before.height[fs.index(std::clamp(fs.i_of(cx), 0, fs.nx - 1),
                                                   std::clamp(fs.j_of(cy), 0, fs.ny - 1))]);
        if (pc.z() <= 0) continue;
        const double u = k.fx * pc.x() / pc.z() + k.cx, v = k.fy * pc.y() / pc.z() + k.cy;
        if (u < 0 || v < 0 || u >= k.width || v >= k.height) continue;
        int band = 0;
        while (r >= MapAccuracy::kEdges[band + 1]) ++band;
        // Truth: the mean of the fine cells inside this cell, before the
        // traverse; cells that changed during it (ruts, moved rocks) are
        // left out, since the wheels reached them.
        const int i0 = fs.i_of(static_cast<double>(gx) * g.resolution() + 0.5 * fs.resolution);
        const int j0 = fs.j_of(static_cast<double>(gy) * g.resolution() + 0.5 * fs.resolution);
        double sum = 0;
        int n = 0;
        bool changed = false, all_rigid = true, any_rock = false, any_ground = false, one = true;
        const uint8_t first_mat =
            fs.inside(i0, j0) ? static_cast<uint8_t>(before.material[fs.index(i0, j0)]) : 0;
        for (int j = j0; j < j0 + sub; ++j) {
          for (int i = i0; i < i0 + sub; ++i) {
            if (!fs.inside(i, j)) continue;
            const size_t c = fs.index(i, j);
            sum += before.height[c];
            changed |= std::fabs(after.height[c] - before.height[c]) > 0.002f;
            const uint8_t mt = static_cast<uint8_t>(before.material[c]);
            all_rigid &= rigid(mt);
            any_rock |= is_rock(mt);
            any_ground |= !is_rock(mt);
            one &= mt == first_mat;
            ++n;
          }
        }
        if (n == 0 || changed) continue;
        const size_t cell = g.index(gx, gy);
        Acc& a = all[band];
        ++a.all;
        if (all_rigid) ++rig[band].all;
        if (!g.known(cell)) continue;
        const double e = g.height(cell) - sum / n;
        a.s2 += e * e;
        a.sum += e;
        ++a.n;
        const double cv = g.variance(cell);
        a.var += cv;
        a.in1 += e * e <= cv ? 1 : 0;
        a.in2 += e * e <= 4 * cv ? 1 : 0;
        a.snap_s2 += e * e;
        a.snap_sum += e;
        ++a.snap_n;
        if (all_rigid) {
          rig[band].s2 += e * e;
          ++rig[band].n;
        }
        if (r < 3.0) {
          bool shadow = false;
          for (int ny = -1; ny <= 1 && !shadow; ++ny)
            for (int nx = -1; nx <= 1; ++nx)
              if (g.inside(gx + nx, gy + ny) && !g.known(g.index(gx + nx, gy + ny))) shadow = true;
          const int cls = shadow ? 6 : (any_rock && any_ground) ? 5 : one ? first_mat : -1;
          if (cls >= 0) {
            cls_sum[cls] += e;
            cls_s2[cls] += e * e;
            ++out.cells[cls];
          }
        }
      }
    }
    for (Acc& a : all) a.close_snapshot();
  }
  if (in.ended_early()) throw std::runtime_error(in.error());
  const RegistrationCounters& reg = proc.mapper().registration();
  out.frames_tried = reg.tried;
  for (size_t v = 0; v < out.frames_by_verdict.size(); ++v)
    out.frames_by_verdict[v] = reg.by_verdict[v];
  for (int i = 0; i < 4 && out.frames_scored > 0; ++i) {
    out.offset_true_rms[i] = std::sqrt(true2[i] / static_cast<double>(out.frames_scored));
    out.offset_left_rms[i] = std::sqrt(left2[i] / static_cast<double>(out.frames_scored));
  }
  double s2 = 0, n = 0, seen_all = 0;
  for (int b = 0; b < MapAccuracy::kBands; ++b) {
    out.rms_rigid[b] = rig[b].n ? std::sqrt(rig[b].s2 / static_cast<double>(rig[b].n)) : NAN;
    out.rms_all[b] = all[b].n ? std::sqrt(all[b].s2 / static_cast<double>(all[b].n)) : NAN;
    out.bias_all[b] = all[b].n ? all[b].sum / static_cast<double>(all[b].n) : NAN;
    out.shape_all[b] =
        all[b].n ? std::sqrt(std::max(0.0, all[b].shape_s2) / static_cast<double>(all[b].n)) : NAN;
    const double na = static_cast<double>(all[b].n);
    out.within_1sd[b] = all[b].n ? static_cast<double>(all[b].in1) / na : NAN;
    out.within_2sd[b] = all[b].n ? static_cast<double>(all[b].in2) / na : NAN;
    out.sd_rms[b] = all[b].n ? std::sqrt(all[b].var / na) : NAN;
    out.coverage[b] =
        rig[b].all ? static_cast<double>(rig[b].n) / static_cast<double>(rig[b].all) : 0;
    out.cells_rigid[b] = rig[b].n;
    out.cells_all[b] = all[b].n;
    if (b < 3) {
      s2 += rig[b].s2;
      n += static_cast<double>(rig[b].n);
      seen_all += static_cast<double>(rig[b].all);
    }
  }
  for (int k = 0; k < MapAccuracy::kClasses; ++k) {
    const double c = static_cast<double>(out.cells[k]);
    out.bias[k] = c > 0 ? cls_sum[k] / c : NAN;
    out.rms[k] = c > 0 ? std::sqrt(cls_s2[k] / c) : NAN;
  }
  out.rms_rigid_05_3 = n > 0 ? std::sqrt(s2 / n) : NAN;
  out.coverage_05_3 = seen_all > 0 ? n / seen_all : 0;
  return out;
}

}  // namespace r2d
