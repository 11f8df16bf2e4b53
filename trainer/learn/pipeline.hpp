// The one training pipeline behind `r2d-train fit`, every row of `r2d-train
// study` and its sensitivity sets: experienced states from the logs through
// the rover's own path, the Kin-GP-VE kernel learnt from them, the states
// again with that kernel's features, then a row's learner on them
// (train_row: the R2D-TTE GP, or the study's reference trees). Two rows
// differ only by their TrainSpec.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/config.hpp"
#include "core/model/kin_gp_ve_file.hpp"
#include "data/log_states.hpp"
#include "data/state_table.hpp"
#include "learn/kernel_learning.hpp"
#include "learn/train.hpp"
#include "learn/tree_learner.hpp"

namespace r2d {

struct CollectOptions {
  int stride = 1;
  bool freeze_tracks = true;
  Progress progress;  // per-log progress lines (may be empty)
  Progress warn;      // a log read only in part (may be empty)
};

// States of `logs` (log_index from first_index on); gp: the Kin-GP-VE
// kernel, or none for DEM-Kin only. `stage` prefixes the progress lines.
std::vector<ExperienceRecord> collect_logs(const Config& cfg,
                                           const std::optional<KinGpVeParams>& gp,
                                           const std::vector<std::string>& logs, int first_index,
                                           const CollectOptions& o, const char* stage);

// One log's states per entry of `logs`.
std::vector<std::vector<ExperienceRecord>> split_by_log(const std::vector<ExperienceRecord>& all,
                                                        int first_index, size_t logs);

// The kernel file of a learnt kernel: parameters, the config it belongs to,
// what it was learnt from.
KinGpVeFile kernel_file(const Config& cfg, const KinGpVeParams& p, const KinGpVeLearnReport& rep,
                        const std::vector<std::string>& logs);

// Stage 1: DEM-Kin states of `logs`, the kernel learnt from them.
KinGpVeFile learn_kernel(const Config& cfg, const std::vector<std::string>& logs,
                         const CollectOptions& o, unsigned seed, KinGpVeLearnReport* report);

// Stages 1 and 2 for a training set and its held-out logs.
struct TrainingData {
  std::vector<std::string> train_logs, eval_logs;
  KinGpVeFile kernel;
  KinGpVeLearnReport kernel_report;
  std::vector<ExperienceRecord> train;              // log_index 0..
  std::vector<std::vector<ExperienceRecord>> eval;  // per held-out log
  double kernel_seconds = 0, features_seconds = 0;
};
TrainingData prepare_training(const Config& cfg, const std::vector<std::string>& train_logs,
                              const std::vector<std::string>& eval_logs, const CollectOptions& o,
                              unsigned seed);

// Stage 3: the row's learner on the training states. For the GP, gp.model
// is the R2D-TTE model (calibrated); for the trees, `trees` holds them and
// gp.model only what their predictions need (inputs, their scaling, the
// output normalisation, the rigid stage) beside the dataset in gp.ds.
struct RowModel {
  TrainedModel gp;                   // Learner::kGp
  std::shared_ptr<TreeModel> trees;  // Learner::kTrees
  TreeFitReport tree_report;
};
RowModel train_row(const TrainingData& d, const TrainSpec& spec, const Progress& progress);

// A row's predictions for held-out states in the R2D-TTE columns (DEM-Kin
// and Kin-GP-VE beside them as in predict_states): the GP model's, or with
// `trees` theirs (`model` then gives the inputs and their scaling).
std::vector<StatePrediction> predict_row(const R2dModel& model, const TreeModel* trees,
                                         const std::vector<ExperienceRecord>& recs,
                                         const KinGpVeParams& rigid);

}  // namespace r2d
