#include "r2d_tte.hpp"

#include <cmath>

namespace r2d {

bool r2d_features(const RigidFeatures& rf, std::array<double, kR2dInputs>* x) {
  if (rf.gp.samples == 0 || !rf.curv_valid) return false;
  for (int a = 0; a < kNumAngles; ++a) {
    (*x)[2 * a] = rf.gp.mean[a];
    (*x)[2 * a + 1] = rf.curv[a];
  }
  return true;
}

R2dTte::R2dTte(const R2dModel& m) : m_(m), ev_(m.posterior) {
  for (int q = 0; q < kR2dOutputs; ++q) noise_[q] = std::exp(m.posterior.params.log_noise[q]);
}

void R2dTte::predict(const RigidFeatures& rf, bool with_var, R2dPrediction* out) {
  std::array<double, kR2dInputs> x;
  out->valid = r2d_features(rf, &x);
  for (int a = 0; a < kNumAngles; ++a) {
    out->rigid[a] = rf.gp.mean[a];
    out->rigid_sd[a] = std::sqrt(rf.gp.var[a] + m_.rigid.params.kernel[a].noise_var);
  }
  if (!out->valid) {
    out->deform = out->rigid;
    out->deform_sd = out->rigid_sd;
    out->p_deform = 0;
    return;
  }
  double xn[kR2dInputs], mean[kR2dOutputs], var[kR2dOutputs];
  for (int d = 0; d < kR2dInputs; ++d) xn[d] = (x[d] - m_.in_mean[d]) / m_.in_std[d];
  ev_.predict(xn, mean, with_var ? var : nullptr);
  for (int a = 0; a < kNumAngles; ++a) {
    out->deform[a] = out->rigid[a] + m_.out_mean[a] + m_.out_std[a] * mean[a];
    out->deform_sd[a] = with_var ? m_.out_std[a] * std::sqrt(var[a] + noise_[a]) : 0;
  }
  const int q = kR2dOutputs - 1;
  const double mu = m_.out_mean[q] + m_.out_std[q] * mean[q];
  out->p_deform = 1.0 / (1.0 + std::exp(-(m_.link_a * mu + m_.link_b)));
}

}  // namespace r2d
