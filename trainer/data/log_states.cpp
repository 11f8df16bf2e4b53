#include "data/log_states.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <r2d/chassis_t.hpp>
#include <r2d/pose_t.hpp>
#include <r2d/sim_truth_t.hpp>
#include <stdexcept>

#include "core/rocker_bogie.hpp"
#include "io/log_reader.hpp"
#include "io/onboard_process.hpp"
#include "sim/terrain_io.hpp"

namespace r2d {

namespace {

struct Encoders {
  int64_t utime;
  double left, right;
};

struct Truth {
  int64_t utime;
  Angles deformed, rigid;
  double x, y, yaw;
  std::array<int8_t, 6> material;
  std::array<double, 6> sinkage;
};

struct PlanarPose {
  int64_t utime;
  double x, y;
};

struct Side {
  std::vector<Encoders> enc;
  std::vector<Truth> truth;
};

// Encoders and truth are small: read them first so each pose can be paired
// with the samples on both sides of it.
Side read_side_channels(const Config& cfg, const std::string& log) {
  LogReader in(log);
  Side s;
  LogEvent ev;
  while (in.next(&ev)) {
    const int len = static_cast<int>(ev.size);
    if (cfg.channels.chassis == ev.channel) {
      chassis_t c;
      if (c.decode(ev.data, 0, len) > 0 &&
          (c.valid & (chassis_t::VALID_BOGIE_LEFT | chassis_t::VALID_BOGIE_RIGHT)) ==
              (chassis_t::VALID_BOGIE_LEFT | chassis_t::VALID_BOGIE_RIGHT) &&
          std::isfinite(c.bogie_left) && std::isfinite(c.bogie_right) &&
          (s.enc.empty() || c.utime > s.enc.back().utime)) {
        s.enc.push_back({c.utime, c.bogie_left, c.bogie_right});
      }
    } else if (cfg.channels.truth == ev.channel) {
      sim_truth_t t;
      if (t.decode(ev.data, 0, len) > 0 && (s.truth.empty() || t.utime > s.truth.back().utime)) {
        Truth tr{t.utime,
                 {t.roll, t.pitch, t.bogie_left, t.bogie_right},
                 {t.rigid_roll, t.rigid_pitch, t.rigid_bogie_left, t.rigid_bogie_right},
                 t.position[0],
                 t.position[1],
                 t.heading,
                 {},
                 {}};
        for (int w = 0; w < 6; ++w) {
          tr.material[w] = t.wheels[w].material;
          tr.sinkage[w] = t.wheels[w].sinkage;
        }
        s.truth.push_back(tr);
      }
    }
  }
  return s;
}

bool encoders_at(const std::vector<Encoders>& e, int64_t t, double max_gap_s, double* l,
                 double* r) {
  auto it = std::lower_bound(e.begin(), e.end(), t,
                             [](const Encoders& a, int64_t v) { return a.utime < v; });
  if (it != e.end() && it->utime == t) {
    *l = it->left;
    *r = it->right;
    return true;
  }
  if (it == e.begin() || it == e.end()) return false;
  const Encoders& b = *it;
  const Encoders& a = *(it - 1);
  if (static_cast<double>(b.utime - a.utime) * 1e-6 > max_gap_s) return false;
  const double w = static_cast<double>(t - a.utime) / static_cast<double>(b.utime - a.utime);
  *l = a.left + w * (b.left - a.left);
  *r = a.right + w * (b.right - a.right);
  return true;
}

const Truth* truth_at(const std::vector<Truth>& tr, int64_t t) {
  auto it = std::lower_bound(tr.begin(), tr.end(), t,
                             [](const Truth& a, int64_t v) { return a.utime < v; });
  const Truth* best = nullptr;
  int64_t gap = 5000;  // us: the same simulator step
  for (auto j : {it, it == tr.begin() ? it : it - 1}) {
    if (j == tr.end()) continue;
    const int64_t d = std::llabs(j->utime - t);
    if (d <= gap) {
      gap = d;
      best = &*j;
    }
  }
  return best;
}

// The record's seen_distance and seen_age from the cells under the six
// axles (the map's last measurement of each, and where the rover was then).
void seen_from(const ElevationGrid& g, const std::vector<PlanarPose>& history,
               const std::array<Eigen::Vector3d, 6>& axles, double x, double y, double yaw,
               int64_t now, ExperienceRecord* r);

// Where the rover was (its own pose) at utime t: the latest pose at or
// before t; nullptr before the first.
const PlanarPose* pose_before(const std::vector<PlanarPose>& h, int64_t t) {
  auto it = std::upper_bound(h.begin(), h.end(), t,
                             [](int64_t v, const PlanarPose& a) { return v < a.utime; });
  return it == h.begin() ? nullptr : &*(it - 1);
}

void seen_from(const ElevationGrid& g, const std::vector<PlanarPose>& history,
               const std::array<Eigen::Vector3d, 6>& axles, double x, double y, double yaw,
               int64_t now, ExperienceRecord* r) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  double dist = 0, age = 0;
  for (const auto& a : axles) {
    const double wx = x + c * a.x() - s * a.y(), wy = y + s * a.x() + c * a.y();
    const int64_t gx = g.gx_of(wx), gy = g.gy_of(wy);
    if (!g.inside(gx, gy)) return;
    const size_t i = g.index(gx, gy);
    if (!g.known(i)) return;
    const PlanarPose* p = pose_before(history, g.last_update(i));
    if (p == nullptr) return;
    dist = std::max(dist, std::hypot(wx - p->x, wy - p->y));
    age = std::max(age, static_cast<double>(now - g.last_update(i)) * 1e-6);
  }
  r->seen_distance = dist;
  r->seen_age = age;
}

// The simulator's true terrain as the map would hold it if it were exact:
// each cell the mean of the fine heights inside it, the whole world in one
// window. Null when the snapshot is not there.
std::unique_ptr<ElevationGrid> true_terrain_grid(const std::string& snapshot, double res) {
  if (!std::ifstream(snapshot)) return nullptr;
  const sim::TerrainSnapshot t = sim::load_terrain(snapshot);
  const sim::GridSpec& fs = t.spec;
  const double w = fs.nx * fs.resolution, h = fs.ny * fs.resolution;
  const int size = static_cast<int>(std::ceil(std::max(w, h) / res)) + 4;
  if (size > 4096) throw std::runtime_error(snapshot + ": a world too large to grid");
  auto g = std::make_unique<ElevationGrid>(res, size);
  g->recenter(fs.origin_x + 0.5 * w, fs.origin_y + 0.5 * h);
  const int sub = std::max(1, static_cast<int>(std::lround(res / fs.resolution)));
  for (int64_t gy = g->origin_gy(); gy < g->origin_gy() + size; ++gy) {
    for (int64_t gx = g->origin_gx(); gx < g->origin_gx() + size; ++gx) {
      double sum = 0;
      int n = 0;
      for (int dj = 0; dj < sub; ++dj) {
        for (int di = 0; di < sub; ++di) {
          const int i = fs.i_of((static_cast<double>(gx) + (di + 0.5) / sub) * res);
          const int j = fs.j_of((static_cast<double>(gy) + (dj + 0.5) / sub) * res);
          if (!fs.inside(i, j)) continue;
          sum += t.height[fs.index(i, j)];
          ++n;
        }
      }
      // Only cells the snapshot covers whole: a cell cut by its edge is unknown.
      if (n == sub * sub)
        g->fuse(g->index(gx, gy), static_cast<float>(sum / n), 1e-6f, 1, 3, 3, 1e-8f);
    }
  }
  return g;
}

}  // namespace

