#include "traversability_region.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <type_traits>

#include "core/kinematics/curvature.hpp"

namespace r2d {

namespace {

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// What a pose reads around its cell: its wheels' footprints at any heading
// (DEM-Kin) and the terrain descriptors' window with its ring (extended
// models).
int pose_reach(const std::vector<DemKinPlan>& plans, const TerrainDescriptors& descriptors) {
  int reach = 2 * descriptors.half_cells() + 1;
  for (const DemKinPlan& p : plans) reach = std::max(reach, p.reach);
  return reach;
}

// DEM-Kin's wheel plan at each heading bin.
std::vector<DemKinPlan> heading_plans(const DemKin& kin, int bins) {
  std::vector<DemKinPlan> plans;
  for (int b = 0; b < bins; ++b) plans.push_back(kin.plan(b * 2.0 * M_PI / bins));
  return plans;
}

// Runs stage() and stores its duration in *ms; returns what it returns.
template <typename Stage>
auto timed(float* ms, Stage&& stage) {
  const auto t0 = std::chrono::steady_clock::now();
  if constexpr (std::is_void_v<decltype(stage())>) {
    stage();
    *ms = static_cast<float>(ms_since(t0));
  } else {
    const auto result = stage();
    *ms = static_cast<float>(ms_since(t0));
    return result;
  }
}

}  // namespace

TraversabilityRegion::TraversabilityRegion(const Config& cfg, const KinGpVeParams& gp,
                                           const R2dModel* model)
    : cfg_(cfg),
      res_(cfg.map.resolution),
      n_(cfg.traversability.region_cells),
      bins_(cfg.heading_bins),
      stride_(cfg.traversability.publish_stride),
      stride_h_(cfg.traversability.publish_heading_stride),
      pub_n_(n_ / stride_),
      pub_b_(bins_ / stride_h_),
      kin_(cfg.rover, cfg.map.resolution),
      plans_(heading_plans(kin_, bins_)),
      descriptors_(cfg.rover, cfg.map.resolution),
      gp_(std::make_unique<KinGpVe>(gp, cfg.map.resolution, cfg.heading_bins)),
      gp_params_(gp),
      reach_(pose_reach(plans_, descriptors_)),
      map_(cfg.map.resolution, cfg.map.size_cells, n_, reach_,
           static_cast<float>(cfg.traversability.height_tolerance)),
      appearance_(cfg.rover, cfg.map.resolution, cfg.heading_bins, descriptors_.half_cells()) {
  sd_terms_ = has_sd_terms(gp);
  for (const DemKinPlan& plan : plans_) {
    std::vector<std::pair<int, int>> u;
    for (const auto& w : plan.wheel)
      for (const auto& o : w)
        if (std::find(u.begin(), u.end(), o) == u.end()) u.push_back(o);
    reads_.push_back(std::move(u));
  }
  const size_t layer = static_cast<size_t>(n_) * n_, all = layer * bins_;
  cell_gx_.assign(layer, INT64_MIN);
  cell_gy_.assign(layer, INT64_MIN);
  for (int a = 0; a < kNumAngles; ++a) {
    dem_[a].assign(all, 0.f);
    dem_sd_[a].assign(all, 0.f);
    mean_[a].assign(all, 0.f);
    var_[a].assign(all, 0.f);
  }
  dem_ok_.assign(all, 0);
  dem_rocker_.assign(all, 0.f);
  dem_clearance_.assign(all, 0.f);
  support_.assign(all, 0);
  dk_dirty_.assign(all, 0);
  gp_dirty_.assign(layer * pub_b_, 0);
  plane_pad_ = gp.half_cells + 1;
  plane_side_ = n_ + 2 * plane_pad_;
  plane_.assign(static_cast<size_t>(plane_side_) * plane_side_, 0);
  plane2_.assign(plane_.size(), 0);
  const size_t pub = static_cast<size_t>(pub_n_) * pub_n_ * pub_b_;
  est_.assign(pub, NodeEstimate{});
  key_gx_.assign(pub, INT64_MIN);
  key_gy_.assign(pub, INT64_MIN);
  // Sized for the configuration's input set (the extended set's at least,
  // so that a model of either paper or extended fits).
  R2dInputSet configured = R2dInputSet::kPaper;
  parse_r2d_input_set(cfg.model_inputs, &configured);
  appearance_sized_ = configured == R2dInputSet::kAppearance ||
                      (model && model->inputs == R2dInputSet::kAppearance) ||
                      (model && uses_appearance_experience(cfg, *model));
  feat_stride_ = std::max(r2d_input_count(R2dInputSet::kExtended),
                          appearance_sized_ ? r2d_input_count(R2dInputSet::kAppearance) : 0);
  feat_.assign(pub * static_cast<size_t>(feat_stride_), 0.0);
  if (appearance_sized_) {
    app_.assign(pub, {});
    app_ok_.assign(pub, 0);
    app_dirty_.assign(pub, 0);
  }
  corr_.assign(pub, {});
  off_sd_.assign(pub, {});
  off_p_.assign(pub, 0.f);
  feat_ok_.assign(pub, 0);
  kind_.assign(pub, kNodeUnknown);
  cond_.assign(pub, 0);
  // Sized whatever the model, so that set_model() allocates no buffers.
  terrain_.resize(static_cast<size_t>(pub_n_) * pub_n_);
  terrain_ok_.assign(terrain_.size(), 0);
  terrain_dirty_.assign(terrain_.size(), 0);
  set_model_inputs(model);
}

void TraversabilityRegion::set_model_inputs(const R2dModel* model) {
  tte_.reset();
  inputs_ = 0;
  reuse_tol_.fill(0.f);
  if (!model) return;
  if (!r2d_input_set_onboard(model->inputs))
    throw std::invalid_argument("the model's inputs cannot be computed onboard");
  if (model->input_count() > feat_stride_ ||
      (model->inputs == R2dInputSet::kAppearance && !appearance_sized_))
    throw std::invalid_argument(
        "the model takes appearance inputs and the region was not sized for them "
        "(model.inputs: appearance)");
  tte_ = std::make_unique<R2dTte>(*model);
  // One unit of the GP's input at the centre of the training range, in the
  // input's own units (squashed inputs change less per unit further out,
  // so this is the strictest).
  inputs_ = model->input_count();
  for (int d = 0; d < inputs_; ++d) {
    const R2dInputScaling& c = model->scaling[d];
    const bool looks = model->inputs == R2dInputSet::kAppearance && d >= kR2dPaperInputs;
    const double tol = looks ? cfg_.traversability.appearance_reuse_tolerance
                             : cfg_.traversability.reuse_tolerance;
    reuse_tol_[d] = static_cast<float>(tol * c.scale * c.sd);
  }
}

void TraversabilityRegion::set_model(const KinGpVeParams& gp, const R2dModel* model) {
  if (gp.half_cells + 1 > plane_pad_)
    throw std::invalid_argument(
        "set_model: a wider Kin-GP-VE window than the region was built for");
  gp_ = std::make_unique<KinGpVe>(gp, res_, bins_);
  gp_params_ = gp;
  sd_terms_ = has_sd_terms(gp);
  set_model_inputs(model);
  std::fill(feat_ok_.begin(), feat_ok_.end(), uint8_t{kNoFeatures});
  full_next_ = true;
}

size_t TraversabilityRegion::bytes() const {
  size_t b = dem_ok_.size() + support_.size() + dk_dirty_.size() + gp_dirty_.size() +
             plane_.size() + plane2_.size() + map_.bytes() +
             (cell_gx_.size() + cell_gy_.size()) * sizeof(int64_t);
  for (int a = 0; a < kNumAngles; ++a)
    b += (dem_[a].size() + dem_sd_[a].size() + mean_[a].size() + var_[a].size()) * sizeof(float);
  b += (dem_rocker_.size() + dem_clearance_.size()) * sizeof(float);
  b += est_.size() * (sizeof(NodeEstimate) + 2 * sizeof(int64_t) + sizeof(corr_[0]) +
                      sizeof(off_sd_[0]) + sizeof(float) + 3);
  b += feat_.size() * sizeof(double);
  b += terrain_.size() * (sizeof(terrain_[0]) + 2);
  b += app_.size() * (sizeof(app_[0]) + 2);
  return b + gp_->bytes() + (tte_ ? tte_->bytes() : 0);
}

double TraversabilityRegion::pub_origin_x() const { return static_cast<double>(gx0_) * res_; }
double TraversabilityRegion::pub_origin_y() const { return static_cast<double>(gy0_) * res_; }

size_t TraversabilityRegion::slot(int hb, int64_t gx, int64_t gy) const {
  auto wrap = [this](int64_t g) {
    // Published cells are multiples of the stride.
    return static_cast<size_t>(floor_mod(g / stride_, pub_n_));
  };
  return (static_cast<size_t>(hb) * pub_n_ + wrap(gy)) * pub_n_ + wrap(gx);
}

const NodeEstimate& TraversabilityRegion::at(int h, int r, int c) const {
  return est_[slot(h, gx0_ + static_cast<int64_t>(c) * stride_,
                   gy0_ + static_cast<int64_t>(r) * stride_)];
}

template <typename Stop>
bool TraversabilityRegion::run_dem_kin(bool full, const Stop& stop) {
  mark_dem_kin(full);
  for (int b = 0; b < bins_; ++b) {
    if (stop()) return false;
    const size_t base = static_cast<size_t>(b) * n_ * n_;
    for (int r = 0; r < n_; ++r)
      for (int c = 0; c < n_; ++c) {
        uint8_t& dirty = dk_dirty_[base + static_cast<size_t>(r) * n_ + c];
        if (dirty == kPoseClean) continue;
        DemKinResult d;
        kin_.wheels_at_cell(map_.map(), plans_[b], map_.row_storage() + r + reach_,
                            map_.col_storage() + c + reach_, &d);
        const size_t k = local(b, r, c);
        const uint8_t ok = d.valid ? 1 : 0;
        const float v[kNumAngles] = {static_cast<float>(d.roll), static_cast<float>(d.pitch),
                                     static_cast<float>(d.bogie_left),
                                     static_cast<float>(d.bogie_right)};
        // Only published nodes state a σ (estimate_node reads it there).
        float sd[kNumAngles] = {};
        if (sd_terms_ && d.valid && b % stride_h_ == 0 && r % stride_ == 0 && c % stride_ == 0) {
          kin_.propagate(&d);
          for (int a = 0; a < kNumAngles; ++a)
            sd[a] = static_cast<float>(map_sd_var(gp_params_.kernel[a], d, a));
        }
        ++stats_.dem_kin;
        // The rocker is kept whatever else happens: nothing downstream
        // depends on it (answers read it as they are asked).
        dem_rocker_[k] = static_cast<float>(d.rocker);
        // So is a published pose's belly clearance (a verdict reads it).
        if (b % stride_h_ == 0 && r % stride_ == 0 && c % stride_ == 0)
          dem_clearance_[k] = d.valid ? static_cast<float>(kin_.belly_clearance_at(
                                            map_.map(), plans_[b], map_.row_storage() + r + reach_,
                                            map_.col_storage() + c + reach_, d))
                                      : 0.f;
        // What depends on this pose is recomputed only if it changed (a
        // pose new to the region always has).
        bool same = dirty == kPoseReread && dem_ok_[k] == ok;
        for (int a = 0; a < kNumAngles && same && ok; ++a)
          same = dem_[a][k] == v[a] && dem_sd_[a][k] == sd[a];
        if (same) {
          dirty = kPoseClean;
          continue;
        }
        dem_ok_[k] = ok;
        for (int a = 0; a < kNumAngles; ++a) {
          dem_[a][k] = v[a];
          dem_sd_[a][k] = sd[a];
        }
      }
  }
  return true;
}

template <typename Stop>
bool TraversabilityRegion::run_published(bool full, bool moved, bool stale, const Stop& stop) {
  if (stop()) return false;
  mark_published(full);
  timed(&stats_.ms_appearance, [&] { mark_appearance(); });
  for (int hb = 0; hb < pub_b_; ++hb) {
    if (stop()) return false;
    for (int r = 0; r < pub_n_; ++r) {
      for (int c = 0; c < pub_n_; ++c) {
        const int64_t gx = gx0_ + static_cast<int64_t>(c) * stride_,
                      gy = gy0_ + static_cast<int64_t>(r) * stride_;
        const size_t s = slot(hb, gx, gy);
        bool dirty = full || key_gx_[s] != gx || key_gy_[s] != gy;
        if (dirty) {
          key_gx_[s] = gx;
          key_gy_[s] = gy;
          feat_ok_[s] = kNoFeatures;  // never evaluated here
        }
        // Curvature reads the 3 x 3 Kin-GP-VE nodes around the node.
        const int rr = r * stride_, cc = c * stride_;
        const uint8_t* g = gp_dirty_.data() + static_cast<size_t>(hb) * n_ * n_;
        for (int dr = -1; dr <= 1 && !dirty; ++dr)
          for (int dc = -1; dc <= 1 && !dirty; ++dc) {
            const int r2 = rr + dr, c2 = cc + dc;
            dirty = r2 >= 0 && c2 >= 0 && r2 < n_ && c2 < n_ &&
                    g[static_cast<size_t>(r2) * n_ + c2] != 0;
          }
        dirty = dirty || (tte_ && terrain_dirty_[static_cast<size_t>(r) * pub_n_ + c]);
        dirty = dirty || (appearance_sized_ && app_dirty_[s]);
        // Curvature is not taken on the region's border rows and columns:
        // a node that moved onto or off them changed.
        dirty = dirty || (moved && (rr == 0 || cc == 0 || rr == n_ - 1 || cc == n_ - 1));
        if (!dirty) continue;
        estimate_node(hb * stride_h_, rr, cc, s);
        ++stats_.r2d_estimated;
      }
    }
  }
  finish_nodes(stale);
  return true;
}

bool TraversabilityRegion::refresh(const ElevationGrid& grid, double x, double y, double yaw,
                                   int64_t utime, bool stale, const std::atomic<bool>* abort,
                                   ExperienceMemory* experience, const ColorGrid* color,
                                   const AppearanceMemory* appearance) {
  if (grid.size() != map_.map().size() || grid.resolution() != map_.map().resolution())
    throw std::invalid_argument("TraversabilityRegion::refresh: a grid of another shape");
  if (color && (color->size() != grid.size() || color->origin_gx() != grid.origin_gx() ||
                color->origin_gy() != grid.origin_gy()))
    throw std::invalid_argument("TraversabilityRegion::refresh: colour laid out unlike the grid");
  experience_ = experience;
  color_ = color;
  appearance_exp_ = appearance_sized_ ? appearance : nullptr;
  auto stop = [&] {
    if (abort && abort->load(std::memory_order_relaxed)) {
      refreshed_ = false;
      full_next_ = true;  // the layers are part old, part new
      return true;
    }
    return false;
  };
  stats_ = RegionStats{};
  const bool full = full_next_ || !refreshed_;
  stats_.full = full;
  const int64_t old_gx0 = gx0_, old_gy0 = gy0_;
  // Each layer takes what changed in the one before it: the map cells, the
  // DEM-Kin poses that read them, the Kin-GP-VE nodes whose windows hold
  // those, the published nodes beside those.
  bool moved = false;
  timed(&stats_.ms_take, [&] {
    place(x, y, yaw);
    moved = !full && (gx0_ != old_gx0 || gy0_ != old_gy0);
    stats_.cells_taken = map_.take(grid, gx0_, gy0_, full);
  });
  if (!timed(&stats_.ms_dem_kin, [&] { return run_dem_kin(full, stop); })) return false;
  if (stop()) return false;
  timed(&stats_.ms_kin_gp_ve, [&] { mark_and_run_kin_gp_ve(full, moved, old_gx0, old_gy0); });
  if (!timed(&stats_.ms_r2d, [&] { return run_published(full, moved, stale, stop); })) return false;
  utime_ = utime;
  refreshed_ = true;
  full_next_ = false;
  return true;
}

void TraversabilityRegion::place(double x, double y, double yaw) {
  // The region's first cell, on the publishing stride so that published
  // nodes keep their global cells as the region moves.
  const double cx = x + cfg_.traversability.ahead * std::cos(yaw);
  const double cy = y + cfg_.traversability.ahead * std::sin(yaw);
  auto snap = [this](double v) {
    const int64_t g = static_cast<int64_t>(std::floor(v / res_)) - n_ / 2;
    const int64_t q = g >= 0 ? g / stride_ : -((-g + stride_ - 1) / stride_);
    return q * stride_;
  };
  gx0_ = snap(cx);
  gy0_ = snap(cy);
  col0_ = static_cast<int>(floor_mod(gx0_, n_));
  row0_ = static_cast<int>(floor_mod(gy0_, n_));
}

void TraversabilityRegion::mark_dem_kin(bool full) {
  const size_t layer = static_cast<size_t>(n_) * n_;
  // Once most of the region's cells were taken, every pose is recomputed
  // (and the scatter below skipped).
  const bool all = full || static_cast<size_t>(stats_.cells_taken) > layer / 2;
  std::fill(dk_dirty_.begin(), dk_dirty_.end(),
            full  ? uint8_t{kPoseNew}
            : all ? uint8_t{kPoseReread}
                  : uint8_t{kPoseClean});
  // Cells new to the region: every heading.
  for (int r = 0; r < n_; ++r)
    for (int c = 0; c < n_; ++c) {
      const size_t k = local(0, r, c);
      const int64_t gx = gx0_ + c, gy = gy0_ + r;
      if (cell_gx_[k] == gx && cell_gy_[k] == gy) continue;
      cell_gx_[k] = gx;
      cell_gy_[k] = gy;
      for (int b = 0; b < bins_; ++b)
        dk_dirty_[b * layer + static_cast<size_t>(r) * n_ + c] = kPoseNew;
    }
  if (all) return;
  // Cells taken: every pose a wheel of which reads one.
  for (int j = 0; j < map_.side(); ++j)
    for (int i = 0; i < map_.side(); ++i) {
      if (!map_.taken(i, j)) continue;
      const int cx = i - reach_, cy = j - reach_;  // region-relative
      for (int b = 0; b < bins_; ++b) {
        uint8_t* d = dk_dirty_.data() + b * layer;
        for (const auto& [dx, dy] : reads_[b]) {
          const int c = cx - dx, r = cy - dy;
          if (c >= 0 && r >= 0 && c < n_ && r < n_)
            d[static_cast<size_t>(r) * n_ + c] = kPoseReread;
        }
        // ... and every published pose whose belly covers one: its
        // clearance (only) may have changed.
        if (b % stride_h_ != 0) continue;
        for (const BellyCell& bc : plans_[b].belly) {
          const int c = cx - bc.dgx, r = cy - bc.dgy;
          if (c < 0 || r < 0 || c >= n_ || r >= n_ || r % stride_ != 0 || c % stride_ != 0)
            continue;
          uint8_t& p = d[static_cast<size_t>(r) * n_ + c];
          if (p == kPoseClean) p = kPoseReread;
        }
      }
    }
}

void TraversabilityRegion::mark_and_run_kin_gp_ve(bool full, bool moved, int64_t old_gx0,
                                                  int64_t old_gy0) {
  const size_t layer = static_cast<size_t>(n_) * n_;
  const int h = gp_params_.half_cells, hh = gp_params_.half_headings, P = plane_side_,
            pad = plane_pad_;
  LatticeIn in{n_,
               n_,
               bins_,
               {dem_[0].data(), dem_[1].data(), dem_[2].data(), dem_[3].data()},
               dem_ok_.data(),
               row0_,
               col0_};
  LatticeOut out{{mean_[0].data(), mean_[1].data(), mean_[2].data(), mean_[3].data()},
                 {var_[0].data(), var_[1].data(), var_[2].data(), var_[3].data()},
                 support_.data()};
  RefreshStats rs;
  auto in_old = [&](int r, int c) {
    const int64_t gx = gx0_ + c, gy = gy0_ + r;
    return gx >= old_gx0 && gy >= old_gy0 && gx < old_gx0 + n_ && gy < old_gy0 + n_;
  };
  for (int ph = 0; ph < pub_b_; ++ph) {
    const int b = ph * stride_h_;
    uint8_t* gd = gp_dirty_.data() + static_cast<size_t>(ph) * layer;
    // What the nodes' windows read: DEM-Kin poses recomputed at the
    // window's headings, and - when the region moved - samples that were
    // in it and are no longer (outside the region they count as unknown).
    std::fill(plane_.begin(), plane_.end(), uint8_t{0});
    for (int db = -hh; db <= hh; ++db) {
      const uint8_t* d = dk_dirty_.data() + static_cast<size_t>(floor_mod(b + db, bins_)) * layer;
      for (int r = 0; r < n_; ++r)
        for (int c = 0; c < n_; ++c)
          plane_[static_cast<size_t>(r + pad) * P + c + pad] |= d[static_cast<size_t>(r) * n_ + c];
    }
    if (moved) {
      for (int r = -h; r < n_ + h; ++r)
        for (int c = -h; c < n_ + h; ++c) {
          if (r >= 0 && c >= 0 && r < n_ && c < n_) continue;
          if (in_old(r, c)) plane_[static_cast<size_t>(r + pad) * P + c + pad] = 1;
        }
    }
    // Dilated by the window: along x, then along y.
    for (int r = 0; r < P; ++r)
      for (int c = h; c < P - h; ++c) {
        uint8_t v = 0;
        for (int dc = -h; dc <= h; ++dc) v |= plane_[static_cast<size_t>(r) * P + c + dc];
        plane2_[static_cast<size_t>(r) * P + c] = v;
      }
    for (int r = 0; r < n_; ++r)
      for (int c = 0; c < n_; ++c) {
        uint8_t v = 0;
        for (int dr = -h; dr <= h; ++dr)
          v |= plane2_[static_cast<size_t>(r + pad + dr) * P + c + pad];
        gd[static_cast<size_t>(r) * n_ + c] = v;
        if (!v) continue;
        // Published nodes beside this one are re-estimated only if it changed.
        const size_t k = local(b, r, c);
        float before[2 * kNumAngles];
        for (int a = 0; a < kNumAngles; ++a) {
          before[a] = mean_[a][k];
          before[kNumAngles + a] = var_[a][k];
        }
        const uint8_t support = support_[k];
        gp_->refresh_node(in, out, b, r, c, &rs);
        // (A node on a cell new to the region always changed: its slot held
        // another cell's. With the σ model, a node whose own pose or a pose
        // beside it changed did too, whatever its window's posterior.)
        const uint8_t* dl = dk_dirty_.data() + static_cast<size_t>(b) * layer;
        const uint8_t own = dl[static_cast<size_t>(r) * n_ + c];
        bool moved_here = own != 0;
        if (sd_terms_)
          for (const auto& [dc, dr] : kBesideNode) {
            const int r2 = r + dr, c2 = c + dc;
            moved_here |= r2 >= 0 && c2 >= 0 && r2 < n_ && c2 < n_ &&
                          dl[static_cast<size_t>(r2) * n_ + c2] != 0;
          }
        bool same =
            !full && support == support_[k] && own != kPoseNew && !(sd_terms_ && moved_here);
        for (int a = 0; a < kNumAngles && same; ++a)
          same = before[a] == mean_[a][k] && before[kNumAngles + a] == var_[a][k];
        if (same) gd[static_cast<size_t>(r) * n_ + c] = 0;
      }
  }
  stats_.gp_full = rs.full;
  stats_.gp_partial = rs.partial;
  stats_.gp_none = rs.none;
  stats_.gp_solves = rs.solves;
}

void TraversabilityRegion::mark_published(bool full) {
  // The terrain descriptors, where the model takes them: one per published
  // cell, whatever the heading, recomputed where a cell in their window
  // (with its ring) was taken.
  std::fill(terrain_dirty_.begin(), terrain_dirty_.end(), uint8_t{0});
  if (!tte_ || tte_->model().inputs != R2dInputSet::kExtended) return;
  map_.sum_taken();
  const int w = 2 * descriptors_.half_cells() + 1;  // the ring's reach
  for (int r = 0; r < pub_n_; ++r)
    for (int c = 0; c < pub_n_; ++c) {
      const int64_t gx = gx0_ + static_cast<int64_t>(c) * stride_,
                    gy = gy0_ + static_cast<int64_t>(r) * stride_;
      const size_t s0 = slot(0, gx, gy), i = s0;  // heading 0's slot: one per cell
      const int wc = c * stride_ + reach_, wr = r * stride_ + reach_;
      const int lo_c = wc - w, hi_c = wc + w + 1, lo_r = wr - w, hi_r = wr + w + 1;
      const int32_t box = map_.taken_in(lo_c, lo_r, hi_c, hi_r);
      const bool fresh = full || key_gx_[s0] != gx || key_gy_[s0] != gy;
      if (box == 0 && !fresh) continue;
      terrain_ok_[i] = descriptors_.at_cell(map_.map(), gx, gy, terrain_[i].data()) ? 1 : 0;
      terrain_dirty_[static_cast<size_t>(r) * pub_n_ + c] = 1;
    }
}

void TraversabilityRegion::mark_appearance() {
  // Every published node, every refresh: the descriptors are relative to
  // the map's reference colour, which moves with every frame fused. The
  // chassis window is pooled once per cell for every heading.
  color_used_ = false;
  if (!appearance_sized_) return;
  // For a model's inputs, or only for the appearance experience (the
  // offline estimate then does not depend on them: no node re-estimated).
  const bool inputs = tte_ && tte_->model().inputs == R2dInputSet::kAppearance;
  const bool use = (inputs || (tte_ && appearance_exp_)) && color_ != nullptr;
  color_used_ = use;
  const ColorReference ref = use ? color_->reference() : ColorReference{};
  const ElevationGrid& grid = map_.map();  // laid out as the grid, and so as the colour
  for (int r = 0; r < pub_n_; ++r)
    for (int c = 0; c < pub_n_; ++c) {
      const int64_t gx = gx0_ + static_cast<int64_t>(c) * stride_,
                    gy = gy0_ + static_cast<int64_t>(r) * stride_;
      AppearancePool pools[kAppearanceAreas];
      if (use) pools[kAreaChassis] = appearance_.pool(grid, *color_, gx, gy, 0, kAreaChassis);
      for (int hb = 0; hb < pub_b_; ++hb) {
        const size_t s = slot(hb, gx, gy);
        std::array<double, kAppearanceDescriptors> d{};
        bool ok = false;
        if (use) {
          const int b = hb * stride_h_;
          pools[kAreaLeftWheels] = appearance_.pool(grid, *color_, gx, gy, b, kAreaLeftWheels);
          pools[kAreaRightWheels] = appearance_.pool(grid, *color_, gx, gy, b, kAreaRightWheels);
          ok = AppearanceDescriptors::finish(pools, ref, d.data());
        }
        // Re-estimated where the descriptors appeared, went, or moved beyond
        // the reuse tolerance from those its correction was evaluated on
        // (estimate_node would reuse it otherwise; with no tolerance, any
        // change: the result stays a refresh from scratch's).
        bool dirty = inputs && (ok ? 1 : 0) != app_ok_[s];
        if (inputs && !dirty && ok) {
          if (feat_ok_[s] == kFeaturesHeld) {
            const double* held =
                feat_.data() + s * static_cast<size_t>(feat_stride_) + kR2dPaperInputs;
            for (int k = 0; k < kAppearanceDescriptors && !dirty; ++k) {
              const float tol = reuse_tol_[kR2dPaperInputs + k];
              dirty = tol > 0 ? std::fabs(d[k] - held[k]) > tol : d[k] != held[k];
            }
          } else {
            dirty = d != app_[s];
          }
        }
        app_dirty_[s] = dirty ? 1 : 0;
        app_ok_[s] = ok ? 1 : 0;
        if (ok) app_[s] = d;
      }
    }
}

void TraversabilityRegion::estimate_node(int b, int r, int c, size_t s) {
  NodeEstimate& e = est_[s];
  const size_t k = local(b, r, c);
  cond_[s] = 0;
  if (support_[k] == kSupportNone || !dem_ok_[k]) {
    e = NodeEstimate{};
    kind_[s] = kNodeUnknown;
    feat_ok_[s] = kNoFeatures;
    return;
  }
  RigidFeatures rf;
  rf.gp.samples = support_[k] == kSupportFull ? gp_->window() : 1;
  for (int a = 0; a < kNumAngles; ++a) {
    rf.gp.mean[a] = mean_[a][k];
    rf.gp.var[a] = var_[a][k];
  }
  // Curvature over the 3 x 3 nodes around (r, c) at this heading.
  rf.curv_valid = r > 0 && c > 0 && r < n_ - 1 && c < n_ - 1;
  for (int dr = -1; dr <= 1 && rf.curv_valid; ++dr)
    for (int dc = -1; dc <= 1; ++dc)
      rf.curv_valid &= support_[local(b, r + dr, c + dc)] != kSupportNone;
  if (rf.curv_valid) {
    for (int a = 0; a < kNumAngles; ++a) {
      double z[3][3];
      for (int dr = -1; dr <= 1; ++dr)
        for (int dc = -1; dc <= 1; ++dc) z[dr + 1][dc + 1] = mean_[a][local(b, r + dr, c + dc)];
      rf.curv[a] = curvature_3x3(z).combined;
    }
  }
  rf.has_map_sd = true;
  if (sd_terms_) {
    // The cells beside the node at its heading, as RigidPredictor takes them
    // (rows run along y, columns along x).
    bool ok[4];
    size_t at[4];
    for (int i = 0; i < 4; ++i) {
      const int r2 = r + kBesideNode[i][1], c2 = c + kBesideNode[i][0];
      ok[i] = r2 >= 0 && c2 >= 0 && r2 < n_ && c2 < n_;
      at[i] = ok[i] ? local(b, r2, c2) : 0;
      ok[i] = ok[i] && dem_ok_[at[i]];
    }
    for (int a = 0; a < kNumAngles; ++a) {
      double v[4];
      for (int i = 0; i < 4; ++i) v[i] = ok[i] ? dem_[a][at[i]] : 0.0;
      rf.grad2[a] = field_grad2(v, ok, res_);
    }
  }
  for (int a = 0; a < kNumAngles; ++a) {
    rf.map_sd[a] = dem_sd_[a][k];
    e.rigid[a] = static_cast<float>(rf.gp.mean[a]);
    e.rigid_sd[a] = static_cast<float>(std::sqrt(rigid_var(gp_params_.kernel[a], rf, a)));
  }
  if (tte_ && tte_->model().inputs == R2dInputSet::kExtended) {
    const size_t i = slot(0, gx0_ + c, gy0_ + r);
    rf.terrain_valid = terrain_ok_[i] != 0;
    rf.terrain = terrain_[i];
  }
  if (tte_ && tte_->model().inputs == R2dInputSet::kAppearance) {
    rf.appearance_valid = app_ok_[s] != 0;
    rf.appearance = app_[s];
  }
  double x[kR2dMaxInputs] = {};
  const bool have = tte_ && onboard_features(rf, tte_->model().inputs, x);
  if (!have) {
    e.deform = e.rigid;
    e.deform_sd = e.rigid_sd;
    e.p_deform = 0;
    kind_[s] = kNodeRigidOnly;
    feat_ok_[s] = kNoFeatures;
    return;
  }
  // Re-evaluate only where the inputs moved by more than the tolerance since
  // the last evaluation (new depth mostly refines heights a little); a reused
  // node keeps its correction, σ and P(deform) on top of the fresh rigid mean.
  // With no tolerance, only identical inputs reuse (so the result is exact).
  double* held = feat_.data() + s * static_cast<size_t>(feat_stride_);
  bool same = feat_ok_[s] == kFeaturesHeld;
  for (int d = 0; d < inputs_ && same; ++d)
    same = reuse_tol_[d] > 0 ? std::fabs(x[d] - held[d]) <= reuse_tol_[d] : x[d] == held[d];
  if (same) {
    ++stats_.r2d_reused;
  } else {
    R2dPrediction p;
    tte_->predict(rf, true, &p);
    for (int a = 0; a < kNumAngles; ++a) {
      corr_[s][a] = static_cast<float>(p.deform[a] - p.rigid[a]);
      off_sd_[s][a] = static_cast<float>(p.deform_sd[a]);
    }
    off_p_[s] = static_cast<float>(p.p_deform);
    std::copy(x, x + inputs_, held);
    feat_ok_[s] = kFeaturesHeld;
    ++stats_.r2d_evaluated;
  }
  // The offline estimate on the fresh rigid mean (experience comes after).
  for (int a = 0; a < kNumAngles; ++a) {
    e.deform[a] = e.rigid[a] + corr_[s][a];
    e.deform_sd[a] = off_sd_[s][a];
  }
  e.p_deform = off_p_[s];
  kind_[s] = kNodeOk;
}

void TraversabilityRegion::finish_nodes(bool stale) {
  // The flags every refresh sets (the pose's age is not the map's), and
  // the offline estimate back where experience moved a node last time.
  for (int hb = 0; hb < pub_b_; ++hb)
    for (int r = 0; r < pub_n_; ++r)
      for (int c = 0; c < pub_n_; ++c) {
        const size_t s = slot(hb, gx0_ + static_cast<int64_t>(c) * stride_,
                              gy0_ + static_cast<int64_t>(r) * stride_);
        NodeEstimate& e = est_[s];
        e.status = kind_[s] == kNodeUnknown ? uint8_t{kNodeUnknown}
                   : stale                  ? uint8_t{kNodeStale}
                                            : kind_[s];
        // Colour counts where an R2D-TTE estimate could take it.
        e.color = color_used_ && app_ok_[s] && feat_ok_[s] == kFeaturesHeld ? 1 : 0;
        if (feat_ok_[s] == kFeaturesHeld) ++stats_.r2d_nodes;
        if (!cond_[s]) continue;
        for (int a = 0; a < kNumAngles; ++a) {
          e.deform[a] = e.rigid[a] + corr_[s][a];
          e.deform_sd[a] = off_sd_[s][a];
        }
        e.p_deform = off_p_[s];
        cond_[s] = 0;
      }
  if ((experience_ != nullptr || appearance_exp_ != nullptr) && tte_ != nullptr)
    condition_on_experience();
}

void TraversabilityRegion::condition_on_experience() {
  // What the rover's own experience near each node says (it changes between
  // refreshes even where the inputs did not). Cell by cell, every heading
  // in a row: the memory keeps a cell and sector's neighbourhood for the
  // next heading there.
  for (int r = 0; r < pub_n_; ++r) {
    for (int c = 0; c < pub_n_; ++c) {
      const int64_t gx = gx0_ + static_cast<int64_t>(c) * stride_,
                    gy = gy0_ + static_cast<int64_t>(r) * stride_;
      const double x = (static_cast<double>(gx) + 0.5) * res_;
      const double y = (static_cast<double>(gy) + 0.5) * res_;
      for (int hb = 0; hb < pub_b_; ++hb) {
        const size_t s = slot(hb, gx, gy);
        if (feat_ok_[s] != kFeaturesHeld) continue;  // unknown or rigid only: no offline estimate
        NodeEstimate& e = est_[s];
        // Ground driven before, by where it is; else ground that looks like
        // ground driven before (the positional experience is the more
        // specific: both are residuals of the same offline estimate).
        ExperienceCorrection ec;
        const bool here =
            experience_ && experience_->condition(x, y, hb * stride_h_ * 2.0 * M_PI / bins_, &ec);
        const bool looks = !here && appearance_exp_ && app_ok_[s] &&
                           appearance_exp_->condition(app_[s].data(), &ec);
        if (!here && !looks) continue;
        stats_.conditioned_appearance += looks;
        double mean[kNumAngles], sd[kNumAngles], pd = e.p_deform;
        for (int a = 0; a < kNumAngles; ++a) {
          mean[a] = e.deform[a];
          sd[a] = e.deform_sd[a];
        }
        apply_experience(ec, mean, sd, &pd);
        for (int a = 0; a < kNumAngles; ++a) {
          e.deform[a] = static_cast<float>(mean[a]);
          e.deform_sd[a] = static_cast<float>(sd[a]);
        }
        e.p_deform = static_cast<float>(pd);
        cond_[s] = 1;
        ++stats_.conditioned;
      }
    }
  }
}

bool TraversabilityRegion::lookup(double x, double y, double yaw, NodeEstimate* out) const {
  if (!refreshed_) {
    *out = unknown_;
    return false;
  }
  const double fc = (x / res_ - static_cast<double>(gx0_)) / stride_;
  const double fr = (y / res_ - static_cast<double>(gy0_)) / stride_;
  const long c = std::lround(fc - 0.5 / stride_), r = std::lround(fr - 0.5 / stride_);
  if (!std::isfinite(fc) || !std::isfinite(fr) || c < 0 || r < 0 || c >= pub_n_ || r >= pub_n_) {
    *out = unknown_;
    return false;
  }
  const double bw = 2.0 * M_PI / pub_b_;
  // remainder first: lround is only defined for a yaw of a few turns.
  long h = std::lround(std::remainder(yaw, 2.0 * M_PI) / bw) % pub_b_;
  if (h < 0) h += pub_b_;
  *out = at(static_cast<int>(h), static_cast<int>(r), static_cast<int>(c));
  return true;
}

namespace {
// Of two node statuses, the one a planner must heed: unknown, then stale,
// then rigid only, then ok.
uint8_t worse_status(uint8_t a, uint8_t b) {
  auto rank = [](uint8_t s) {
    return s == kNodeUnknown ? 3 : s == kNodeStale ? 2 : s == kNodeRigidOnly ? 1 : 0;
  };
  return rank(a) >= rank(b) ? a : b;
}
}  // namespace

PoseGeometry TraversabilityRegion::node_geometry(int h, int r, int c) const {
  const size_t k = local(h * stride_h_, r * stride_, c * stride_);
  return {dem_rocker_[k], dem_clearance_[k]};
}

bool TraversabilityRegion::interpolate(double x, double y, double yaw, NodeEstimate* out,
                                       PoseGeometry* geom) const {
  if (!lookup(x, y, yaw, out) || out->status == kNodeUnknown) return false;
  // Node (r, c) stands at its cell's centre: u = c there.
  const double top = static_cast<double>(pub_n_ - 1);
  const double u = std::clamp((x / res_ - static_cast<double>(gx0_) - 0.5) / stride_, 0.0, top);
  const double v = std::clamp((y / res_ - static_cast<double>(gy0_) - 0.5) / stride_, 0.0, top);
  const double fh = std::remainder(yaw, 2.0 * M_PI) / (2.0 * M_PI / pub_b_);
  const double h0f = std::floor(fh);
  const int last = std::max(pub_n_ - 2, 0);
  const int c0 = std::min(static_cast<int>(u), last), r0 = std::min(static_cast<int>(v), last);
  const double tu = u - c0, tv = v - r0, th = fh - h0f;
  const int h0 = static_cast<int>(floor_mod(static_cast<int64_t>(h0f), pub_b_));
  double w_sum = 0, p = 0, rk = 0, clear = std::numeric_limits<double>::infinity();
  std::array<double, kNumAngles> rm{}, rv{}, dm{}, dv{};
  uint8_t status = kNodeOk, color = 0;
  for (int k = 0; k < 8; ++k) {
    const int dc = k & 1, dr = (k >> 1) & 1, dh = (k >> 2) & 1;
    const double w = (dc ? tu : 1 - tu) * (dr ? tv : 1 - tv) * (dh ? th : 1 - th);
    if (w <= 1e-9) continue;  // rounding, not a neighbour: it must not set the status
    const int hn = (h0 + dh) % pub_b_, rn = r0 + dr, cn = c0 + dc;
    const NodeEstimate& e = at(hn, rn, cn);
    if (e.status == kNodeUnknown) continue;
    w_sum += w;
    // A known node stands on a valid DEM-Kin pose (estimate_node).
    const size_t pose = local(hn * stride_h_, rn * stride_, cn * stride_);
    rk += w * dem_rocker_[pose];
    clear = std::min(clear, static_cast<double>(dem_clearance_[pose]));
    // Second moments: the variance is the nodes' own plus their spread
    // about the weighted mean (the mixture's), so that where the angle
    // changes fast between nodes the answer's σ says it is less sure of the
    // pose between them (on rough relief the interpolation's error is of
    // the order of a node's σ: tests).
    for (int a = 0; a < kNumAngles; ++a) {
      const double r = e.rigid[a], rs = e.rigid_sd[a], d = e.deform[a], ds = e.deform_sd[a];
      rm[a] += w * r;
      rv[a] += w * (rs * rs + r * r);
      dm[a] += w * d;
      dv[a] += w * (ds * ds + d * d);
    }
    p += w * e.p_deform;
    status = worse_status(status, e.status);
    color |= e.color;
  }
  // The nearest node is known and its weight is the largest: w_sum > 0.
  auto sd = [w_sum](double mean, double second) {
    return static_cast<float>(std::sqrt(std::max(second / w_sum - mean * mean, 0.0)));
  };
  for (int a = 0; a < kNumAngles; ++a) {
    const double r = rm[a] / w_sum, d = dm[a] / w_sum;
    out->rigid[a] = static_cast<float>(r);
    out->rigid_sd[a] = sd(r, rv[a]);
    out->deform[a] = static_cast<float>(d);
    out->deform_sd[a] = sd(d, dv[a]);
  }
  out->p_deform = static_cast<float>(p / w_sum);
  out->status = status;
  out->color = color;
  if (geom) *geom = {rk / w_sum, clear};
  return true;
}

}  // namespace r2d
