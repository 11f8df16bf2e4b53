#include "exact_gp.hpp"

#include <cmath>

namespace r2d::gp {

std::vector<double> ArdSe::to_vector() const {
  std::vector<double> v{log_sf2};
  v.insert(v.end(), log_len.begin(), log_len.end());
  v.push_back(log_sn2);
  return v;
}

ArdSe ArdSe::from_vector(const std::vector<double>& v) {
  ArdSe p;
  p.log_sf2 = v.front();
  p.log_len.assign(v.begin() + 1, v.end() - 1);
  p.log_sn2 = v.back();
  return p;
}

double ArdSe::k(const double* a, const double* b) const {
  double s = 0;
  for (int d = 0; d < dims(); ++d) {
    const double t = (a[d] - b[d]) * std::exp(-log_len[d]);
    s += t * t;
  }
  return std::exp(log_sf2 - 0.5 * s);
}

namespace {

Matrix gram(const ArdSe& p, const Matrix& A, const Matrix& B) {
  Matrix K(A.rows(), B.rows());
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Ar = A, Br = B;
  for (int i = 0; i < A.rows(); ++i) {
    for (int j = 0; j < B.rows(); ++j) K(i, j) = p.k(Ar.row(i).data(), Br.row(j).data());
  }
  return K;
}

}  // namespace

double exact_se_lml(const ArdSe& p, const Matrix& X, const Vector& y, std::vector<double>* grad,
                    const Log& log) {
  const int n = static_cast<int>(X.rows()), D = p.dims();
  Matrix K = gram(p, X, X);
  const Matrix Kf = K;  // noise-free, for the gradients
  K.diagonal().array() += std::exp(p.log_sn2);
  Eigen::LLT<Matrix> llt;
  cholesky_with_jitter(K, &llt, "exact GP", log);
  const Vector alpha = llt.solve(y);
  const double logdet = 2 * llt.matrixLLT().diagonal().array().log().sum();
  const double lml = -0.5 * y.dot(alpha) - 0.5 * logdet - 0.5 * n * std::log(2 * M_PI);
  if (grad) {
    // d lml / d theta = 1/2 tr((alpha alpha^T - K^-1) dK/dtheta)
    const Matrix Wm = alpha * alpha.transpose() - llt.solve(Matrix::Identity(n, n));
    grad->assign(p.size(), 0.0);
    (*grad)[0] = 0.5 * (Wm.cwiseProduct(Kf)).sum();
    for (int d = 0; d < D; ++d) {
      const double il2 = std::exp(-2 * p.log_len[d]);
      double g = 0;
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
          const double t = X(i, d) - X(j, d);
          g += Wm(i, j) * Kf(i, j) * t * t * il2;
        }
      }
      (*grad)[1 + d] = 0.5 * g;
    }
    (*grad)[D + 1] = 0.5 * std::exp(p.log_sn2) * Wm.trace();
  }
  return lml;
}

void exact_se_predict(const ArdSe& p, const Matrix& X, const Vector& y, const Matrix& Xs,
                      Vector* mean, Vector* var, const Log& log) {
  Matrix K = gram(p, X, X);
  K.diagonal().array() += std::exp(p.log_sn2);
  Eigen::LLT<Matrix> llt;
  cholesky_with_jitter(K, &llt, "exact GP", log);
  const Matrix Ks = gram(p, Xs, X);
  *mean = Ks * llt.solve(y);
  if (var) {
    const Matrix V = llt.matrixL().solve(Ks.transpose());
    *var = (std::exp(p.log_sf2) - V.colwise().squaredNorm().array()).max(0.0).matrix().transpose();
  }
}

}  // namespace r2d::gp
