// The R2D-TTE training set from experienced states: inputs are Kin-GP-VE's
// four angles and their curvatures at the state (at its heading bin);
// targets the experienced angle minus Kin-GP-VE's and the deformation label
// (|Phi_rigid - Phi_experienced| > threshold in any angle). Exactly repeated
// inputs (a rover standing still) are merged, their targets averaged and the
// count kept so the noise shrinks accordingly. Inputs and targets are
// normalised to zero mean and unit standard deviation.
#pragma once

#include <array>
#include <vector>

#include "core/gp/conv_kernel.hpp"
#include "core/model/r2d_model.hpp"
#include "experience.hpp"

namespace r2d {

struct R2dDataset {
  gp::MoData data;  // normalised
  std::array<double, kR2dInputs> in_mean{}, in_std{};
  std::array<double, kR2dOutputs> out_mean{}, out_std{};
  long long states = 0, unique = 0, deformed = 0, without_features = 0;
  // Smallest noise variance each (normalised) output may be fitted with: the
  // localisation's own attitude variance for roll and pitch, a share of the
  // variance for the others. PITC otherwise tends to drive the noise to
  // zero and explain it with its block corrections, which then does not
  // generalise (a known FITC/PITC failure).
  std::array<double, kR2dOutputs> noise_floor{};
};

// The label of one record (the paper's, on Kin-GP-VE).
bool deformation_label(const ExperienceRecord& r, double threshold);

R2dDataset build_dataset(const std::vector<ExperienceRecord>& recs, double threshold);

}  // namespace r2d
