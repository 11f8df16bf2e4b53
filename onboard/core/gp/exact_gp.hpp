// Exact single-output GP with the ARD squared-exponential kernel (paper
// Eqs. 5-7): k(x, x') = sf2 exp(-1/2 sum_d (x_d - x'_d)^2 / l_d^2), plus
// noise sn2. Log marginal likelihood with analytic gradients in the
// log-parameters, and predictions. For small problems and as the reference
// the multi-output and sparse GPs are tested against.
#pragma once

#include <vector>

#include "linalg.hpp"

namespace r2d::gp {

struct ArdSe {
  double log_sf2 = 0;
  std::vector<double> log_len;  // one per input dimension
  double log_sn2 = -2;

  int dims() const { return static_cast<int>(log_len.size()); }
  int size() const { return dims() + 2; }  // [log_sf2, log_len..., log_sn2]
  std::vector<double> to_vector() const;
  static ArdSe from_vector(const std::vector<double>& v);
  double k(const double* a, const double* b) const;
};

// X: n x D (one input per row), y: n. grad (if not null) gets d lml / d
// (log-parameters), in ArdSe::to_vector() order.
double exact_se_lml(const ArdSe& p, const Matrix& X, const Vector& y, std::vector<double>* grad,
                    const Log& log = {});

// Posterior mean and variance (of the latent function, without noise) at Xs.
void exact_se_predict(const ArdSe& p, const Matrix& X, const Vector& y, const Matrix& Xs,
                      Vector* mean, Vector* var, const Log& log = {});

}  // namespace r2d::gp
