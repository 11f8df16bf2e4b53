// The multi-output convolution-process covariance (R2D-TTE Eqs. 8-12) and
// its PITC posterior in square-root form: what the trainer fits and the
// onboard evaluator reads. See conv_mogp.hpp for the model.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace r2d::gp {

using Matrix = Eigen::MatrixXd;
using Vector = Eigen::VectorXd;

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

// N(. | 0, diag v) with its normalising constant precomputed; d g / d v_d = g h_d.
struct GaussDiag {
  std::vector<double> v, iv;
  double logc = 0;
  void set(const std::vector<double>& var);
  double at(const double* a, const double* b) const;
  double h(double tau, int d) const { return -0.5 * iv[d] + 0.5 * tau * tau * iv[d] * iv[d]; }
};

// The variances of the three covariances' Gaussians.
std::vector<double> var_fu(const ConvParams& p, int q, int r);  // len_qr^2 + lat_r^2
std::vector<double> var_ff(const ConvParams& p, int q, int s,
                           int r);                       // len_qr^2 + len_sr^2 + lat_r^2
std::vector<double> var_uu(const ConvParams& p, int r);  // lat_r^2

// N(tau | 0, diag(v)) in D dimensions.
double gauss_diag(const double* tau, const double* v, int D);

double kff(const ConvParams& p, int q, int s, const double* x, const double* x2);
double kfu(const ConvParams& p, int q, int r, const double* x, const double* z);
double kuu(const ConvParams& p, int r, const double* z, const double* z2);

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

}  // namespace r2d::gp