std::vector<ExperienceRecord> collect_experience(const Config& cfg,
                                                 const std::optional<KinGpVeParams>& gp,
                                                 const std::string& log, int log_index,
                                                 const ExperienceOptions& opt,
                                                 ExperienceStats* stats, const Progress& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  const Side side = read_side_channels(cfg, log);
  LogReader in(log);
  OnboardProcess proc(cfg, status_t::MODE_REPLAY, nullptr);
  RigidPredictor pred(cfg, gp);
  const AppearanceDescriptors appearance(
      cfg.rover, cfg.map.resolution, cfg.heading_bins,
      TerrainDescriptors(cfg.rover, cfg.map.resolution).half_cells());
  const DemKin dem_at_truth(cfg.rover, cfg.map.resolution);
  ExperienceStats st;
  std::unique_ptr<ElevationGrid> true_grid;
  try {
    true_grid = true_terrain_grid(log + ".before.r2dterrain", cfg.map.resolution);
  } catch (const std::exception& e) {
    st.terrain_problem = e.what();  // the log is still worth its states
  }
  const auto axles = axle_centres_body(cfg.rover, Joints{});
  const double res = cfg.map.resolution;
  const double half_l = cfg.rover.wheel_radius, half_w = 0.5 * cfg.rover.wheel_width + 0.5 * res;
  std::vector<ExperienceRecord> out;
  auto last_report = t0;
  pose_t pose;
  std::vector<PlanarPose> history;
  long long pose_count = 0;
  int64_t first_utime = -1;
  LogEvent ev;
  while (in.next(&ev)) {
    const bool is_pose = cfg.channels.pose == ev.channel;
    const auto before = proc.counters(kPoseChannel).accepted;
    proc.handle(ev.channel, ev.data, ev.size);
    const bool accepted = is_pose && proc.counters(kPoseChannel).accepted > before &&
                          pose.decode(ev.data, 0, static_cast<int>(ev.size)) > 0;
    if (!accepted) continue;
    ++st.poses;
    if (first_utime < 0) first_utime = pose.utime;
    history.push_back({pose.utime, pose.position[0], pose.position[1]});
    if (pose_count++ % opt.stride != 0) continue;
    const Attitude att = attitude_from_quaternion(pose.orientation[0], pose.orientation[1],
                                                  pose.orientation[2], pose.orientation[3]);
    ExperienceRecord r;
    r.utime = pose.utime;
    r.x = pose.position[0];
    r.y = pose.position[1];
    r.yaw = att.yaw;
    r.log_index = log_index;
    r.attitude_var = 0.5 * (pose.attitude_std[0] * pose.attitude_std[0] +
                            pose.attitude_std[1] * pose.attitude_std[1]);
    double bl, br;
    if (!encoders_at(side.enc, pose.utime, opt.max_encoder_gap, &bl, &br)) {
      ++st.no_encoders;
    } else {
      r.experienced = {att.roll, att.pitch, bl, br};
      pred.at(proc.mapper().grid(), r.x, r.y, r.yaw, &r.rigid);
      if (const ColorGrid* color = proc.mapper().color())
        r.rigid.appearance_valid =
            appearance.at(proc.mapper().grid(), *color, r.x, r.y, r.yaw, r.rigid.appearance.data());
      if (const Truth* t = truth_at(side.truth, pose.utime)) {
        r.has_truth = true;
        r.truth_deformed = t->deformed;
        r.truth_rigid = t->rigid;
        r.true_x = t->x;
        r.true_y = t->y;
        r.true_yaw = t->yaw;
        r.material = t->material;
        r.sinkage = t->sinkage;
        const DemKinResult d = dem_at_truth.at(proc.mapper().grid(), t->x, t->y, t->yaw);
        r.dem_true_pose_valid = d.valid;
        r.dem_true_pose = angles_of(d);
        if (true_grid) {
          const DemKinResult tt = dem_at_truth.at(*true_grid, t->x, t->y, t->yaw);
          r.dem_true_terrain_valid = tt.valid;
          r.dem_true_terrain = angles_of(tt);
        }
      }
      seen_from(proc.mapper().grid(), history, axles, r.x, r.y, att.yaw, pose.utime, &r);
      out.push_back(r);
    }
    if (opt.freeze_tracks) {
      // The wheels have now reached these cells.
      const double c = std::cos(att.yaw), s = std::sin(att.yaw);
      ElevationMapper& m = proc.mapper_for_export();
      for (const auto& a : axles) {
        for (double u = -half_l; u <= half_l + 1e-9; u += 0.5 * res) {
          for (double v = -half_w; v <= half_w + 1e-9; v += 0.5 * res) {
            const double bx = a.x() + u, by = a.y() + v;
            m.freeze_at(r.x + c * bx - s * by, r.y + s * bx + c * by);
          }
        }
      }
    }
    const auto now = std::chrono::steady_clock::now();
    if (progress && now - last_report > std::chrono::seconds(2)) {
      last_report = now;
      char line[200];
      std::snprintf(line, sizeof line, "%s: %.0f s of log, %lld states, %lld frames fused, %.0f s",
                    log.c_str(), static_cast<double>(pose.utime - first_utime) * 1e-6,
                    static_cast<long long>(out.size()), static_cast<long long>(proc.frames_fused()),
                    std::chrono::duration<double>(now - t0).count());
      progress(line);
    }
  }
  // A log cut short (the logger lost power) is still worth its first part;
  // say what was not read rather than fail or pass over it.
  if (in.ended_early()) st.log_problem = in.error();
  if (in.skipped_bytes() > 0)
    st.log_problem += (st.log_problem.empty() ? "" : "; ") + std::to_string(in.skipped_bytes()) +
                      " bytes between records skipped (a damaged record)";
  st.states = static_cast<long long>(out.size());
  st.frames_fused = proc.frames_fused();
  st.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (stats) *stats = st;
  return out;
}

}  // namespace r2d
