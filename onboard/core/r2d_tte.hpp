// R2D-TTE at one state: from the rigid prediction (Kin-GP-VE and the
// curvature features) to the configuration the rover will experience on
// terrain that may give way, with its uncertainty and the probability that
// the terrain deforms. The learnt multi-output GP predicts the correction to
// Kin-GP-VE for each angle; the model's calibration (fitted on training
// states held out of the fit) shrinks that correction by what it was worth
// out of sample and sets sigma from the GP's variance, Kin-GP-VE's and
// P(deform); outside the range training covered the prediction falls back
// towards Kin-GP-VE with a widened sigma. Fixed memory: predict() allocates
// nothing.
#pragma once

#include <array>
#include <memory>

#include "core/gp/pitc_evaluator.hpp"
#include "core/kinematics/rigid_predictor.hpp"
#include "core/kinematics/terrain_descriptors.hpp"
#include "core/model/r2d_model.hpp"

namespace r2d {

struct R2dPrediction {
  bool valid = false;  // the rigid prediction had lattice data and curvature
  std::array<double, kNumAngles> rigid{}, rigid_sd{};    // Kin-GP-VE
  std::array<double, kNumAngles> deform{}, deform_sd{};  // R2D-TTE, sd of the experienced angle
  double p_deform = 0;                                   // P(|Phi_rigid - Phi| > threshold)
  double coverage = 1;  // fallback weight: 1 inside what training covered, towards 0 outside
};

// The model's own outputs at one input, before calibration: each angle's
// correction (rad) as its linear part (with the mean correction) and its GP
// part, the GP's predictive variance (rad^2, noise included), the
// deformation label's mean (both parts), and the largest excess of an input
// beyond the training range (normalised units; 0 inside). has_var: the
// variances were computed (asked for, or the calibration's shares need them).
struct R2dGpOutputs {
  std::array<double, kNumAngles> corr_linear{}, corr{}, corr_var{};
  bool has_var = false;
  double label_linear = 0, label = 0;
  double excess = 0;
};

// The paper's inputs of a state (kR2dPaperInputs, in the order the input
// set names them); false without them.
bool r2d_features(const RigidFeatures& rf, double* x);
// The inputs of an input set computed from a state's features (paper,
// extended, appearance); false without them.
bool onboard_features(const RigidFeatures& rf, R2dInputSet set, double* x);
// The most inputs a set the onboard region computes has (paper, extended).
constexpr int kR2dMaxOnboardInputs = kR2dPaperInputs + kTerrainDescriptors;

class R2dTte {
 public:
  explicit R2dTte(const R2dModel& m);
  // Onboard: the paper's inputs from the rigid features. with_var false:
  // means and P(deform) only (the sds are left at 0). Requires a model of
  // an onboard input set.
  void predict(const RigidFeatures& rf, bool with_var, R2dPrediction* out);
  // Any input set: x holds the model's raw inputs (input_count()).
  void predict_inputs(const double* x, const RigidFeatures& rf, bool with_var, R2dPrediction* out);
  // The uncalibrated GP at raw inputs x (for fitting the calibration).
  void gp_outputs(const double* x, bool with_var, R2dGpOutputs* out);
  // The calibrated prediction from the GP's outputs and Kin-GP-VE's.
  void calibrate(const R2dGpOutputs& g, bool with_var, R2dPrediction* out) const;
  // The GP's confidence in angle a's correction: its predictive variance
  // over its prior variance, in [0, 1] (1 without variances). The
  // calibration's shares are per bin of it.
  double confidence(const R2dGpOutputs& g, int a) const;
  // The GP's prior variance of angle a's correction, noise included (rad^2).
  double prior_var(int a) const { return prior_var_[a]; }

  const R2dModel& model() const { return m_; }
  size_t bytes() const { return ev_.bytes(); }

 private:
  void rigid_part(const RigidFeatures& rf, R2dPrediction* out) const;

  R2dModel m_;
  gp::PitcEvaluator ev_;
  std::array<double, kR2dOutputs> noise_{};     // normalised output noise variances
  std::array<double, kNumAngles> prior_var_{};  // the GP's prior variance of each correction, rad^2
  bool needs_var_ = false;                      // some angle's shares are by confidence
};

}  // namespace r2d
