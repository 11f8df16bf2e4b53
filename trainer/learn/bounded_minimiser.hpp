// One bounded, gradient-based minimisation (NLopt's L-BFGS), as every fit in
// the trainer runs it: the kernel, the multi-output GP's hyperparameters,
// the input selection's candidates and the calibration's variance model.
#pragma once

#include <nlopt.h>

namespace r2d {

struct MinimiserSettings {
  int max_evals = 400;
  double ftol_rel = 0;  // 0: not a stopping rule
  double xtol_rel = 0;
};

struct MinimiserResult {
  double f = 0;  // the objective at x on return
  nlopt_result status = NLOPT_FAILURE;
  // NLopt's own success codes, and round-off, which L-BFGS reports when it
  // cannot improve further (x is still its best point).
  bool usable() const { return status > 0 || status == NLOPT_ROUNDOFF_LIMITED; }
};

// Minimises objective over lb <= x <= ub from x (n values), in place.
MinimiserResult minimise_bounded(nlopt_func objective, void* data, unsigned n, double* x,
                                 const double* lb, const double* ub, const MinimiserSettings& s);

}  // namespace r2d
