#include "linalg.hpp"

#include <cstdio>
#include <stdexcept>

namespace r2d::gp {

double cholesky_with_jitter(const Matrix& K, Eigen::LLT<Matrix>* llt, const char* what,
                            const Log& log) {
  const double scale = K.diagonal().mean();
  const double ladder[] = {0, 1e-10, 1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4};
  for (double j : ladder) {
    const double add = j * (scale > 0 ? scale : 1.0);
    if (add == 0) {
      llt->compute(K);
    } else {
      Matrix Kj = K;
      Kj.diagonal().array() += add;
      llt->compute(Kj);
    }
    if (llt->info() == Eigen::Success && std::isfinite(llt->matrixLLT().diagonal().sum())) {
      if (add > 0 && log) {
        char b[160];
        std::snprintf(b, sizeof b, "%s: Cholesky needed jitter %.1e x mean diagonal (%.3g)", what,
                      j, add);
        log(b);
      }
      return add;
    }
  }
  throw std::runtime_error(std::string(what) + ": not positive definite even with jitter 1e-4");
}

}  // namespace r2d::gp
