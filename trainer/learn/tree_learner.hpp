// The study's reference learner: gradient-boosted trees (XGBoost's C API,
// Debian's libxgboost) fitted on exactly the rows, inputs, weights and
// normalised targets the R2D-TTE GP is given, one regressor per angle and a
// logistic classifier for the deformation label. It answers "how much of
// what these inputs can explain does R2D-TTE take": trees level off outside
// their data instead of swinging, and need no kernel. The number of
// boosting rounds of each output (0, a constant, included) is chosen on the
// calibration's own held-out folds (whole logs or contiguous stretches), so
// the trees get the same chance to refuse a correction as the GP. Trainer
// only: no model file exists for it and the onboard process cannot run it.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "core/model/r2d_model.hpp"

namespace r2d {

struct TreeBooster;  // one output's trees (tree_learner.cpp)

struct TreeOptions {
  int max_depth = 3;
  double eta = 0.05;
  double subsample = 0.8;
  double min_child_weight = 20;  // in state counts (rows are weighted by their count)
  std::vector<int> rounds = {0, 25, 50, 100, 200, 400};  // candidates, ascending
  int threads = 2;
  unsigned seed = 1;
};

struct TreeFitReport {
  std::array<int, kR2dOutputs> rounds{};  // chosen per output
  // Held-out fold loss of the chosen rounds against the constant (rounds
  // 0): < 1 where the folds say the trees explain something.
  std::array<double, kR2dOutputs> cv_ratio{};
  long long rows = 0;
  double seconds = 0;
};

class TreeModel {
 public:
  // X: rows x D inputs (row-major), y: rows x kR2dOutputs targets, the last
  // a 0/1 label; w: row weights; fold: each row's fold (>= 0).
  // Throws std::runtime_error with XGBoost's message on failure.
  static std::shared_ptr<TreeModel> fit(const std::vector<float>& X, int D,
                                        const std::vector<std::array<double, kR2dOutputs>>& y,
                                        const std::vector<float>& w, const std::vector<int>& fold,
                                        const TreeOptions& o, TreeFitReport* report);
  ~TreeModel();
  TreeModel(const TreeModel&) = delete;
  TreeModel& operator=(const TreeModel&) = delete;

  int inputs() const { return d_; }
  // out: n x kR2dOutputs (the label output a probability).
  void predict(const std::vector<float>& X,
               std::vector<std::array<double, kR2dOutputs>>* out) const;

 private:
  TreeModel() = default;
  int d_ = 0;
  std::array<std::unique_ptr<TreeBooster>, kR2dOutputs> booster_;  // null: the constant alone
  std::array<double, kR2dOutputs> constant_{};
  std::array<int, kR2dOutputs> rounds_{};
};

}  // namespace r2d
