#include "traversability_region.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/kinematics/curvature.hpp"

namespace r2d {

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
      descriptors_(cfg.rover, cfg.map.resolution),
      gp_(gp, cfg.map.resolution, cfg.heading_bins),
      gp_params_(gp) {
  if (model) {
    tte_ = std::make_unique<R2dTte>(*model);
    if (!r2d_input_set_onboard(model->inputs))
      throw std::invalid_argument("the model's inputs cannot be computed onboard");
    // One unit of the GP's input at the centre of the training range, in the
    // input's own units (squashed inputs change less per unit further out,
    // so this is the strictest).
    inputs_ = model->input_count();
    for (int d = 0; d < inputs_; ++d) {
      const R2dInputScaling& c = model->scaling[d];
      reuse_tol_[d] = static_cast<float>(cfg.traversability.reuse_tolerance * c.scale * c.sd);
    }
    if (model->inputs == R2dInputSet::kExtended) {
      terrain_.resize(static_cast<size_t>(pub_n_) * pub_n_);
      terrain_ok_.resize(terrain_.size());
    }
  }
  const size_t layer = static_cast<size_t>(n_) * n_, all = layer * bins_;
  layer_.resize(layer);
  for (int a = 0; a < kNumAngles; ++a) {
    dem_[a].assign(all, 0.f);
    mean_[a].assign(all, 0.f);
    var_[a].assign(all, 0.f);
  }
  dem_ok_.assign(all, 0);
  support_.assign(all, 0);
  const size_t pub = static_cast<size_t>(pub_n_) * pub_n_ * pub_b_;
  est_.assign(pub, NodeEstimate{});
  key_gx_.assign(pub, INT64_MIN);
  key_gy_.assign(pub, INT64_MIN);
  feat_.assign(pub, {});
  corr_.assign(pub, {});
  off_sd_.assign(pub, {});
  off_p_.assign(pub, 0.f);
  feat_ok_.assign(pub, 0);
  rigid_perf_.name = "rigid";
  r2d_perf_.name = "r2d";
}

size_t TraversabilityRegion::bytes() const {
  size_t b = layer_.size() * sizeof(DemKinResult) + dem_ok_.size() + support_.size();
  for (int a = 0; a < kNumAngles; ++a)
    b += (dem_[a].size() + mean_[a].size() + var_[a].size()) * sizeof(float);
  b += est_.size() *
       (sizeof(NodeEstimate) + 2 * sizeof(int64_t) + sizeof(feat_[0]) + sizeof(corr_[0]) + 1);
  b += terrain_.size() * (sizeof(terrain_[0]) + 1);
  b += off_sd_.size() * sizeof(off_sd_[0]) + off_p_.size() * sizeof(float);
  return b + gp_.bytes() + (tte_ ? tte_->bytes() : 0);
}

double TraversabilityRegion::pub_origin_x() const { return static_cast<double>(gx0_) * res_; }
double TraversabilityRegion::pub_origin_y() const { return static_cast<double>(gy0_) * res_; }

size_t TraversabilityRegion::slot(int hb, int64_t gx, int64_t gy) const {
  auto wrap = [this](int64_t g) {
    const int64_t p = g / stride_;  // published cells are multiples of the stride
    const int64_t m = p % pub_n_;
    return static_cast<size_t>(m < 0 ? m + pub_n_ : m);
  };
  return (static_cast<size_t>(hb) * pub_n_ + wrap(gy)) * pub_n_ + wrap(gx);
}

const NodeEstimate& TraversabilityRegion::at(int h, int r, int c) const {
  return est_[slot(h, gx0_ + static_cast<int64_t>(c) * stride_,
                   gy0_ + static_cast<int64_t>(r) * stride_)];
}

bool TraversabilityRegion::refresh(const ElevationGrid& grid, double x, double y, double yaw,
                                   int64_t utime, bool stale, const std::atomic<bool>* abort,
                                   ExperienceMemory* experience) {
  experience_ = experience;
  auto stop = [&] {
    if (abort && abort->load(std::memory_order_relaxed)) {
      refreshed_ = false;
      return true;
    }
    return false;
  };
  stats_ = RegionStats{};
  {
    ScopedTimer t(rigid_perf_);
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
    const size_t layer = static_cast<size_t>(n_) * n_;
    for (int b = 0; b < bins_; ++b) {
      if (stop()) return false;
      kin_.layer(grid, gx0_, gy0_, n_, n_, b * 2.0 * M_PI / bins_, layer_.data());
      for (size_t i = 0; i < layer; ++i) {
        const DemKinResult& d = layer_[i];
        const size_t k = b * layer + i;
        dem_ok_[k] = d.valid ? 1 : 0;
        dem_[0][k] = static_cast<float>(d.roll);
        dem_[1][k] = static_cast<float>(d.pitch);
        dem_[2][k] = static_cast<float>(d.bogie_left);
        dem_[3][k] = static_cast<float>(d.bogie_right);
      }
    }
    LatticeIn in{n_,
                 n_,
                 bins_,
                 {dem_[0].data(), dem_[1].data(), dem_[2].data(), dem_[3].data()},
                 dem_ok_.data()};
    LatticeOut out{{mean_[0].data(), mean_[1].data(), mean_[2].data(), mean_[3].data()},
                   {var_[0].data(), var_[1].data(), var_[2].data(), var_[3].data()},
                   support_.data()};
    RefreshStats rs;
    gp_.refresh(in, out, &rs, stride_h_);
    stats_.gp_full = rs.full;
    stats_.gp_partial = rs.partial;
    stats_.gp_none = rs.none;
  }
  {
    ScopedTimer t(r2d_perf_);
    // The terrain descriptors, where the model takes them: one per
    // published cell, whatever the heading.
    for (int r = 0; r < pub_n_ && !terrain_.empty(); ++r)
      for (int c = 0; c < pub_n_; ++c) {
        const size_t i = static_cast<size_t>(r) * pub_n_ + c;
        terrain_ok_[i] =
            descriptors_.at_cell(grid, gx0_ + static_cast<int64_t>(c) * stride_,
                                 gy0_ + static_cast<int64_t>(r) * stride_, terrain_[i].data())
                ? 1
                : 0;
      }
    for (int hb = 0; hb < pub_b_; ++hb) {
      if (stop()) return false;
      for (int r = 0; r < pub_n_; ++r) {
        for (int c = 0; c < pub_n_; ++c) {
          const int64_t gx = gx0_ + static_cast<int64_t>(c) * stride_,
                        gy = gy0_ + static_cast<int64_t>(r) * stride_;
          const size_t s = slot(hb, gx, gy);
          if (key_gx_[s] != gx || key_gy_[s] != gy) {
            key_gx_[s] = gx;
            key_gy_[s] = gy;
            feat_ok_[s] = 2;  // never evaluated here
          }
          estimate_node(hb * stride_h_, r * stride_, c * stride_, s, stale);
        }
      }
    }
    if (experience_ != nullptr && tte_ != nullptr) condition_on_experience();
  }
  utime_ = utime;
  refreshed_ = true;
  return true;
}

void TraversabilityRegion::estimate_node(int b, int r, int c, size_t s, bool stale) {
  NodeEstimate& e = est_[s];
  const size_t k = local(b, r, c);
  if (support_[k] == kSupportNone || !dem_ok_[k]) {
    e = NodeEstimate{};
    e.status = kNodeUnknown;
    feat_ok_[s] = 2;
    return;
  }
  RigidFeatures rf;
  rf.gp.samples = support_[k] == kSupportFull ? gp_.window() : 1;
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
  for (int a = 0; a < kNumAngles; ++a) {
    e.rigid[a] = static_cast<float>(rf.gp.mean[a]);
    e.rigid_sd[a] = static_cast<float>(std::sqrt(rf.gp.var[a] + gp_params_.kernel[a].noise_var));
  }
  if (!terrain_.empty()) {
    const size_t i = static_cast<size_t>(r / stride_) * pub_n_ + static_cast<size_t>(c / stride_);
    rf.terrain_valid = terrain_ok_[i] != 0;
    rf.terrain = terrain_[i];
  }
  std::array<double, kR2dMaxOnboardInputs> x{};
  const bool have = tte_ && onboard_features(rf, tte_->model().inputs, x.data());
  if (!have) {
    e.deform = e.rigid;
    e.deform_sd = e.rigid_sd;
    e.p_deform = 0;
    e.status = stale ? kNodeStale : kNodeRigidOnly;
    feat_ok_[s] = 2;
    return;
  }
  // Re-evaluate only where the inputs moved by more than the tolerance since
  // the last evaluation (new depth mostly refines heights a little); a reused
  // node keeps its correction, σ and P(deform) on top of the fresh rigid mean.
  std::array<float, kR2dMaxOnboardInputs> xf{};
  bool same = feat_ok_[s] == 1;
  for (int d = 0; d < inputs_; ++d) {
    xf[d] = static_cast<float>(x[d]);
    same &= std::fabs(xf[d] - feat_[s][d]) <= std::max(reuse_tol_[d], 1e-5f);
  }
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
    feat_[s] = xf;
    feat_ok_[s] = 1;
    ++stats_.r2d_evaluated;
  }
  // The offline estimate on the fresh rigid mean (experience comes after,
  // in condition_on_experience()).
  for (int a = 0; a < kNumAngles; ++a) {
    e.deform[a] = e.rigid[a] + corr_[s][a];
    e.deform_sd[a] = off_sd_[s][a];
  }
  e.p_deform = off_p_[s];
  e.status = stale ? kNodeStale : kNodeOk;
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
        if (feat_ok_[s] != 1) continue;  // unknown or rigid only: no offline estimate
        NodeEstimate& e = est_[s];
        ExperienceCorrection ec;
        if (!experience_->condition(x, y, hb * stride_h_ * 2.0 * M_PI / bins_, &ec)) continue;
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
  long h = std::lround(yaw / bw) % pub_b_;
  if (h < 0) h += pub_b_;
  *out = at(static_cast<int>(h), static_cast<int>(r), static_cast<int>(c));
  return true;
}

}  // namespace r2d
