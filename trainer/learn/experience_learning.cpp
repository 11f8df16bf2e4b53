#include "learn/experience_learning.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include "core/experience/experience_residual.hpp"
#include "learn/experience_replay.hpp"

namespace r2d {

ExperienceKernel learn_experience_kernel(
    const std::vector<ExperienceRecord>& recs,
    const std::vector<std::array<double, kExperienceOutputs>>& residual,
    const std::vector<uint8_t>& valid, const ExperienceLearnOptions& o,
    ExperienceLearnReport* report) {
  // Two sample sets over the same states: the angles' residuals, and the
  // label's (in the first slot).
  std::vector<StateSample> ang, lab;
  std::map<int, int64_t> t0;
  for (const ExperienceRecord& r : recs) {
    auto it = t0.find(r.log_index);
    if (it == t0.end() || r.utime < it->second) t0[r.log_index] = r.utime;
  }
  for (size_t i = 0; i < recs.size(); ++i) {
    if (!valid[i]) continue;
    const ExperienceRecord& r = recs[i];
    const double t = static_cast<double>(r.utime - t0[r.log_index]) * 1e-6;
    StateSample a{r.x,         r.y,
                  r.yaw,       {residual[i][0], residual[i][1], residual[i][2], residual[i][3]},
                  r.log_index, t};
    StateSample l{r.x, r.y, r.yaw, {residual[i][4], 0, 0, 0}, r.log_index, t};
    ang.push_back(a);
    lab.push_back(l);
  }
  const EmpiricalCovariance ca = empirical_covariance(ang, o.max_r, o.dr, o.n_yaw, o.min_dt);
  const EmpiricalCovariance cl = empirical_covariance(lab, o.max_r, o.dr, o.n_yaw, o.min_dt);
  std::array<double, kExperienceOutputs> var{};
  for (int q = 0; q < kNumAngles; ++q) var[q] = ca.variance[q];
  var[4] = cl.variance[0];
  // The pooled correlation: each output's covariance over its variance.
  EmpiricalCovariance pool = ca;
  for (size_t b = 0; b < pool.count.size(); ++b) {
    double s = 0;
    int n = 0;
    for (int q = 0; q < kExperienceOutputs; ++q) {
      const double c = q < kNumAngles ? ca.cov[q][b] : cl.cov[0][b];
      if (var[q] > 0) {
        s += c / var[q];
        ++n;
      }
    }
    pool.cov[0][b] = n ? s / n : 0;
  }
  pool.variance[0] = 1;
  KernelFitReport fr;
  const StateKernel shape = fit_state_kernel(pool, 0, o.fit, &fr);
  ExperienceKernel k;
  k.length_xy = shape.length_xy;
  k.length_yaw = shape.length_yaw;
  // Each output's variance given the shape: weighted least squares of its
  // covariance on the correlation, within [0, its variance].
  auto rho = [&](size_t b) {
    const double r2 = pool.mean_r[b] * pool.mean_r[b];
    return std::exp(-0.5 * r2 / (k.length_xy * k.length_xy) -
                    0.5 * pool.mean_chord2[b] / (k.length_yaw * k.length_yaw));
  };
  for (int q = 0; q < kExperienceOutputs; ++q) {
    double num = 0, den = 0;
    for (size_t b = 0; b < pool.count.size(); ++b) {
      if (pool.count[b] == 0) continue;
      const double w = std::min(static_cast<double>(pool.count[b]), o.fit.bin_weight_cap);
      const double c = q < kNumAngles ? ca.cov[q][b] : cl.cov[0][b];
      const double p = rho(b);
      num += w * c * p;
      den += w * p * p;
    }
    const double sv = den > 0 ? std::clamp(num / den, 0.0, var[q]) : 0.0;
    k.signal_var[q] = sv;
    k.noise_var[q] = std::max(var[q] - sv, 0.05 * var[q] + 1e-12);
  }
  if (report) {
    report->samples = static_cast<long long>(ang.size());
    report->pairs = ca.pairs;
    report->variance = var;
    report->correlated_share = shape.signal_var;
  }
  return k;
}

}  // namespace r2d

namespace r2d {

ExperienceShareReport learn_experience_shares(const std::vector<ExperienceRecord>& recs,
                                              const std::vector<StatePrediction>& offline,
                                              const ExperienceKernel& kernel,
                                              const ExperienceSpec& spec, double side,
                                              double horizon, double threshold) {
  ExperienceKernel full = kernel;
  full.share.fill(1.0);
  std::array<double, kExperienceOutputs> rc{}, cc{};
  ExperienceShareReport rep;
  // Each log is its own drive: replayed on its own.
  for_each_log(
      recs, offline,
      [&](const std::vector<ExperienceRecord>& run, const std::vector<StatePrediction>& off) {
        ExperienceReplayStats st;
        const std::vector<StatePrediction> on =
            replay_with_experience(run, off, full, spec, side, horizon, threshold, &st);
        rep.conditioned += st.conditioned;
        for (size_t i = 0; i < run.size(); ++i) {
          if (!off[i].valid) continue;
          // How far the experience moved each output, against the residual it
          // should have moved it by.
          const std::array<double, kExperienceOutputs> res = experience_residual(
              run[i].experienced, off[i].r2d, run[i].rigid.gp.mean, off[i].p_deform, threshold);
          for (int q = 0; q < kExperienceOutputs; ++q) {
            const double c = q < kNumAngles ? on[i].r2d[static_cast<size_t>(q)] -
                                                  off[i].r2d[static_cast<size_t>(q)]
                                            : on[i].p_deform - off[i].p_deform;
            rc[q] += res[static_cast<size_t>(q)] * c;
            cc[q] += c * c;
          }
        }
      });
  for (int q = 0; q < kExperienceOutputs; ++q)
    rep.share[q] = cc[q] > 0 ? std::clamp(rc[q] / cc[q], 0.0, 1.0) : 0.0;
  return rep;
}

}  // namespace r2d
