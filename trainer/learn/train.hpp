// One R2D-TTE model from experienced states, as `r2d-train fit` and every
// row of `r2d-train study` make it: the dataset of the chosen input set,
// the multi-output GP (fit.hpp), then its calibration and fallback from
// held-out folds of the same states (calibration.hpp).
#pragma once

#include <string>
#include <vector>

#include "core/model/kin_gp_ve_file.hpp"
#include "core/model/r2d_model.hpp"
#include "data/dataset.hpp"
#include "learn/calibration.hpp"
#include "learn/experience_learning.hpp"
#include "learn/fit.hpp"
#include "learn/tree_learner.hpp"

namespace r2d {

// What learns the correction: the R2D-TTE GP (the product) or the study's
// reference trees (trainer only).
enum class Learner { kGp, kTrees };

struct TrainSpec {
  Learner learner = Learner::kGp;
  R2dFitOptions fit;
  TreeOptions trees;
  DatasetOptions data;
  CalibrationOptions calibration;
  // The rover's experience layer (the configuration's), for the shares of
  // the experience kernel: replayed on the training logs as onboard.
  ExperienceSpec experience;
  double layer_side = 12.8;         // m, the elevation grid's side
  double experience_horizon = 1.0;  // m of path between experience and prediction
};

struct TrainedModel {
  R2dModel model;
  R2dDataset ds;
  R2dFitReport fit;
  CalibrationReport calibration;
  ExperienceLearnReport experience;
  ExperienceShareReport experience_shares;
};

// What a model says of its inputs and data, whatever learns on them: the
// rigid stage, the input set and its scaling, the output normalisation, the
// label's threshold, and the training summary's logs and counts.
void describe_inputs(R2dModel* m, const R2dDataset& ds, const KinGpVeFile& rigid,
                     const TrainSpec& spec, const std::vector<std::string>& logs);

// recs: experienced states with Kin-GP-VE features (collected with `rigid`'s
// kernel); logs: their names (record log_index), recorded in the model.
// Throws std::runtime_error when there is too little to fit.
TrainedModel train_r2d(const std::vector<ExperienceRecord>& recs, const KinGpVeFile& rigid,
                       const TrainSpec& spec, const std::vector<std::string>& logs,
                       const FitProgress& progress);

}  // namespace r2d
