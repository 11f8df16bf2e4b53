// Fitting the R2D-TTE multi-output GP: inducing inputs by k-means on the
// (normalised) inputs, hyperparameters by maximising the PITC marginal
// likelihood with NLopt (LD_LBFGS on log-parameters within bounds, analytic
// gradients, seeded restarts) on a random subset, then the posterior on
// every input.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "core/gp/conv_kernel.hpp"

namespace r2d {

// R2dFitOptions::opt_spacing: from the data.
constexpr double kAutoSpacing = -1;

struct R2dFitOptions {
  int latent = 2;         // R, the paper's N
  int inducing = 64;      // m inducing inputs (shared by the latent processes)
  int opt_points = 3000;  // inputs the hyperparameters are optimised on
  int restarts = 3;
  int max_evals = 120;  // per restart
  unsigned seed = 1;
  int threads = 2;
  // Bounds of every smoothing and latent length scale, in the GP's
  // (normalised) input units. The inputs are themselves estimates with a
  // predictive sigma of about half their spread, so structure finer than
  // about 0.3 of it cannot be told from noise; 20 switches an input off.
  double min_length = 0.3, max_length = 20;
  // The hyperparameters are fitted on states at least this far apart in
  // time (s; 0: a random subset; kAutoSpacing: the training residuals' own
  // decorrelation time, decorrelation_time(), within [0.1, 5] s).
  // Consecutive states share most of their errors - the localisation's
  // attitude error is correlated over ~2 s and neighbouring states stand on
  // the same map cells - so on a random subset the marginal likelihood
  // explains those shared errors as signal: short length scales, noise at
  // its floor, and a correction that does not hold on other ground. A fixed
  // spacing suits one rover's speed and rate and not another's: the logs
  // say how far apart their states must be to count as separate evidence.
  double opt_spacing = -1;
  // A linear mean in the GP's inputs, fitted first (ridge); the GP models
  // what it leaves.
  bool linear_mean = true;
  // Optimise the exact marginal likelihood on the optimisation subset
  // instead of PITC's (small subsets only); the posterior is PITC either way.
  bool exact_objective = false;
  // A log-normal prior on every smoothing and latent length scale, centred
  // at length_prior_mean (normalised input units) with this sd in log
  // units, added to the marginal likelihood (MAP instead of ML-II); 0: none.
  // Meant to let ARD leave irrelevant inputs long on few states.
  double length_prior_sd = 0, length_prior_mean = 2.0;
  // One smoothing length per (latent process, input) shared by every
  // output instead of one per output: Q times fewer length scales (111 ->
  // 47 hyperparameters with the paper's inputs), for data too few for the
  // full model. Each output still picks its latent processes through S.
  bool tie_smoothing = false;
  // Which inputs each output may depend on, Q x D, [q * D + d] (empty:
  // every input; input_selection.hpp chooses it): an input switched off for
  // an output has its smoothing lengths fixed at max_length (the output's
  // covariance is flat along it) and no linear coefficient.
  std::vector<uint8_t> input_mask;
};

// A hyperparameter the optimiser left at one of its bounds.
struct PinnedHyperparameter {
  std::string name;  // e.g. "len[q=bogie_left, r=1, d=pitch_curv]"
  double value = 0;
  bool at_upper = false;
};

struct R2dFitReport {
  double lml_per_point = 0;  // best, on the optimisation subset (per output value)
  int evaluations = 0;
  long long optimised_on = 0;
  double spacing = 0;        // s between the states optimised on (0: a random subset)
  double decorrelation = 0;  // s: the training residuals' (NaN without times)
  double seconds = 0;
  std::vector<PinnedHyperparameter> pinned;  // at the optimum
  int hyperparameters = 0;
  long long rows = 0;  // inputs the posterior rests on (after merging repeats)
  // The optimisation subset has fewer than kStatesPerHyperparameter states
  // per hyperparameter: the marginal likelihood cannot pin them all, and
  // the ones it leaves at a bound are the symptom (warned on progress).
  bool too_few = false;
  // Q x D, [q * D + d]: how fast output q's covariance falls along input d,
  // the inverse of an effective length (normalised input units), its latent
  // processes weighted by the variance each gives the output. What ARD says
  // of each input's relevance.
  std::vector<double> relevance;
};

// The relevance above for fitted parameters.
std::vector<double> input_relevance(const gp::ConvParams& p);

// The rule the warning above applies: a subset this many times the number
// of hyperparameters.
constexpr int kStatesPerHyperparameter = 10;

using FitProgress = std::function<void(const std::string&)>;

// noise_floor: per output, the smallest noise variance allowed (normalised
// units); empty for 1e-4. input_names / output_names name the pinned
// hyperparameters in the report.
gp::PitcPosterior fit_r2d(const gp::MoData& d, const R2dFitOptions& o, R2dFitReport* report,
                          const FitProgress& progress, const std::vector<double>& noise_floor = {},
                          const std::vector<std::string>& input_names = {},
                          const std::vector<std::string>& output_names = {},
                          const std::vector<double>& row_time = {});

// How long the training residuals stay correlated along each log: the
// first lag (s, 0.1 s bins) at which the autocorrelation of the first
// `outputs` targets, averaged over them, falls below 1/e; max_lag if it
// never does within it; NaN without times.
double decorrelation_time(const std::vector<double>& row_time, const gp::MoData& d, int outputs,
                          double max_lag);

// The rows the hyperparameters are optimised on: with row_time (s, one per
// row, distinct logs far apart) and opt_spacing > 0, one row per window of
// opt_spacing - narrower on short logs, so that there are at least 200
// windows (the fit then warns that its states are too few) - at most
// opt_points of them. used_spacing: the window (0: a random subset).
std::vector<int> optimisation_subset(const std::vector<double>& row_time, int N,
                                     const R2dFitOptions& opt, std::mt19937& rng,
                                     double* used_spacing = nullptr);

// The rows the hyperparameters are optimised on, as fit_r2d chooses them:
// optimisation_subset with opt.opt_spacing, or (kAutoSpacing) the
// residuals' decorrelation time (of the first Q - 1 targets) within [0.1,
// 5] s, 2 s without times. tau (optional): that decorrelation time.
std::vector<int> decorrelated_subset(const std::vector<double>& row_time, const gp::MoData& d,
                                     const R2dFitOptions& opt, std::mt19937& rng,
                                     double* used_spacing = nullptr, double* tau = nullptr);

// Weighted ridge regression of `outputs` on `inputs` (columns of d) over
// `rows`, the intercept unpenalised: (inputs + 1) x outputs coefficients,
// intercept first.
Eigen::MatrixXd ridge_coefficients(const gp::MoData& d, const std::vector<int>& rows,
                                   const std::vector<int>& inputs, const std::vector<int>& outputs,
                                   double ridge);

// Ridge regression of every output on the inputs (intercept unpenalised),
// weighted by each row's count, over `rows` (empty: all): Q * (D + 1)
// coefficients, intercept first. mask (Q x D, empty: all): the inputs each
// output may use (the others' coefficients are 0).
std::vector<double> fit_linear_mean(const gp::MoData& d, const std::vector<int>& rows,
                                    double ridge = 1.0, const std::vector<uint8_t>& mask = {});
// d with each output's linear part taken off its targets.
gp::MoData residual_of(const gp::MoData& d, const std::vector<double>& linear);

// The PITC posterior of the rows `rows` of d with fixed hyperparameters and
// inducing inputs (the cross-validation folds).
gp::PitcPosterior posterior_on_rows(const gp::MoData& d, const std::vector<int>& rows,
                                    const gp::ConvParams& p, const gp::Matrix& Z, int threads);

// Logistic (Platt) link from a score to a probability: weighted maximum
// likelihood by Newton's method, with a small ridge. Returns {a, b}.
std::pair<double, double> fit_platt(const std::vector<double>& score,
                                    const std::vector<double>& label,
                                    const std::vector<double>& weight);
// The same with two scores: P = 1 / (1 + exp(-(a1 s1 + a2 s2 + b))).
// Returns {a1, a2, b}.
std::array<double, 3> fit_logistic2(const std::vector<double>& s1, const std::vector<double>& s2,
                                    const std::vector<double>& label,
                                    const std::vector<double>& weight);

// k-means++ seeding and Lloyd iterations, seeded: m centres of X's rows.
gp::Matrix kmeans_inducing(const gp::Matrix& X, int m, unsigned seed, int iterations = 10);

}  // namespace r2d
