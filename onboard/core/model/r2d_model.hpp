// The R2D-TTE model directory the trainer writes and the rover loads:
//   model.yaml      human-readable: format, version, config hash, the input
//                   set and how each input is scaled, the multi-output GP's
//                   hyperparameters, the deformation link, the calibration of
//                   each angle's correction and sigma, the fallback, a
//                   training summary, and the checksum of posterior.bin;
//                   closed by a checksum line
//   posterior.bin   the PITC posterior in square-root form (Z, w, Luu, LA),
//                   with magic, version, dimensions and a trailing FNV-1a
//   kin_gp_ve.yaml  the rigid-terrain kernel (core/model/kin_gp_ve_file.hpp)
// The directory is written beside its target and renamed into place; an
// existing model is never replaced without force. Loading refuses a missing,
// truncated, corrupt or mismatched file with a ModelError naming it.
#pragma once

#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "core/config.hpp"
#include "core/experience/appearance_memory.hpp"
#include "core/experience/experience_kernel.hpp"
#include "core/gp/conv_kernel.hpp"
#include "core/model/kin_gp_ve_file.hpp"
#include "core/model/r2d_bounds.hpp"

namespace r2d {

// 2: input sets, robust input scaling, calibration and fallback.
// 3: the extended input set and the experience kernel.
// 4: each angle's shares by the GP's confidence at the state (bins of its
//    relative variance); a format-3 model still loads, with one bin.
// 5: the appearance experience kernel (absent before: none learnt).
// 6: the bounds' split-conformal multipliers (before: the normal
//    distribution's, uncalibrated).
constexpr int kR2dModelFormatVersion = 6;
constexpr int kR2dOldestModelFormatVersion = 3;
constexpr int kR2dOutputs = 5;      // corrections of roll, pitch, a1, a2; deformation label
constexpr int kR2dPaperInputs = 8;  // [phi, phi_curv, theta, theta_curv, a1, a1_curv, a2, a2_curv]
constexpr int kR2dMaxInputs = 24;   // the largest input set
extern const std::array<const char*, kR2dOutputs> kR2dOutputNames;

// What a model's GP sees.
//  kPaper:    the paper's Eq. 13: each Kin-GP-VE angle and its curvature.
//  kExtended: the paper's inputs plus the terrain descriptors at the state
//             (core/kinematics/terrain_descriptors.hpp).
//  kOracle:   the paper's inputs plus the simulator's truth under the wheels
//             (the six sinkages, the share of wheels on loose sand and on
//             unstable rock): a ceiling for what is learnable at all. Only
//             the trainer can compute it; r2d-onboard refuses such a model.
//  kAppearance: the paper's inputs plus the appearance descriptors at the
//             state (core/appearance/appearance_descriptors.hpp): colour
//             and grain under each side's wheels and the chassis, from the
//             mapper's colour (trainer and onboard region alike).
enum class R2dInputSet : int { kPaper = 0, kOracle = 1, kExtended = 2, kAppearance = 3 };
int r2d_input_count(R2dInputSet s);
const char* r2d_input_name(R2dInputSet s, int d);
const char* r2d_input_set_name(R2dInputSet s);
// false for an unknown name.
bool parse_r2d_input_set(const std::string& name, R2dInputSet* out);
// Whether r2d-onboard can compute the inputs (from its map).
inline bool r2d_input_set_onboard(R2dInputSet s) { return s != R2dInputSet::kOracle; }
// Why r2d-onboard cannot compute a set's inputs ("" when it can).
const char* r2d_input_set_not_onboard(R2dInputSet s);

// How one raw input becomes what the GP sees: z = (x - center) / scale,
// squashed z = asinh(z) when `squash` (heavy-tailed inputs: rocks make the
// bogie angles and curvatures long-tailed, and a linear scale lets a few
// states set the length scales), then u = (z - mean) / sd. [lo, hi] is
// the range of u the training inputs covered (their 0.5 % and 99.5 %
// quantiles): beyond it the model falls back (R2dFallback).
struct R2dInputScaling {
  double center = 0, scale = 1;
  bool squash = false;
  double mean = 0, sd = 1;
  double lo = -3, hi = 3;
  double to_gp(double x) const {
    double z = (x - center) / scale;
    if (squash) z = std::asinh(z);
    return (z - mean) / sd;
  }
};

// How one angle's correction and sigma are applied, fitted on predictions
// for training states held out of the fit (cross-validation folds):
//   mean = Kin-GP-VE + shrink_linear[b] * linear part + shrink[b] * GP part
//   var  = gp * v + rigid * s_rigid^2 + deform * P(deform) + floor
// with v the GP's predictive variance of the correction and s_rigid
// Kin-GP-VE's predictive sigma (rad, rad^2). The shares depend on the state:
// b is the bin of the GP's confidence there, rho = v / v_prior in (0, 1]
// (small near what training covered, 1 where the GP knows nothing), so
// that a correction which holds near the training ground and not away from
// it is kept only where it holds (bin b: edge[b-1] < rho <= edge[b]). The
// identity (one bin, shares 1, gp 1, the rest 0) is the uncalibrated model.
constexpr int kR2dMaxShareBins = 3;
struct R2dAngleCalibration {
  int bins = 1;
  std::array<double, kR2dMaxShareBins - 1> edge{};
  std::array<double, kR2dMaxShareBins> shrink{1, 1, 1}, shrink_linear{1, 1, 1};
  double gp = 1, rigid = 0, deform = 0, floor = 0;
  int bin_of(double rho) const {
    int b = 0;
    while (b + 1 < bins && rho > edge[b]) ++b;
    return b;
  }
};

// Do no harm outside what training covered: with e the largest excess of
// any input beyond its [lo, hi] (in u units), the correction is weighted by
// w = exp(-e^2 / (2 width^2)) and the variance moves towards the widest the
// calibration can give (GP variance at its prior, P(deform) = 1) times
// (1 + e)^2; P(deform) moves towards the training base rate.
struct R2dFallback {
  bool enabled = true;
  double width = 0.5;
  double base_rate = 0;
};

struct R2dTrainingSummary {
  std::vector<std::string> logs;
  long long states = 0;         // experienced states paired with a prediction
  long long unique_inputs = 0;  // after merging duplicates
  long long deformed = 0;       // labelled 1 (|Phi_rigid - Phi_experienced| > threshold)
  long long optimised_on = 0;   // inputs the hyperparameters were fitted on
  double lml_per_point = 0;     // at the optimum, on those
  double fit_seconds = 0;
  int restarts = 0;
  unsigned seed = 0;
  int folds = 0;                // cross-validation folds behind the calibration
  std::string label = "paper";  // what the deformation output was trained on
};

struct R2dModel {
  KinGpVeFile rigid;
  gp::PitcPosterior posterior;
  R2dInputSet inputs = R2dInputSet::kPaper;
  std::vector<R2dInputScaling> scaling;  // one per input
  std::array<double, kR2dOutputs> out_mean{}, out_std{};
  // Each output's mean is a linear function of the GP's inputs plus the GP
  // (basis functions, Rasmussen & Williams 2.7): the linear part carries
  // what holds across areas, and the GP is fitted to what it leaves.
  // Normalised output units; per output an intercept then D slopes,
  // [q * (D + 1) + k]. Empty: no linear part.
  std::vector<double> linear;
  double deform_threshold = 0.1;  // rad
  // P(deform) = 1 / (1 + exp(-(link_a_linear * mu_linear + link_a * mu_gp +
  // link_b))), the two parts of the model's mean of the deformation label: a
  // logistic (Platt) link fitted on held-out folds.
  double link_a = 1, link_b = 0, link_a_linear = 1;
  std::array<R2dAngleCalibration, 4> calibration{};
  R2dFallback fallback;
  // The multipliers of sigma that make conservative bounds, calibrated on
  // the same held-out folds (core/model/r2d_bounds.hpp).
  R2dBounds bounds = R2dBounds::normal();
  // The kernel of the rover's own experience (core/experience), learnt
  // from the training logs' held-out residuals; absent without folds.
  bool has_experience = false;
  ExperienceKernel experience;
  // The prior of the rover's experience in appearance space
  // (core/experience/appearance_memory.hpp), learnt from the training
  // logs' colour and held-out residuals; absent without colour or folds.
  bool has_appearance_experience = false;
  AppearanceKernel appearance_experience;
  uint64_t config_hash = 0;
  R2dTrainingSummary training;
  std::string id;  // hex checksum of posterior.bin: names the model in status

  int input_count() const { return static_cast<int>(scaling.size()); }
};

// The appearance experience's store shape from the configuration, and
// whether the rover learns and uses it: the model learnt its kernel, the
// configuration asks for it (experience.appearance) and has colour.
AppearanceSpec appearance_spec(const Config& cfg);
bool uses_appearance_experience(const Config& cfg, const R2dModel& model);

// Atomic; refuses to replace an existing directory unless forced. Sets m.id.
void write_r2d_model(const std::string& dir, R2dModel* m, const Config& cfg, bool force);
// for_onboard: refuse a model whose inputs only the trainer can compute.
R2dModel load_r2d_model(const std::string& dir, const Config& cfg, bool for_onboard = true);

// The binary block alone (exposed for the corruption tests).
std::string encode_posterior(const gp::PitcPosterior& p);

}  // namespace r2d
