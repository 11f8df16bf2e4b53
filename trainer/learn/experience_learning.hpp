// The experience kernel, learnt from training logs the way the Kin-GP-VE
// kernel is (kernel_learning.hpp): the empirical covariance of the offline
// model's residuals - experienced minus predicted, on predictions for
// states held out of the fit (the calibration's folds), so that the
// residuals are the ones the rover will see - against the separation of two
// states in space and heading. Pairs closer than min_dt in time are left
// out: the localisation's error is shared over seconds, and would pass for
// a patch of ground. One length scale pair for all outputs (fitted to their
// pooled correlation), a variance per output, and what is left of each
// output's variance as a site's noise.
#pragma once

#include <array>
#include <vector>

#include "core/experience/experience_memory.hpp"
#include "data/log_states.hpp"
#include "data/state_table.hpp"
#include "learn/kernel_learning.hpp"

namespace r2d {

struct ExperienceLearnOptions {
  double max_r = 1.5, dr = 0.05;  // m: pairs out to max_r, binned by dr
  int n_yaw = 8;                  // heading-difference bins over [0, pi]
  double min_dt = 6.0;            // s: three times the attitude error's correlation time
  KernelFitOptions fit;
  ExperienceLearnOptions() {
    fit.max_fit_yaw = M_PI;  // experience is met at any heading (lanes driven both ways)
    fit.min_length_xy = 0.05;
    fit.max_length_xy = 5.0;
  }
};

struct ExperienceLearnReport {
  long long samples = 0, pairs = 0;
  std::array<double, kExperienceOutputs> variance{};  // of the residuals
  double correlated_share = 0;                        // of the pooled variance, at zero separation
};

// residual[i]: record i's residual per output (angles in rad, then the
// label minus P(deform)); valid[i]: whether record i has one.
ExperienceKernel learn_experience_kernel(
    const std::vector<ExperienceRecord>& recs,
    const std::vector<std::array<double, kExperienceOutputs>>& residual,
    const std::vector<uint8_t>& valid, const ExperienceLearnOptions& o,
    ExperienceLearnReport* report);

// The share of each output's experience correction that holds up: each
// training log's states replayed in order into an ExperienceMemory as the
// rover runs it (experience from states driven at least `horizon` metres
// before; offline: the held-out predictions), then per output the least-
// squares s in [0, 1] of residual = s x correction over the states it
// conditioned. With no state conditioned, 0: nothing supports it.
struct ExperienceShareReport {
  long long conditioned = 0;
  std::array<double, kExperienceOutputs> share{};
};
ExperienceShareReport learn_experience_shares(const std::vector<ExperienceRecord>& recs,
                                              const std::vector<StatePrediction>& offline,
                                              const ExperienceKernel& kernel,
                                              const ExperienceSpec& spec, double side,
                                              double horizon, double threshold);

}  // namespace r2d
