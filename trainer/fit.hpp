// Fitting the R2D-TTE multi-output GP: inducing inputs by k-means on the
// (normalised) inputs, hyperparameters by maximising the PITC marginal
// likelihood with NLopt (LD_LBFGS on log-parameters within bounds, analytic
// gradients, seeded restarts) on a random subset, then the posterior on
// every input.
#pragma once

#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "core/gp/conv_kernel.hpp"

namespace r2d {

struct R2dFitOptions {
  int latent = 2;         // R, the paper's N
  int inducing = 64;      // m inducing inputs (shared by the latent processes)
  int opt_points = 3000;  // inputs the hyperparameters are optimised on
  int restarts = 3;
  int max_evals = 120;  // per restart
  unsigned seed = 1;
  int threads = 2;
};

struct R2dFitReport {
  double lml_per_point = 0;  // best, on the optimisation subset (per output value)
  int evaluations = 0;
  long long optimised_on = 0;
  double seconds = 0;
};

using FitProgress = std::function<void(const std::string&)>;

// noise_floor: per output, the smallest noise variance allowed (normalised
// units); empty for 1e-4.
gp::PitcPosterior fit_r2d(const gp::MoData& d, const R2dFitOptions& o, R2dFitReport* report,
                          const FitProgress& progress, const std::vector<double>& noise_floor = {});

// Logistic (Platt) link from a score to a probability: weighted maximum
// likelihood by Newton's method, with a small ridge. Returns {a, b}.
std::pair<double, double> fit_platt(const std::vector<double>& score,
                                    const std::vector<double>& label,
                                    const std::vector<double>& weight);

// k-means++ seeding and Lloyd iterations, seeded: m centres of X's rows.
gp::Matrix kmeans_inducing(const gp::Matrix& X, int m, unsigned seed, int iterations = 10);

}  // namespace r2d
