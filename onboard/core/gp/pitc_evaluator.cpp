#include "pitc_evaluator.hpp"

#include <algorithm>
#include <cmath>

namespace r2d::gp {

PitcEvaluator::PitcEvaluator(const PitcPosterior& post)
    : Q_(post.params.Q),
      R_(post.params.R),
      D_(post.params.D),
      m_(static_cast<int>(post.Z.rows())),
      M_(m_ * R_) {
  const ConvParams& p = post.params;
  z_.resize(static_cast<size_t>(m_) * D_);
  for (int j = 0; j < m_; ++j)
    for (int d = 0; d < D_; ++d) z_[static_cast<size_t>(j) * D_ + d] = post.Z(j, d);
  iv_.resize(static_cast<size_t>(Q_) * R_ * D_);
  logc_.resize(static_cast<size_t>(Q_) * R_);
  S_.resize(static_cast<size_t>(Q_) * R_);
  for (int q = 0; q < Q_; ++q) {
    for (int r = 0; r < R_; ++r) {
      GaussDiag g;
      g.set(var_fu(p, q, r));
      for (int d = 0; d < D_; ++d) iv_[(static_cast<size_t>(q) * R_ + r) * D_ + d] = g.iv[d];
      logc_[q * R_ + r] = g.logc;
      S_[q * R_ + r] = p.S[q * R_ + r];
    }
  }
  w_.assign(post.w.data(), post.w.data() + M_);
  Luu_.resize(static_cast<size_t>(M_) * M_);
  LA_.resize(static_cast<size_t>(M_) * M_);
  for (int i = 0; i < M_; ++i) {
    for (int j = 0; j < M_; ++j) {
      Luu_[static_cast<size_t>(i) * M_ + j] = j <= i ? post.Luu(i, j) : 0.0;
      LA_[static_cast<size_t>(i) * M_ + j] = j <= i ? post.LA(i, j) : 0.0;
    }
  }
  kff0_.resize(Q_);
  for (int q = 0; q < Q_; ++q) kff0_[q] = p.prior_var(q);
  k_.resize(M_);
  t_.resize(M_);
}

size_t PitcEvaluator::bytes() const {
  return (z_.size() + iv_.size() + logc_.size() + S_.size() + w_.size() + Luu_.size() + LA_.size() +
          kff0_.size() + k_.size() + t_.size()) *
         sizeof(double);
}

namespace {

// |L^-1 k|^2 by forward substitution into t.
double forward_norm2(const double* L, int M, const double* k, double* t) {
  double s2 = 0;
  for (int i = 0; i < M; ++i) {
    const double* row = L + static_cast<size_t>(i) * M;
    double s = k[i];
    for (int j = 0; j < i; ++j) s -= row[j] * t[j];
    t[i] = s / row[i];
    s2 += t[i] * t[i];
  }
  return s2;
}

}  // namespace

void PitcEvaluator::predict(const double* x, double* mean, double* var) {
  for (int q = 0; q < Q_; ++q) {
    for (int r = 0; r < R_; ++r) {
      const double* iv = &iv_[(static_cast<size_t>(q) * R_ + r) * D_];
      const double lc = logc_[q * R_ + r], S = S_[q * R_ + r];
      double* k = &k_[static_cast<size_t>(r) * m_];
      for (int j = 0; j < m_; ++j) {
        const double* z = &z_[static_cast<size_t>(j) * D_];
        double e = 0;
        for (int d = 0; d < D_; ++d) {
          const double t = x[d] - z[d];
          e += t * t * iv[d];
        }
        k[j] = S * std::exp(lc - 0.5 * e);
      }
    }
    double m = 0;
    for (int i = 0; i < M_; ++i) m += k_[i] * w_[i];
    mean[q] = m;
    if (var) {
      const double a = forward_norm2(Luu_.data(), M_, k_.data(), t_.data());
      const double b = forward_norm2(LA_.data(), M_, k_.data(), t_.data());
      var[q] = std::max(0.0, kff0_[q] - a + b);
    }
  }
}

}  // namespace r2d::gp
