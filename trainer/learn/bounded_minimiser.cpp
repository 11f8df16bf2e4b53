#include "learn/bounded_minimiser.hpp"

namespace r2d {

MinimiserResult minimise_bounded(nlopt_func objective, void* data, unsigned n, double* x,
                                 const double* lb, const double* ub, const MinimiserSettings& s) {
  nlopt_opt o = nlopt_create(NLOPT_LD_LBFGS, n);
  nlopt_set_lower_bounds(o, lb);
  nlopt_set_upper_bounds(o, ub);
  nlopt_set_min_objective(o, objective, data);
  nlopt_set_maxeval(o, s.max_evals);
  if (s.ftol_rel > 0) nlopt_set_ftol_rel(o, s.ftol_rel);
  if (s.xtol_rel > 0) nlopt_set_xtol_rel(o, s.xtol_rel);
  MinimiserResult r;
  r.status = nlopt_optimize(o, x, &r.f);
  nlopt_destroy(o);
  return r;
}

}  // namespace r2d
