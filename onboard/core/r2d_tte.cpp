#include "r2d_tte.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace r2d {

bool r2d_features(const RigidFeatures& rf, double* x) {
  if (rf.gp.samples == 0 || !rf.curv_valid) return false;
  for (int a = 0; a < kNumAngles; ++a) {
    x[2 * a] = rf.gp.mean[a];
    x[2 * a + 1] = rf.curv[a];
  }
  return true;
}

bool onboard_features(const RigidFeatures& rf, R2dInputSet set, double* x) {
  if (!r2d_features(rf, x)) return false;
  if (set == R2dInputSet::kPaper) return true;
  if (set == R2dInputSet::kAppearance) {
    if (!rf.appearance_valid) return false;
    for (int k = 0; k < kAppearanceDescriptors; ++k) x[kR2dPaperInputs + k] = rf.appearance[k];
    return true;
  }
  if (set != R2dInputSet::kExtended || !rf.terrain_valid) return false;
  for (int k = 0; k < kTerrainDescriptors; ++k) x[kR2dPaperInputs + k] = rf.terrain[k];
  return true;
}

R2dTte::R2dTte(const R2dModel& m) : m_(m), ev_(m.posterior) {
  if (m_.input_count() != ev_.inputs() || m_.input_count() > kR2dMaxInputs)
    throw std::invalid_argument("R2dTte: the model's input scaling and posterior disagree");
  for (int q = 0; q < kR2dOutputs; ++q) noise_[q] = std::exp(m.posterior.params.log_noise[q]);
  for (int a = 0; a < kNumAngles; ++a)
    prior_var_[a] = m_.out_std[a] * m_.out_std[a] * (m.posterior.params.prior_var(a) + noise_[a]);
  for (const R2dAngleCalibration& c : m_.calibration) needs_var_ = needs_var_ || c.bins > 1;
}

void R2dTte::rigid_part(const RigidFeatures& rf, R2dPrediction* out) const {
  for (int a = 0; a < kNumAngles; ++a) {
    out->rigid[a] = rf.gp.mean[a];
    out->rigid_sd[a] = std::sqrt(rigid_var(m_.rigid.params.kernel[a], rf, a));
  }
}

void R2dTte::predict(const RigidFeatures& rf, bool with_var, R2dPrediction* out) {
  double x[kR2dMaxInputs];
  out->valid = r2d_input_set_onboard(m_.inputs) && onboard_features(rf, m_.inputs, x);
  if (!out->valid) {
    rigid_part(rf, out);
    out->deform = out->rigid;
    out->deform_sd = out->rigid_sd;
    out->p_deform = 0;
    out->coverage = 0;
    return;
  }
  predict_inputs(x, rf, with_var, out);
}

void R2dTte::predict_inputs(const double* x, const RigidFeatures& rf, bool with_var,
                            R2dPrediction* out) {
  rigid_part(rf, out);
  out->valid = true;
  R2dGpOutputs g;
  gp_outputs(x, with_var, &g);
  calibrate(g, with_var, out);
}

void R2dTte::gp_outputs(const double* x, bool with_var, R2dGpOutputs* out) {
  with_var = with_var || needs_var_;
  out->has_var = with_var;
  const int D = m_.input_count();
  double u[kR2dMaxInputs], mean[kR2dOutputs], var[kR2dOutputs];
  double excess = 0;
  bool finite = true;
  for (int d = 0; d < D; ++d) {
    const R2dInputScaling& s = m_.scaling[d];
    u[d] = s.to_gp(x[d]);
    finite &= std::isfinite(u[d]);
    excess = std::max(excess, std::max(u[d] - s.hi, s.lo - u[d]));
  }
  if (!finite) {
    // As far from training as an input can be: nothing for the GP to say.
    out->excess = INFINITY;
    for (int a = 0; a < kNumAngles; ++a) {
      out->corr_linear[a] = 0;
      out->corr[a] = 0;
      out->corr_var[a] = with_var ? prior_var_[a] : 0;
    }
    out->label_linear = 0;
    out->label = 0;
    return;
  }
  out->excess = excess;
  ev_.predict(u, mean, with_var ? var : nullptr);
  double lin[kR2dOutputs] = {};
  if (!m_.linear.empty()) {
    for (int q = 0; q < kR2dOutputs; ++q) {
      const double* b = &m_.linear[static_cast<size_t>(q) * (D + 1)];
      double v = b[0];
      for (int d = 0; d < D; ++d) v += b[1 + d] * u[d];
      lin[q] = v;
    }
  }
  for (int a = 0; a < kNumAngles; ++a) {
    out->corr_linear[a] = m_.out_mean[a] + m_.out_std[a] * lin[a];
    out->corr[a] = m_.out_std[a] * mean[a];
    out->corr_var[a] = with_var ? m_.out_std[a] * m_.out_std[a] * (var[a] + noise_[a]) : 0;
  }
  const int q = kR2dOutputs - 1;
  out->label_linear = m_.out_mean[q] + m_.out_std[q] * lin[q];
  out->label = m_.out_std[q] * mean[q];
}

double R2dTte::confidence(const R2dGpOutputs& g, int a) const {
  if (!g.has_var) return 1;
  return std::clamp(g.corr_var[a] / prior_var_[a], 0.0, 1.0);
}

void R2dTte::calibrate(const R2dGpOutputs& g, bool with_var, R2dPrediction* out) const {
  const R2dFallback& fb = m_.fallback;
  double w = 1;
  if (fb.enabled && g.excess > 0)
    w = std::isfinite(g.excess) ? std::exp(-0.5 * (g.excess / fb.width) * (g.excess / fb.width))
                                : 0;
  const double p_model =
      1.0 /
      (1.0 + std::exp(-(m_.link_a_linear * g.label_linear + m_.link_a * g.label + m_.link_b)));
  const double p = w * p_model + (1 - w) * fb.base_rate;
  out->p_deform = p;
  out->coverage = w;
  for (int a = 0; a < kNumAngles; ++a) {
    const R2dAngleCalibration& c = m_.calibration[a];
    const int b = c.bin_of(confidence(g, a));
    const double corr = c.shrink_linear[b] * g.corr_linear[a] + c.shrink[b] * g.corr[a];
    out->deform[a] = w > 0 ? out->rigid[a] + w * corr : out->rigid[a];
    if (!with_var) {
      out->deform_sd[a] = 0;
      continue;
    }
    const double s2 = out->rigid_sd[a] * out->rigid_sd[a];
    const double near = c.gp * g.corr_var[a] + c.rigid * s2 + c.deform * p + c.floor;
    double var = near;
    if (w <= 0) {
      const double e = std::isfinite(g.excess) ? g.excess : 1e3;
      var = (c.gp * prior_var_[a] + c.rigid * s2 + c.deform + c.floor) * (1 + e) * (1 + e);
    } else if (w < 1) {
      // Towards the widest the calibration can say, widened with the distance
      // outside; plus the spread between the two means a mixture has.
      const double e = std::isfinite(g.excess) ? g.excess : 1e3;
      const double far =
          (c.gp * prior_var_[a] + c.rigid * s2 + c.deform + c.floor) * (1 + e) * (1 + e);
      var = w * near + (1 - w) * far + w * (1 - w) * corr * corr;
    }
    out->deform_sd[a] = std::sqrt(std::max(var, 0.0));
  }
}

}  // namespace r2d
