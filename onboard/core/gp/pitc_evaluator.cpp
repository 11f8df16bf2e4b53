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
  // Kuu^-1 - A^-1 from the square roots: L^-1 by triangular solves, then
  // L^-T L^-1 for each.
  const Matrix I = Matrix::Identity(M_, M_);
  const Matrix iu = post.Luu.triangularView<Eigen::Lower>().solve(I);
  const Matrix ia = post.LA.triangularView<Eigen::Lower>().solve(I);
  const Matrix C = iu.transpose() * iu - ia.transpose() * ia;
  C_.resize(static_cast<size_t>(M_) * M_);
  for (int i = 0; i < M_; ++i)
    for (int j = 0; j < M_; ++j) C_[static_cast<size_t>(j) * M_ + i] = 0.5 * (C(i, j) + C(j, i));
  kff0_.resize(Q_);
  for (int q = 0; q < Q_; ++q) kff0_[q] = p.prior_var(q);
  k_.resize(static_cast<size_t>(M_) * Q_);
  u_.resize(static_cast<size_t>(M_) * Q_);
}

size_t PitcEvaluator::bytes() const {
  return (z_.size() + iv_.size() + logc_.size() + S_.size() + w_.size() + C_.size() + kff0_.size() +
          k_.size() + u_.size()) *
         sizeof(double);
}

namespace {

// k_q^T C k_q for Q vectors at once, C symmetric M x M: u_q = C k_q column
// by column (independent lanes, so it vectorises), all Q per column so that
// C is read once per query rather than Q times (it is L2-sized and the loop
// is bound by reading it). Cloned for AVX2 where the CPU has it
// (chosen at load time); the baseline x86-64 build runs everywhere.
__attribute__((target_clones("avx2", "default"))) void quadratic_forms(const double* C, int M,
                                                                       int Q, const double* k,
                                                                       double* u, double* out) {
  std::fill(u, u + static_cast<size_t>(M) * Q, 0.0);
  for (int j = 0; j < M; ++j) {
    const double* col = C + static_cast<size_t>(j) * M;
    for (int q = 0; q < Q; ++q) {
      const double kj = k[static_cast<size_t>(q) * M + j];
      double* uq = u + static_cast<size_t>(q) * M;
      for (int i = 0; i < M; ++i) uq[i] += col[i] * kj;
    }
  }
  for (int q = 0; q < Q; ++q) {
    double s = 0;
    for (int i = 0; i < M; ++i)
      s += k[static_cast<size_t>(q) * M + i] * u[static_cast<size_t>(q) * M + i];
    out[q] = s;
  }
}

}  // namespace

void PitcEvaluator::predict(const double* x, double* mean, double* var) {
  for (int q = 0; q < Q_; ++q) {
    double* kq = &k_[static_cast<size_t>(q) * M_];
    for (int r = 0; r < R_; ++r) {
      const double* iv = &iv_[(static_cast<size_t>(q) * R_ + r) * D_];
      const double lc = logc_[q * R_ + r], S = S_[q * R_ + r];
      double* k = kq + static_cast<size_t>(r) * m_;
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
    for (int i = 0; i < M_; ++i) m += kq[i] * w_[i];
    mean[q] = m;
  }
  if (var) {
    quadratic_forms(C_.data(), M_, Q_, k_.data(), u_.data(), var);
    for (int q = 0; q < Q_; ++q) var[q] = std::max(0.0, kff0_[q] - var[q]);
  }
}

}  // namespace r2d::gp
