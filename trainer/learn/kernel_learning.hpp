// Learning the Kin-GP-VE kernel from experience: the empirical covariance
// of the experienced configuration against state separation (planar
// distance, heading difference), fitted with NLopt to the stationary
// kernel of core/kinematics/kin_gp_ve.hpp; the sample noise from how far
// DEM-Kin lands from the experienced configuration where the terrain held.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "core/kinematics/kin_gp_ve.hpp"
#include "data/log_states.hpp"

namespace r2d {

struct StateSample {
  double x, y, yaw;
  Angles phi;
  int group;     // pairs are formed only within a group (one log = one world)
  double t = 0;  // s; see empirical_covariance's min_dt
};

// Pair covariance binned by distance (width dr up to max_r) and by |dpsi|
// (n_yaw bins over [0, pi]).
struct EmpiricalCovariance {
  double dr = 0.02, max_r = 0.6;
  int n_r = 0, n_yaw = 0;
  Angles mean{}, variance{};                        // of the samples
  std::vector<long long> count;                     // per bin (ir * n_yaw + iy)
  std::vector<double> mean_r, mean_chord2;          // per bin: mean distance, mean chord^2 of dpsi
  std::array<std::vector<double>, kNumAngles> cov;  // per bin
  long long pairs = 0;
};

// min_dt: pairs closer than this in time are left out (errors shared over a
// few seconds - the localisation's - would pass for spatial correlation).
EmpiricalCovariance empirical_covariance(const std::vector<StateSample>& s, double max_r, double dr,
                                         int n_yaw, double min_dt = 0);

struct KernelFitOptions {
  int restarts = 8;
  unsigned seed = 1;
  double bin_weight_cap = 2000;  // pairs; keeps along-track pairs from drowning the rest
  double min_length_xy = 0.02, max_length_xy = 5.0;   // m
  double min_length_yaw = 0.05, max_length_yaw = 20;  // rad (chord)
  // Only heading differences up to this enter the fit: the window spans a
  // bin or two, and far apart headings anti-correlate (roll and pitch flip
  // sign when the rover turns round), which no positive kernel can follow.
  double max_fit_yaw = M_PI / 4;
};

struct KernelFitReport {
  double objective = 0;  // weighted mean squared misfit, in units of the sample variance^2
  int evaluations = 0;
  int restarts_converged = 0;
};

// Fits signal_var, length_xy and length_yaw of one angle (mean and noise
// are left to the caller). Log-parameters within bounds, analytic
// gradients (NLopt LD_LBFGS), restarts from a seeded spread of starts.
StateKernel fit_state_kernel(const EmpiricalCovariance& c, int angle, const KernelFitOptions& o,
                             KernelFitReport* report);
// The misfit and its gradient in the log-parameters, exposed for the
// gradient test.
double kernel_misfit(const EmpiricalCovariance& c, int angle, const double* log_params,
                     const KernelFitOptions& o, double* grad);

struct KinGpVeLearnOptions {
  double max_r = 0.6, dr = 0.02;
  int n_yaw = 16;
  int half_cells = 2, half_headings = 1;
  double deformed_threshold = 0.1;  // rad, states beyond it are not used for the noise
  // Learn each kernel's σ model (sd_var, map_gain, footprint_gain) from the
  // same residuals; false: the σ of format 1 (the sample noise alone).
  bool sd_model = true;
  KernelFitOptions fit;
};

// The σ model of one angle, fitted by maximum likelihood to DEM-Kin's
// residuals r_i ~ N(0, sd_var + map_gain m_i + footprint_gain f_i +
// pose_gain g_i), with sd_var at least floor_var. Exposed for its test.
struct SdModelFit {
  double sd_var = 0, map_gain = 0, footprint_gain = 0, pose_gain = 0;
  double nll_constant = 0, nll = 0;  // mean negative log-likelihood: sd_var alone, the model
};
SdModelFit fit_sd_model(const std::vector<double>& res, const std::vector<double>& map_var,
                        const std::vector<double>& footprint_var,
                        const std::vector<double>& field_grad2, double floor_var);
// The same over several angles that share the gains, each with its own
// constant (the two bogies); one fit per group, in order. Kept only if the
// gains explain the pooled residuals' spread measurably.
struct SdSamples {
  const std::vector<double>& res;
  const std::vector<double>& map_var;
  const std::vector<double>& footprint_var;
  const std::vector<double>& field_grad2;
};
std::vector<SdModelFit> fit_sd_model_shared(const std::vector<SdSamples>& groups, double floor_var);

struct KinGpVeLearnReport {
  long long states = 0, pairs = 0, residuals = 0;
  std::array<KernelFitReport, kNumAngles> fit{};
  std::array<SdModelFit, kNumAngles> sd{};
};

// From records of a first pass (DEM-Kin only).
KinGpVeParams learn_kin_gp_ve(const std::vector<ExperienceRecord>& recs,
                              const KinGpVeLearnOptions& o, KinGpVeLearnReport* report);

}  // namespace r2d
