// The R2D-TTE model directory the trainer writes and the rover loads:
//   model.yaml      human-readable: format, version, config hash, dimensions,
//                   feature and output normalisation, the multi-output GP's
//                   hyperparameters, the deformation link, a training summary,
//                   and the checksum of posterior.bin; closed by a checksum line
//   posterior.bin   the PITC posterior in square-root form (Z, w, Luu, LA),
//                   with magic, version, dimensions and a trailing FNV-1a
//   kin_gp_ve.yaml  the rigid-terrain kernel (core/model/kin_gp_ve_file.hpp)
// The directory is written beside its target and renamed into place; an
// existing model is never replaced without force. Loading refuses a missing,
// truncated, corrupt or mismatched file with a ModelError naming it.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "core/config.hpp"
#include "core/gp/conv_kernel.hpp"
#include "core/model/kin_gp_ve_file.hpp"

namespace r2d {

constexpr int kR2dModelFormatVersion = 1;
constexpr int kR2dInputs = 8;   // [phi, phi_curv, theta, theta_curv, a1, a1_curv, a2, a2_curv]
constexpr int kR2dOutputs = 5;  // corrections of roll, pitch, a1, a2; deformation label
extern const std::array<const char*, kR2dInputs> kR2dInputNames;
extern const std::array<const char*, kR2dOutputs> kR2dOutputNames;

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
};

struct R2dModel {
  KinGpVeFile rigid;
  gp::PitcPosterior posterior;
  std::array<double, kR2dInputs> in_mean{}, in_std{};
  std::array<double, kR2dOutputs> out_mean{}, out_std{};
  double deform_threshold = 0.1;  // rad
  // P(deform) = 1 / (1 + exp(-(link_a * mu + link_b))), mu the GP's mean of
  // the deformation label: a logistic (Platt) link fitted on the training set.
  double link_a = 1, link_b = 0;
  uint64_t config_hash = 0;
  R2dTrainingSummary training;
  std::string id;  // hex checksum of posterior.bin: names the model in status
};

// Atomic; refuses to replace an existing directory unless forced. Sets m.id.
void write_r2d_model(const std::string& dir, R2dModel* m, const Config& cfg, bool force);
R2dModel load_r2d_model(const std::string& dir, const Config& cfg);

// The binary block alone (exposed for the corruption tests).
std::string encode_posterior(const gp::PitcPosterior& p);

}  // namespace r2d
