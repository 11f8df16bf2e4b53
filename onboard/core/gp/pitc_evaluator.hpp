// The onboard side of the multi-output GP: a PITC posterior evaluated in
// fixed memory. Construction copies the posterior into flat row-major
// arrays and sizes every buffer; predict() allocates nothing. The mean path
// costs one pass of Q * R * m kernel values (each D multiply-adds and an
// exp) and a dot product per output; the variance path adds one quadratic
// form k^T C k per output with C = Kuu^-1 - A^-1 precomputed (M x M): a
// matrix-vector product the compiler vectorises, where the two triangular
// solves it replaced are chains of dependent adds (1.6x slower at m = 64).
#pragma once

#include <vector>

#include "conv_kernel.hpp"

namespace r2d::gp {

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
  std::vector<double> z_;              // m x D
  std::vector<double> iv_, logc_, S_;  // per (q, r): D inverse variances, log constant, S
  std::vector<double> w_;              // M
  std::vector<double> C_;              // M x M, symmetric: Kuu^-1 - A^-1
  std::vector<double> kff0_;           // prior variance per output
  std::vector<double> k_, u_;          // scratch: M per output
};

}  // namespace r2d::gp
