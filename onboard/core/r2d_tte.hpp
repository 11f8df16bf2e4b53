// R2D-TTE at one state: from the rigid prediction (Kin-GP-VE and the
// curvature features) to the configuration the rover will experience on
// terrain that may give way, with its uncertainty and the probability that
// the terrain deforms. The learnt multi-output GP predicts the correction to
// Kin-GP-VE for each angle, so that far from anything seen in training the
// prediction falls back to the rigid one with a wide interval. Fixed
// memory: predict() allocates nothing.
#pragma once

#include <array>
#include <memory>

#include "core/gp/pitc_evaluator.hpp"
#include "core/kinematics/rigid_predictor.hpp"
#include "core/model/r2d_model.hpp"

namespace r2d {

struct R2dPrediction {
  bool valid = false;  // the rigid prediction had lattice data and curvature
  std::array<double, kNumAngles> rigid{}, rigid_sd{};    // Kin-GP-VE
  std::array<double, kNumAngles> deform{}, deform_sd{};  // R2D-TTE, sd of the experienced angle
  double p_deform = 0;                                   // P(|Phi_rigid - Phi| > threshold)
};

// The GP inputs of a state, in kR2dInputNames order; false without them.
bool r2d_features(const RigidFeatures& rf, std::array<double, kR2dInputs>* x);

class R2dTte {
 public:
  explicit R2dTte(const R2dModel& m);
  // with_var false: means and P(deform) only (the sds are left at 0).
  void predict(const RigidFeatures& rf, bool with_var, R2dPrediction* out);
  const R2dModel& model() const { return m_; }
  size_t bytes() const { return ev_.bytes(); }

 private:
  R2dModel m_;
  gp::PitcEvaluator ev_;
  std::array<double, kR2dOutputs> noise_{};  // normalised output noise variances
};

}  // namespace r2d
