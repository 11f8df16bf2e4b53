// Scoring R2D-TTE against the rigid predictors on a held-out log: per
// angle over rigid and deformable ground, RMSE and 95th percentile of
// DEM-Kin, Kin-GP-VE and R2D-TTE, the reduction R2D-TTE brings, the
// coverage of its 1 and 2 sigma intervals, and the deformation probability's
// AUC and Brier score.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "core/r2d_tte.hpp"
#include "data/log_states.hpp"
#include "eval/rigid_eval.hpp"

namespace r2d {

enum EvalMethod : int { kEvDemKin = 0, kEvKinGpVe = 1, kEvR2dTte = 2, kNumEvalMethods = 3 };

struct R2dEval {
  std::array<std::array<Angles, kNumSplits>, kNumEvalMethods> rmse{}, p95{};
  std::array<Angles, kNumSplits> cover1{}, cover2{};  // R2D-TTE
  std::array<long long, kNumSplits> states{};
  long long without_prediction = 0;
  bool split_by_truth = false;
  // P(deform) against the paper's label (|Kin-GP-VE - experienced| > threshold).
  double auc = NAN, brier = NAN;
  long long positives = 0, negatives = 0;
  // ... and against the simulator's (rigid vs deformed truth), when present.
  double auc_truth = NAN, brier_truth = NAN;
};

// Area under the ROC curve (ties counted half); NAN without both classes.
double roc_auc(const std::vector<double>& score, const std::vector<int>& label);

R2dEval evaluate_r2d(const std::vector<ExperienceRecord>& recs, R2dTte& model, double threshold);
std::string format_r2d_eval(const R2dEval& e);

}  // namespace r2d
