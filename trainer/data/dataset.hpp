// The R2D-TTE training set from experienced states: inputs are those of the
// chosen input set (the paper's: Kin-GP-VE's four angles and their
// curvatures at the state's heading bin); targets the experienced angle
// minus Kin-GP-VE's and the deformation label. Exactly repeated inputs (a
// rover standing still) are merged, their targets averaged and the count
// kept so the noise shrinks accordingly. Inputs are scaled robustly
// (median, MAD, asinh: see R2dInputScaling) and then to unit variance;
// targets to zero mean and unit standard deviation.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "core/gp/conv_kernel.hpp"
#include "core/model/r2d_model.hpp"
#include "data/log_states.hpp"

namespace r2d {

// What the deformation output is trained on: the paper's label (what a
// rover can measure: |Kin-GP-VE - experienced| > threshold in some angle)
// or, for a study's diagnosis only, the simulator's truth.
enum class LabelSource { kPaper, kTruth };

struct DatasetOptions {
  R2dInputSet inputs = R2dInputSet::kPaper;
  // Median / MAD / asinh scaling; false: plain mean and standard deviation
  // (what the first models did; kept for the study's ablation).
  bool robust_scaling = true;
  LabelSource label = LabelSource::kPaper;
  double threshold = 0.1;  // rad
  // The smallest noise variance of every output, as a share of its variance
  // (roll and pitch: at least the localisation's attitude variance).
  double noise_floor_share = 0.02;
  // Inputs (by name) made constant: the study's drop-one ablations.
  std::vector<std::string> drop;
};

// A dropped input's scaling maps every value to (almost) 0: the GP and the
// linear mean cannot use what is left, but an order-based learner (trees)
// could, so it reads dropped inputs through this.
constexpr double kDroppedInputScale = 1e12;
inline bool dropped_input(const R2dInputScaling& s) { return s.scale >= kDroppedInputScale; }

struct R2dDataset {
  gp::MoData data;  // inputs as the GP sees them, targets normalised
  std::vector<R2dInputScaling> scaling;
  std::array<double, kR2dOutputs> out_mean{}, out_std{};
  long long states = 0, unique = 0, deformed = 0, without_features = 0;
  // Smallest noise variance each (normalised) output may be fitted with: the
  // localisation's own attitude variance for roll and pitch, a share of the
  // variance for the others. PITC otherwise tends to drive the noise to
  // zero and explain it with its block corrections, which then does not
  // generalise (a known FITC/PITC failure).
  std::array<double, kR2dOutputs> noise_floor{};
  // Which record each row came from (the first, for merged rows), and each
  // record's row (-1: no inputs).
  std::vector<size_t> row_record;
  std::vector<int> record_row;
  // Each row's time (s): its first record's, logs a day apart so that no
  // window of the optimisation subset spans two.
  std::vector<double> row_time;
};

// The raw inputs of one record for an input set (r2d_input_count values);
// false without them (no Kin-GP-VE data or curvature, or an oracle input
// set without simulator truth).
bool record_inputs(const ExperienceRecord& r, R2dInputSet set, double* x);

// The label of one record.
bool deformation_label(const ExperienceRecord& r, LabelSource source, double threshold);

R2dDataset build_dataset(const std::vector<ExperienceRecord>& recs, const DatasetOptions& o);

}  // namespace r2d
