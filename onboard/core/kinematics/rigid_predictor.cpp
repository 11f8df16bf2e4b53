#include "rigid_predictor.hpp"

#include <cmath>

#include "core/kinematics/curvature.hpp"

namespace r2d {

RigidPredictor::RigidPredictor(const Config& cfg, const std::optional<KinGpVeParams>& gp)
    : dem_(cfg.rover, cfg.map.resolution),
      terrain_(cfg.rover, cfg.map.resolution),
      res_(cfg.map.resolution),
      bin_w_(2.0 * M_PI / cfg.heading_bins),
      bins_(cfg.heading_bins) {
  if (!gp) return;
  gp_ = std::make_unique<KinGpVe>(*gp, res_, bins_, 0);  // predict() only: no weight patterns
  hc_ = gp->half_cells;
  hb_ = gp->half_headings;
  side_ = 2 * hc_ + 3;
  const size_t u = static_cast<size_t>(side_) * side_ * (2 * hb_ + 1);
  val_.resize(kNumAngles * u);
  ok_.resize(u);
  y_.resize(static_cast<size_t>(kNumAngles) * gp_->window());
  known_.resize(gp_->window());
}

int RigidPredictor::bin_of(double yaw) const {
  const long b = std::lround(yaw / bin_w_) % bins_;
  return static_cast<int>(b < 0 ? b + bins_ : b);
}

void RigidPredictor::at(const ElevationGrid& grid, double x, double y, double yaw,
                        RigidFeatures* out) {
  out->dem = dem_.at(grid, x, y, yaw);
  if (out->dem.valid) dem_.propagate(&out->dem);
  out->gx = grid.gx_of(x);
  out->gy = grid.gy_of(y);
  out->bin = bin_of(yaw);
  out->curv_valid = false;
  out->gp = GpPrediction{};
  out->terrain_valid = terrain_.at(grid, x, y, out->terrain.data());
  out->grad2 = {};
  if (!gp_) {
    // The first pass (no kernel yet) still needs the field's gradient for
    // the σ model: the four cells beside the node.
    double v[kNumAngles][4];
    bool ok[4];
    for (int i = 0; i < 4; ++i) {
      const DemKinResult n = dem_.at(
          grid, (static_cast<double>(out->gx + kBesideNode[i][0]) + 0.5) * res_,
          (static_cast<double>(out->gy + kBesideNode[i][1]) + 0.5) * res_, out->bin * bin_w_);
      ok[i] = n.valid;
      const auto a4 = angles_of(n);
      for (int a = 0; a < kNumAngles; ++a) v[a][i] = a4[a];
    }
    for (int a = 0; a < kNumAngles; ++a) out->grad2[a] = field_grad2(v[a], ok, res_);
    return;
  }
  // DEM-Kin on the union of the windows of the 3 x 3 nodes around the state.
  const int half = hc_ + 1;
  const size_t u = ok_.size();
  auto uidx = [&](int dc, int dr, int db) {
    return (static_cast<size_t>(db + hb_) * side_ + (dr + half)) * side_ + (dc + half);
  };
  for (int db = -hb_; db <= hb_; ++db) {
    const double node_yaw = (out->bin + db) * bin_w_;
    for (int dr = -half; dr <= half; ++dr) {
      for (int dc = -half; dc <= half; ++dc) {
        const double nx = (static_cast<double>(out->gx + dc) + 0.5) * res_;
        const double ny = (static_cast<double>(out->gy + dr) + 0.5) * res_;
        const DemKinResult d = dem_.at(grid, nx, ny, node_yaw);
        const size_t i = uidx(dc, dr, db);
        ok_[i] = d.valid ? 1 : 0;
        const auto a4 = angles_of(d);
        for (int a = 0; a < kNumAngles; ++a) val_[a * u + i] = a4[a];
      }
    }
  }
  {
    size_t beside[4];
    bool ok[4];
    for (int i = 0; i < 4; ++i) {
      beside[i] = uidx(kBesideNode[i][0], kBesideNode[i][1], 0);
      ok[i] = ok_[beside[i]] != 0;
    }
    for (int a = 0; a < kNumAngles; ++a) {
      double v[4];
      for (int i = 0; i < 4; ++i) v[i] = val_[a * u + beside[i]];
      out->grad2[a] = field_grad2(v, ok, res_);
    }
  }
  const int n = gp_->window();
  auto gather = [&](int cdc, int cdr) {
    for (int k = 0; k < n; ++k) {
      const KinGpVe::Offset& o = gp_->offsets()[k];
      const size_t i = uidx(cdc + o.dc, cdr + o.dr, o.db);
      known_[k] = ok_[i];
      for (int a = 0; a < kNumAngles; ++a) y_[static_cast<size_t>(a) * n + k] = val_[a * u + i];
    }
  };
  // The state itself, displaced from its node's centre.
  gather(0, 0);
  const double qx = x - (static_cast<double>(out->gx) + 0.5) * res_;
  const double qy = y - (static_cast<double>(out->gy) + 0.5) * res_;
  const double qyaw = std::remainder(yaw - out->bin * bin_w_, 2.0 * M_PI);
  gp_->predict(y_.data(), known_.data(), qx, qy, qyaw, true, &out->gp);
  // The 3 x 3 node means (rows along y), then their curvature per angle.
  double z[kNumAngles][3][3];
  bool all = true;
  GpPrediction p;
  for (int dr = -1; dr <= 1; ++dr) {
    for (int dc = -1; dc <= 1; ++dc) {
      gather(dc, dr);
      gp_->predict(y_.data(), known_.data(), 0, 0, 0, false, &p);
      all &= p.samples > 0;
      for (int a = 0; a < kNumAngles; ++a) z[a][dr + 1][dc + 1] = p.mean[a];
    }
  }
  if (!all) return;
  for (int a = 0; a < kNumAngles; ++a) out->curv[a] = curvature_3x3(z[a]).combined;
  out->curv_valid = true;
}

}  // namespace r2d
