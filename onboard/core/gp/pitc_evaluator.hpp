// The onboard side of the multi-output GP: a PITC posterior evaluated in
// fixed memory. Construction copies the posterior into flat row-major
// arrays and sizes every buffer; predict() allocates nothing. The mean path
// costs one pass of Q * R * m kernel values (each D multiply-adds and an
// exp) and a dot product per output; the variance path adds one quadratic
// form k^T C k per output with C = Kuu^-1 - A^-1 precomputed, as its
// pivoted LDL^T factor: sum_i d_i (L^T P k)_i^2, a triangular
// matrix-vector product (half the multiply-adds of C k) the compiler
// vectorises, where the two triangular solves it replaced are chains of
// dependent adds.
#pragma once

#include <vector>

#include "conv_kernel.hpp"

namespace r2d::gp {

// The evaluator picks its AVX2 + FMA paths at start-up where the CPU has
// them, else the portable ones (the same arithmetic, other rounding). For
// tests: whether the CPU has them, and turning them off (or on again, if
// available); returns the previous setting.
bool simd_available();
bool use_simd(bool on);

// The kernel values S * exp(lc - 0.5 * sum_d (x_d - z_jd)^2 iv_d) at m
// inducing inputs stored by dimension (zt: D x m), vectorised (exp to
// within a few ulp of std::exp; 0 where the argument is below -708).
void kernel_values(const double* x, const double* zt, int m, int D, const double* iv, double lc,
                   double S, double* out);

class PitcEvaluator {
 public:
  explicit PitcEvaluator(const PitcPosterior& post);

  int outputs() const { return Q_; }
  int inputs() const { return D_; }
  int inducing() const { return M_; }  // m * R

  // x: D inputs. mean: Q values. var: Q values of the latent variance, or
  // nullptr for the mean-only path (which then skips the solves).
  void predict(const double* x, double* mean, double* var);
  size_t bytes() const;

 private:
  int Q_, R_, D_, m_, M_;
  std::vector<double> zt_;             // D x m (by dimension)
  std::vector<double> iv_, logc_, S_;  // per (q, r): D inverse variances, log constant, S
  std::vector<double> w_;              // M
  // C = Kuu^-1 - A^-1 = P^T L D L^T P: L^T packed by column (column j holds
  // rows 0..j), D, and the permutation P as the source index of each row.
  std::vector<double> Lt_, d_;
  std::vector<int> perm_;
  int Mp_ = 0;                 // M padded to a multiple of 4
  std::vector<double> kff0_;   // prior variance per output
  std::vector<double> k_, y_;  // scratch: M (padded) per output
};

}  // namespace r2d::gp
