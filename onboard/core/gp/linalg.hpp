// Small linear-algebra helpers the GP engine shares: a Cholesky factor
// with an explicit, logged jitter ladder.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <functional>
#include <string>

namespace r2d::gp {

using Matrix = Eigen::MatrixXd;
using Vector = Eigen::VectorXd;
using Log = std::function<void(const std::string&)>;

// Factors K (symmetric), adding jitter * mean(diag K) to the diagonal from
// the ladder 0, 1e-10, 1e-9, ..., 1e-4 until it succeeds. Each step up is
// reported through log (if set), naming `what`. Returns the jitter added
// (absolute); throws std::runtime_error if even the last rung fails.
double cholesky_with_jitter(const Matrix& K, Eigen::LLT<Matrix>* llt, const char* what,
                            const Log& log);

}  // namespace r2d::gp
