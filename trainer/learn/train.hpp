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
#include "learn/appearance_experience.hpp"
#include "learn/calibration.hpp"
#include "learn/experience_learning.hpp"
#include "learn/fit.hpp"
#include "learn/input_selection.hpp"
#include "learn/tree_learner.hpp"

namespace r2d {

// What learns the correction: the R2D-TTE GP (the product) or the study's
// reference trees (trainer only).
enum class Learner { kGp, kTrees };

// Which inputs each output's correction may use: all, or chosen on the
// held-out folds (input_selection.hpp) per output by a greedy search and
// held per output by the fit's mask (kGreedy), or those choices pooled and
// the other inputs dropped from the data for every output (kUnion).
enum class InputChoice { kAll, kGreedy, kUnion };

struct TrainSpec {
  Learner learner = Learner::kGp;
  R2dFitOptions fit;
  TreeOptions trees;
  DatasetOptions data;
  CalibrationOptions calibration;
  // Each output's inputs chosen on the calibration's held-out folds before
  // the fit (input_selection.hpp); false: every output on every input.
  InputChoice select_inputs = InputChoice::kAll;
  InputSelectionOptions selection;
  // The rover's experience layer (the configuration's), for the shares of
  // the experience kernel: replayed on the training logs as onboard.
  ExperienceSpec experience;
  double layer_side = 12.8;         // m, the elevation grid's side
  double experience_horizon = 1.0;  // m of path between experience and prediction
  // The experience store keyed by appearance (learnt when the training
  // states carry appearance descriptors).
  AppearanceSpec appearance;
};

struct TrainedModel {
  R2dModel model;
  R2dDataset ds;
  R2dFitReport fit;
  InputSelectionReport selection;    // empty without spec.select_inputs
  std::vector<uint8_t> input_mask;   // outputs x inputs (empty: all)
  std::vector<std::string> dropped;  // inputs the data held constant (kUnion's too)
  CalibrationReport calibration;
  ExperienceLearnReport experience;
  ExperienceShareReport experience_shares;
  bool appearance_learnt = false;
  std::string appearance_note;  // why not, when not
  AppearanceLearnReport appearance;
};

// What a model says of its inputs and data, whatever learns on them: the
// rigid stage, the input set and its scaling, the output normalisation, the
// label's threshold, and the training summary's logs and counts.
void describe_inputs(R2dModel* m, const R2dDataset& ds, const KinGpVeFile& rigid,
                     const TrainSpec& spec, const std::vector<std::string>& logs);

// Each output's inputs (outputs x inputs mask), chosen on the calibration's
// folds of the training states before the fit (input_selection.hpp).
std::vector<uint8_t> choose_inputs(const R2dDataset& ds, const std::vector<ExperienceRecord>& recs,
                                   const TrainSpec& spec, const std::vector<std::string>& logs,
                                   const std::vector<std::string>& input_names,
                                   InputSelectionReport* report, const FitProgress& progress);

// recs: experienced states with Kin-GP-VE features (collected with `rigid`'s
// kernel); logs: their names (record log_index), recorded in the model.
// Throws std::runtime_error when there is too little to fit.
TrainedModel train_r2d(const std::vector<ExperienceRecord>& recs, const KinGpVeFile& rigid,
                       const TrainSpec& spec, const std::vector<std::string>& logs,
                       const FitProgress& progress);

}  // namespace r2d
