#include "pitc_evaluator.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>

namespace r2d::gp {

namespace {

bool cpu_has_simd() {
#if defined(__x86_64__)
  __builtin_cpu_init();  // this may run before the constructor that would
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
  return false;
#endif
}

// Whether the AVX2 + FMA paths run (the CPU has them, and no test turned
// them off).
std::atomic<bool> g_simd{cpu_has_simd()};

}  // namespace

bool simd_available() { return cpu_has_simd(); }
bool use_simd(bool on) {
  const bool was = g_simd.load();
  g_simd.store(on && cpu_has_simd());
  return was;
}

PitcEvaluator::PitcEvaluator(const PitcPosterior& post)
    : Q_(post.params.Q),
      R_(post.params.R),
      D_(post.params.D),
      m_(static_cast<int>(post.Z.rows())),
      M_(m_ * R_) {
  const ConvParams& p = post.params;
  zt_.resize(static_cast<size_t>(m_) * D_);
  for (int j = 0; j < m_; ++j)
    for (int d = 0; d < D_; ++d) zt_[static_cast<size_t>(d) * m_ + j] = post.Z(j, d);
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
  Matrix C = iu.transpose() * iu - ia.transpose() * ia;
  C = 0.5 * (C + C.transpose()).eval();
  // Pivoted LDL^T: stable on a semi-definite C (a D entry a rounding below
  // zero is kept: the sum it enters is the same quadratic form).
  const Eigen::LDLT<Matrix> ldlt(C);
  const Matrix L = ldlt.matrixL();
  const Eigen::VectorXd D = ldlt.vectorD();
  Eigen::VectorXi idx = Eigen::VectorXi::LinSpaced(M_, 0, M_ - 1);
  idx = ldlt.transpositionsP() * idx;  // row i of P k is k[idx[i]]
  perm_.assign(idx.data(), idx.data() + M_);
  Mp_ = (M_ + 7) / 8 * 8;  // padded with zeros to whole blocks of rows
  d_.assign(Mp_, 0.0);
  std::copy(D.data(), D.data() + M_, d_.begin());
  Lt_.assign(static_cast<size_t>(Mp_) * Mp_, 0.0);
  for (int j = 0; j < M_; ++j)
    for (int i = 0; i <= j; ++i) Lt_[static_cast<size_t>(j) * Mp_ + i] = L(j, i);  // (L^T)(i, j)
  kff0_.resize(Q_);
  for (int q = 0; q < Q_; ++q) kff0_[q] = p.prior_var(q);
  k_.resize(static_cast<size_t>(M_) * Q_);
  y_.assign(static_cast<size_t>(Mp_) * Q_, 0.0);
}

size_t PitcEvaluator::bytes() const {
  return (zt_.size() + iv_.size() + logc_.size() + S_.size() + w_.size() + Lt_.size() + d_.size() +
          kff0_.size() + k_.size() + y_.size()) *
             sizeof(double) +
         perm_.size() * sizeof(int);
}

namespace {

// sum_i d_i (L^T y_q)_i^2 for Q vectors y_q = P k_q at once. L^T is stored
// column-major, M x M (M a multiple of 8, zero below the diagonal): eight
// rows of u_q = L^T y_q at a time stay in registers while the columns go
// by, every output's accumulator fed by the same load of L, so the loop is
// bound by multiply-adds rather than by reading and writing u.
using v4d = double __attribute__((vector_size(32)));

template <int Q>
inline __attribute__((always_inline)) void quadratic_block(const double* Lt, const double* d, int M,
                                                           const double* y, double* out) {
  // Eight rows at a time: per column, two loads of L and one broadcast per
  // output feed 2 Q multiply-adds.
  double s[Q] = {};
  for (int i0 = 0; i0 < M; i0 += 8) {
    v4d lo[Q], hi[Q];
    for (int q = 0; q < Q; ++q) lo[q] = hi[q] = v4d{0, 0, 0, 0};
    for (int j = i0; j < M; ++j) {
      v4d l0, l1;
      std::memcpy(&l0, Lt + static_cast<size_t>(j) * M + i0, sizeof l0);
      std::memcpy(&l1, Lt + static_cast<size_t>(j) * M + i0 + 4, sizeof l1);
      for (int q = 0; q < Q; ++q) {
        const double yj = y[static_cast<size_t>(q) * M + j];
        lo[q] += l0 * yj;
        hi[q] += l1 * yj;
      }
    }
    v4d d0, d1;
    std::memcpy(&d0, d + i0, sizeof d0);
    std::memcpy(&d1, d + i0 + 4, sizeof d1);
    for (int q = 0; q < Q; ++q) {
      const v4d t = d0 * lo[q] * lo[q] + d1 * hi[q] * hi[q];
      s[q] += (t[0] + t[1]) + (t[2] + t[3]);
    }
  }
  for (int q = 0; q < Q; ++q) out[q] = s[q];
}

inline __attribute__((always_inline)) void quadratic_forms_any(const double* Lt, const double* d,
                                                               int M, int Q, const double* y,
                                                               double* out) {
  for (int q0 = 0; q0 < Q; q0 += 8) {
    const double* yq = y + static_cast<size_t>(q0) * M;
    switch (std::min(8, Q - q0)) {
      case 1: quadratic_block<1>(Lt, d, M, yq, out + q0); break;
      case 2: quadratic_block<2>(Lt, d, M, yq, out + q0); break;
      case 3: quadratic_block<3>(Lt, d, M, yq, out + q0); break;
      case 4: quadratic_block<4>(Lt, d, M, yq, out + q0); break;
      case 5: quadratic_block<5>(Lt, d, M, yq, out + q0); break;
      case 6: quadratic_block<6>(Lt, d, M, yq, out + q0); break;
      case 7: quadratic_block<7>(Lt, d, M, yq, out + q0); break;
      default: quadratic_block<8>(Lt, d, M, yq, out + q0); break;
    }
  }
}

// AVX2 + FMA where the CPU has them (checked once); the baseline x86-64
// build runs everywhere, and other processors take the portable path.
#if defined(__x86_64__)
__attribute__((target("avx2,fma"))) void quadratic_forms_avx2(const double* Lt, const double* d,
                                                              int M, int Q, const double* y,
                                                              double* out) {
  quadratic_forms_any(Lt, d, M, Q, y, out);
}
#endif
void quadratic_forms_portable(const double* Lt, const double* d, int M, int Q, const double* y,
                              double* out) {
  quadratic_forms_any(Lt, d, M, Q, y, out);
}

void quadratic_forms(const double* Lt, const double* d, int M, int Q, const double* y,
                     double* out) {
#if defined(__x86_64__)
  if (g_simd.load(std::memory_order_relaxed)) return quadratic_forms_avx2(Lt, d, M, Q, y, out);
#endif
  quadratic_forms_portable(Lt, d, M, Q, y, out);
}

// exp(a) = 2^k exp(r): a clamped to [-708, 708], t holding k = round(a /
// ln 2) in its low bits, r = a - k ln 2 (in two parts), p = exp(r) by its
// Taylor series to r^12 (|r| <= ln 2 / 2: truncation below 2e-16
// relative). For doubles and for vectors of them.
constexpr uint64_t kExpShiftBits = 0x4338000000000000;  // the bits of 1.5 * 2^52
template <class V>
inline __attribute__((always_inline)) void clamped_exp_parts(const V& a0, V* a, V* t, V* k, V* r,
                                                             V* p) {
  constexpr double kLog2e = 1.4426950408889634, kLn2Hi = 0.6931471803691238,
                   kLn2Lo = 1.9082149292705877e-10, kShift = 6755399441055744.0;
  const V lo = a0 - a0 - 708.0, hi = a0 - a0 + 708.0;
  *a = a0 < lo ? lo : (a0 > hi ? hi : a0);
  *t = *a * kLog2e + kShift;  // rounds to the nearest integer in the low bits
  *k = *t - kShift;
  *r = (*a - *k * kLn2Hi) - *k * kLn2Lo;
  V q = *r * (1.0 / 479001600.0) + 1.0 / 39916800.0;
  q = q * *r + 1.0 / 3628800.0;
  q = q * *r + 1.0 / 362880.0;
  q = q * *r + 1.0 / 40320.0;
  q = q * *r + 1.0 / 5040.0;
  q = q * *r + 1.0 / 720.0;
  q = q * *r + 1.0 / 120.0;
  q = q * *r + 1.0 / 24.0;
  q = q * *r + 1.0 / 6.0;
  q = q * *r + 0.5;
  q = q * *r + 1.0;
  *p = q * *r + 1.0;
}

// The kernel values S * exp(lc - 0.5 * sum_d (x_d - z_jd)^2 iv_d) of one
// (output, latent) pair at the m inducing inputs, z stored by dimension
// (D x m) so that the loops run across inducing inputs and vectorise, with
// an exp of the same form: 2^k exp(r), |r| <= ln 2 / 2, exp(r) by its
// Taylor series to r^12 (truncation below 2e-16 relative), 2^k put in the
// exponent bits. Arguments below -708 give 0 (the kernel there is below
// any double the sums could see).
inline __attribute__((always_inline)) void kernel_values_any(const double* x, const double* zt,
                                                             int m, int D, const double* iv,
                                                             double lc, double S, double* out) {
  for (int j = 0; j < m; ++j) out[j] = 0;
  for (int d = 0; d < D; ++d) {
    const double xd = x[d], ivd = iv[d];
    const double* z = zt + static_cast<size_t>(d) * m;
    for (int j = 0; j < m; ++j) {
      const double t = xd - z[j];
      out[j] += t * t * ivd;
    }
  }
  // Four at a time in vector types (the compiler does not vectorise the
  // bit manipulation through memcpy), the rest one by one, the same way.
  // Unsigned: k may be negative, and the shift of its two's complement
  // bits is what adds it to the exponent.
  using v4l = uint64_t __attribute__((vector_size(32)));
  int j = 0;
  for (; j + 4 <= m; j += 4) {
    v4d a0, a, t, k, r, p;
    std::memcpy(&a0, out + j, sizeof a0);
    a0 = lc - 0.5 * a0;
    clamped_exp_parts(a0, &a, &t, &k, &r, &p);
    v4l tb, pb;
    std::memcpy(&tb, &t, sizeof tb);
    std::memcpy(&pb, &p, sizeof pb);
    pb += (tb - kExpShiftBits) << 52;  // 2^k exp(r)
    std::memcpy(&p, &pb, sizeof p);
    const v4d v = a0 < -708.0 ? v4d{0, 0, 0, 0} : p * S;
    std::memcpy(out + j, &v, sizeof v);
  }
  for (; j < m; ++j) {
    const double a0 = lc - 0.5 * out[j];
    double a, t, k, r, p;
    clamped_exp_parts(a0, &a, &t, &k, &r, &p);
    uint64_t tb, pb;
    std::memcpy(&tb, &t, sizeof tb);
    std::memcpy(&pb, &p, sizeof pb);
    pb += (tb - kExpShiftBits) << 52;
    std::memcpy(&p, &pb, sizeof p);
    out[j] = a0 < -708.0 ? 0.0 : p * S;
  }
}

#if defined(__x86_64__)
__attribute__((target("avx2,fma"))) void kernel_values_avx2(const double* x, const double* zt,
                                                            int m, int D, const double* iv,
                                                            double lc, double S, double* out) {
  kernel_values_any(x, zt, m, D, iv, lc, S, out);
}
#endif
void kernel_values_portable(const double* x, const double* zt, int m, int D, const double* iv,
                            double lc, double S, double* out) {
  kernel_values_any(x, zt, m, D, iv, lc, S, out);
}

}  // namespace

void kernel_values(const double* x, const double* zt, int m, int D, const double* iv, double lc,
                   double S, double* out) {
#if defined(__x86_64__)
  if (g_simd.load(std::memory_order_relaxed))
    return kernel_values_avx2(x, zt, m, D, iv, lc, S, out);
#endif
  kernel_values_portable(x, zt, m, D, iv, lc, S, out);
}

void PitcEvaluator::predict(const double* x, double* mean, double* var) {
  for (int q = 0; q < Q_; ++q) {
    double* kq = &k_[static_cast<size_t>(q) * M_];
    for (int r = 0; r < R_; ++r) {
      const double* iv = &iv_[(static_cast<size_t>(q) * R_ + r) * D_];
      const double lc = logc_[q * R_ + r], S = S_[q * R_ + r];
      kernel_values(x, zt_.data(), m_, D_, iv, lc, S, kq + static_cast<size_t>(r) * m_);
    }
    double m = 0;
    for (int i = 0; i < M_; ++i) m += kq[i] * w_[i];
    mean[q] = m;
  }
  if (var) {
    for (int q = 0; q < Q_; ++q)
      for (int i = 0; i < M_; ++i)
        y_[static_cast<size_t>(q) * Mp_ + i] = k_[static_cast<size_t>(q) * M_ + perm_[i]];
    quadratic_forms(Lt_.data(), d_.data(), Mp_, Q_, y_.data(), var);
    for (int q = 0; q < Q_; ++q) var[q] = std::max(0.0, kff0_[q] - var[q]);
  }
}

}  // namespace r2d::gp
