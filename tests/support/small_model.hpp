// A small but real R2D-TTE model (a PITC posterior fitted to synthetic
// data) for tests that need one without training on a log.
#pragma once

#include <algorithm>
#include <cmath>
#include <random>

#include "core/config.hpp"
#include "core/gp/conv_mogp.hpp"
#include "core/model/r2d_model.hpp"

namespace r2d::test {

// inducing: m (the benchmark asks for the trained models' 64).
// The experience kernel a small model carries when asked for one.
inline ExperienceKernel small_experience_kernel() {
  ExperienceKernel k;
  k.length_xy = 0.3;
  k.length_yaw = 1.0;
  k.signal_var = {2e-4, 3e-4, 1e-3, 1e-3, 0.02};
  k.noise_var = {3e-4, 3e-4, 5e-4, 5e-4, 0.05};
  return k;
}

inline R2dModel small_model(unsigned seed, const Config& cfg, int inducing = 12,
                            R2dInputSet set = R2dInputSet::kPaper, bool experience = false) {
  const int D = r2d_input_count(set);
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, 1);
  gp::ConvParams p(kR2dOutputs, 2, D);
  for (auto& s : p.S) s = 40 + 10 * g(rng);
  for (auto& l : p.log_len) l = std::log(0.8) + 0.1 * g(rng);
  for (auto& l : p.log_lat) l = std::log(1.2) + 0.1 * g(rng);
  gp::MoData d;
  const int N = std::max(80, 2 * inducing), step = N / inducing;
  d.X.resize(N, D);
  d.Y.resize(N, kR2dOutputs);
  d.count = gp::Vector::Ones(N);
  for (int i = 0; i < N; ++i) {
    for (int k = 0; k < D; ++k) d.X(i, k) = g(rng);
    for (int q = 0; q < kR2dOutputs; ++q)
      d.Y(i, q) = std::sin(d.X(i, q) + d.X(i, 7)) + 0.1 * g(rng);
  }
  gp::Matrix Z(inducing, D);
  for (int j = 0; j < inducing; ++j) Z.row(j) = d.X.row(j * step);
  R2dModel m;
  m.posterior = gp::mogp_pitc_posterior(p, d, Z);
  m.inputs = set;
  m.scaling.resize(D);
  for (int k = 0; k < D; ++k) {
    m.scaling[k].center = 0.01 * k;
    m.scaling[k].scale = 0.02 + 0.001 * k;
    // Wide enough that the tests' terrain stays inside what "training"
    // covered; the fallback has tests of its own.
    m.scaling[k].lo = -50;
    m.scaling[k].hi = 50;
  }
  for (int q = 0; q < kR2dOutputs; ++q) {
    m.out_mean[q] = 0.001 * q;
    m.out_std[q] = 0.03;
  }
  m.link_a = 4;
  m.link_a_linear = 4;
  m.link_b = -1;
  m.rigid.params.kernel = {StateKernel{0, 0.001, 0.3, 0.5, 0.0003},
                           {0, 0.001, 0.2, 0.7, 0.0004},
                           {0, 0.004, 0.08, 0.3, 0.001},
                           {0, 0.004, 0.08, 0.3, 0.001}};
  m.rigid.config_hash = model_relevant_hash(cfg);
  m.has_experience = experience;
  if (experience) m.experience = small_experience_kernel();
  m.training.logs = {"train.log"};
  m.training.states = 123;
  return m;
}

}  // namespace r2d::test
