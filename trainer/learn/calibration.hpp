// What the learnt correction is worth on ground it has not seen, measured
// on the training logs themselves: the rows are split into folds (whole
// logs when there are enough, otherwise contiguous stretches of each log,
// which in a traverse of several areas are mostly whole areas); each fold
// is predicted by a posterior built without it (same hyperparameters and
// inducing inputs as the full fit). From those held-out predictions:
//  - the deformation link (Platt) - fitted in sample it is overconfident,
//    since a GP's mean at its own training inputs is close to the labels;
//  - per angle and per bin of the GP's confidence at the state (its
//    variance over its prior), the share of the correction's linear part
//    and of its GP part that held up (least squares in [0, 1]^2, on every
//    fold: the smallest share any fold supports) - so a correction that
//    holds near the training ground and not away from it is kept state by
//    state, not withdrawn for the whole angle - and a variance model
//    var = gp * v + rigid * s_rigid^2 + deform * P(deform) + floor with
//    non-negative terms, fitted by maximum likelihood on the held-out
//    residuals;
//  - the fallback's base rate;
//  - the bounds' split-conformal multipliers (core/model/r2d_bounds.hpp) on
//    the scores of the same held-out rows under the calibrated mean and
//    sigma. The variance model's four coefficients are fitted on those rows
//    too, which makes the multipliers a little optimistic; the held-out logs
//    of the study measure by how much.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/model/r2d_model.hpp"
#include "core/r2d_tte.hpp"
#include "data/dataset.hpp"
#include "learn/fit.hpp"

namespace r2d {

struct CalibrationOptions {
  int folds = 3;
  bool calibrate = true;  // false: identity calibration, link fitted in sample
  bool fallback = true;
  // Each share is the smallest any fold supports (else the pooled fit over
  // every held-out row): do no harm on ground like any of the folds.
  bool robust_shrink = true;
  // Per angle, the shares are fitted separately in this many bins of the
  // GP's confidence (R2dAngleCalibration; equal counts of held-out rows; 1:
  // one share for every state, as format 3 models had).
  int share_bins = 3;
  int threads = 2;
  // The fit's input mask (R2dFitOptions::input_mask): each fold's linear
  // part is refitted with it.
  std::vector<uint8_t> input_mask;
  // The rover, for the tip-over margin's bound (without it the margin keeps
  // the normal distribution's multipliers).
  bool has_rover = false;
  RoverGeometry rover{};
};

// Per fold, what the held-out prediction did (degrees; ratios against
// Kin-GP-VE, < 1 = the correction helped).
struct FoldResult {
  long long rows = 0;
  std::string what;  // e.g. "train.log 0-258 s"
  std::array<double, kNumAngles> rmse_kin{}, rmse_r2d{};
  double auc = NAN;  // P(deform) against the training label
};

struct CalibrationReport {
  std::vector<FoldResult> folds;
  std::array<double, kNumAngles> shrink{};
};

// The fold of each dataset row: by log when there are at least `folds`
// logs, otherwise by contiguous time within each log.
std::vector<int> assign_folds(const std::vector<ExperienceRecord>& recs, const R2dDataset& ds,
                              int folds, std::vector<std::string>* fold_names,
                              const std::vector<std::string>& log_names);

// Fills m->link_a/b, m->calibration, m->fallback (m->posterior, scaling and
// output normalisation must be set: the full fit's).
// oof (optional): each row's held-out GP outputs (empty without folds).
void calibrate_model(R2dModel* m, const R2dDataset& ds, const std::vector<ExperienceRecord>& recs,
                     const CalibrationOptions& o, const std::vector<std::string>& log_names,
                     CalibrationReport* report, const FitProgress& progress,
                     std::vector<R2dGpOutputs>* oof_out = nullptr);

// Edges of up to `bins` equal-weight bins of the GP's confidence rho (one
// per held-out row), into c->bins and c->edge (exposed for tests).
void choose_share_bins(const std::vector<double>& rho, const std::vector<double>& w, int bins,
                       R2dAngleCalibration* c);

// The split-conformal multiplier at confidence c: with scores s (one per
// row) of weights w (the states a row stands for), the smallest score whose
// cumulative weight reaches ceil((W + 1) c), W the total weight - the
// largest score when that exceeds W. NAN without rows.
double conformal_multiplier(const std::vector<double>& s, const std::vector<double>& w, double c);

// One angle's held-out evidence, a row each: the residual to explain
// (experienced - Kin-GP-VE), the correction's linear and GP parts as the
// fold's posterior predicted them, the row's weight, the GP's confidence
// there (R2dTte::confidence) and the row's fold.
struct ShareRows {
  std::vector<double> r, lin, gp, w, rho;
  std::vector<int> fold;
};

// Bins of confidence (choose_share_bins), then per bin the shares of the
// two parts (fit_shrinks) on its rows, each the smallest that any of folds
// 0 .. robust_folds - 1 with enough rows in the bin supports (0: the pooled
// fit). Into c's bins, edges and shares; returns each row's bin.
std::vector<int> fit_angle_shares(const ShareRows& rows, int bins, int robust_folds,
                                  R2dAngleCalibration* c);

// One angle's shares of a part (linear or GP) as text: "0.56", or per bin
// of confidence from the most confident, "0.90·0.40·0.00".
std::string share_text(const R2dAngleCalibration& c, bool linear);

// The shares (x, y) in [0, 1]^2 of two parts of a correction that best fit
// residuals r ~ x a + y b (weighted least squares; exposed for tests).
std::array<double, 2> fit_shrinks(const std::vector<double>& r, const std::vector<double>& a,
                                  const std::vector<double>& b, const std::vector<double>& w);

// Maximum-likelihood non-negative variance model on residuals e with
// features f (rows: v, s_rigid^2, p, 1) and weights w: the four
// coefficients (exposed for tests).
std::array<double, 4> fit_variance_model(const std::vector<double>& e,
                                         const std::vector<std::array<double, 4>>& f,
                                         const std::vector<double>& w);

}  // namespace r2d
