// Multi-output GP by convolution processes (Alvarez & Lawrence; R2D-TTE
// Eqs. 8-12). Output q is sum_r of a Gaussian smoothing kernel
// S_qr N(. | 0, P_qr^-1) convolved with a latent process u_r of covariance
// N(. | 0, Lambda_r^-1); Gaussians convolve into Gaussians:
//   cov[f_q(x), f_s(x')] = sum_r S_qr S_sr N(x - x' | 0, P_qr^-1 + P_sr^-1 + Lambda_r^-1)
//   cov[f_q(x), u_r(z)]  = S_qr N(x - z | 0, P_qr^-1 + Lambda_r^-1)
//   cov[u_r(z), u_r(z')] = N(z - z' | 0, Lambda_r^-1)
// with diagonal (ARD) P_qr^-1 = diag(len_qr^2), Lambda_r^-1 = diag(lat_r^2),
// and per-output noise sigma_q^2 (divided by a point's count when it
// merges duplicates). R = the paper's N, the number of latent functions.
//
// Exact training (dense, for small problems and tests) and PITC with
// inducing variables on the latent processes: one set Z of m inputs serves
// all outputs; the Q outputs of one input form a PITC block. Training is
// O(N Q m^2 R^2); gradients are analytic throughout.
#pragma once

#include <cstdint>
#include <vector>

#include "linalg.hpp"

namespace r2d::gp {

struct ConvParams {
  int Q = 0, R = 0, D = 0;
  std::vector<double> S;          // Q*R, [q*R + r]
  std::vector<double> log_len;    // Q*R*D, [(q*R + r)*D + d]: smoothing kernel std per input
  std::vector<double> log_lat;    // R*D, [r*D + d]: latent process std per input
  std::vector<double> log_noise;  // Q, log sigma_q^2

  ConvParams() = default;
  ConvParams(int q, int r, int d);
  int size() const { return Q * R + Q * R * D + R * D + Q; }
  std::vector<double> to_vector() const;
  void from_vector(const std::vector<double>& v);
  // Offsets of each block in to_vector()'s order.
  int off_S() const { return 0; }
  int off_len() const { return Q * R; }
  int off_lat() const { return Q * R + Q * R * D; }
  int off_noise() const { return Q * R + Q * R * D + R * D; }

  double len2(int q, int r, int d) const;  // len_qrd^2
  double lat2(int r, int d) const;         // lat_rd^2
  // Prior variance of f_q (without noise).
  double prior_var(int q) const;
};

// Training data: N inputs (rows of X, N x D), all Q outputs per input (Y,
// N x Q), and how many raw points each row merges (noise / count).
struct MoData {
  Matrix X, Y;
  Vector count;
};

// N(tau | 0, diag(v)) in D dimensions.
double gauss_diag(const double* tau, const double* v, int D);

double kff(const ConvParams& p, int q, int s, const double* x, const double* x2);
double kfu(const ConvParams& p, int q, int r, const double* x, const double* z);
double kuu(const ConvParams& p, int r, const double* z, const double* z2);

// Dense log marginal likelihood (rows ordered input-major: i*Q + q) and its
// gradient in ConvParams::to_vector() order.
double mogp_exact_lml(const ConvParams& p, const MoData& d, std::vector<double>* grad,
                      const Log& log = {});

struct PitcOptions {
  int threads = 1;
};

// PITC log marginal likelihood with inducing inputs Z (m x D) on every
// latent process, and its analytic gradient (Z held fixed).
double mogp_pitc_lml(const ConvParams& p, const MoData& d, const Matrix& Z,
                     std::vector<double>* grad, const PitcOptions& o = {}, const Log& log = {});

// The PITC posterior in square-root form, for the evaluator:
//   mean_q(x) = k_q(x)^T w
//   var_q(x)  = kff_q(x, x) - |Luu^-1 k_q(x)|^2 + |LA^-1 k_q(x)|^2
// with k_q(x) = [cov(f_q(x), u_r(z_j))] ordered r*m + j, Luu the factor of
// Kuu and LA that of Kuu + Kuf Lambda^-1 Kfu.
struct PitcPosterior {
  ConvParams params;
  Matrix Z;    // m x D
  Vector w;    // m*R
  Matrix Luu;  // lower
  Matrix LA;   // lower
  double jitter_uu = 0;
};

PitcPosterior mogp_pitc_posterior(const ConvParams& p, const MoData& d, const Matrix& Z,
                                  const PitcOptions& o = {}, const Log& log = {});

// Dense exact posterior mean/variance of output q at x (tests).
void mogp_exact_predict(const ConvParams& p, const MoData& d, const double* x, int q, double* mean,
                        double* var, const Log& log = {});

}  // namespace r2d::gp
