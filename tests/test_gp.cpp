// The GP engine against brute-force references: the exact ARD-SE GP
// against the textbook formulas (explicit inverse and determinant); the
// multi-output GP with one output against the single-output one; PITC with
// inducing inputs at the training inputs (and delta smoothing kernels)
// against the exact multi-output GP; every analytic gradient against
// central finite differences.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>

#include "core/gp/conv_mogp.hpp"
#include "core/gp/exact_gp.hpp"
#include "core/gp/pitc_evaluator.hpp"
#include "support/alloc_counter.hpp"

using r2d::gp::Matrix;
using r2d::gp::Vector;
using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

namespace {

Matrix random_inputs(int n, int d, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  Matrix X(n, d);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < d; ++j) X(i, j) = u(rng);
  return X;
}

r2d::gp::ArdSe se_params(int d) {
  r2d::gp::ArdSe p;
  p.log_sf2 = std::log(1.3);
  for (int j = 0; j < d; ++j) p.log_len.push_back(std::log(0.6 + 0.3 * j));
  p.log_sn2 = std::log(0.05);
  return p;
}

r2d::gp::ConvParams conv_params(int Q, int R, int D, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.4, 0.4);
  r2d::gp::ConvParams p(Q, R, D);
  for (auto& s : p.S) s = 1.5 + u(rng) * 2;
  if (p.S.size() > 1) p.S[1] = -0.7;  // a negative correlation between outputs
  for (auto& l : p.log_len) l = std::log(0.5) + u(rng);
  for (auto& l : p.log_lat) l = std::log(0.7) + u(rng);
  for (int q = 0; q < Q; ++q) p.log_noise[q] = std::log(0.02 + 0.01 * q);
  return p;
}

r2d::gp::MoData mo_data(const r2d::gp::ConvParams& p, int N, unsigned seed) {
  r2d::gp::MoData d;
  d.X = random_inputs(N, p.D, seed);
  std::mt19937 rng(seed + 1);
  std::normal_distribution<double> g(0, 1);
  d.Y.resize(N, p.Q);
  for (int i = 0; i < N; ++i)
    for (int q = 0; q < p.Q; ++q)
      d.Y(i, q) = std::sin(d.X(i, 0) + q) + 0.3 * d.X(i, p.D - 1) + 0.1 * g(rng);
  d.count = Vector::Ones(N);
  d.count[2] = 3;  // a merged duplicate
  return d;
}

template <typename F>
void expect_gradient(F f, const std::vector<double>& x, const std::vector<double>& g, double rel,
                     const char* what) {
  for (size_t i = 0; i < x.size(); ++i) {
    const double h = 1e-5 * std::max(1.0, std::fabs(x[i]));
    std::vector<double> xp = x, xm = x;
    xp[i] += h;
    xm[i] -= h;
    const double fd = (f(xp) - f(xm)) / (2 * h);
    EXPECT_NEAR(g[i], fd, rel * (1 + std::fabs(fd))) << what << " parameter " << i;
  }
}

}  // namespace

TEST(ExactGp, LmlAndPredictionsEqualTheTextbookFormulas) {
  const int n = 40, d = 3;
  const Matrix X = random_inputs(n, d, 1);
  Vector y(n);
  for (int i = 0; i < n; ++i) y[i] = std::cos(2 * X(i, 0)) - X(i, 1) * X(i, 2);
  const auto p = se_params(d);
  // Brute force: K, its explicit inverse and determinant.
  Matrix K(n, n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      double s = 0;
      for (int k = 0; k < d; ++k) s += std::pow((X(i, k) - X(j, k)) / std::exp(p.log_len[k]), 2);
      K(i, j) = std::exp(p.log_sf2) * std::exp(-0.5 * s);
    }
  }
  const Matrix Ky = K + std::exp(p.log_sn2) * Matrix::Identity(n, n);
  const Matrix Kinv = Ky.inverse();
  const double ref =
      -0.5 * y.dot(Kinv * y) - 0.5 * std::log(Ky.determinant()) - 0.5 * n * std::log(2 * M_PI);
  const double lml = r2d::gp::exact_se_lml(p, X, y, nullptr);
  EXPECT_NEAR(lml, ref, 1e-8 * std::fabs(ref));
  const Matrix Xs = random_inputs(7, d, 2);
  Vector mean, var;
  r2d::gp::exact_se_predict(p, X, y, Xs, &mean, &var);
  for (int s = 0; s < Xs.rows(); ++s) {
    Vector ks(n);
    for (int i = 0; i < n; ++i) {
      double e = 0;
      for (int k = 0; k < d; ++k) e += std::pow((Xs(s, k) - X(i, k)) / std::exp(p.log_len[k]), 2);
      ks[i] = std::exp(p.log_sf2) * std::exp(-0.5 * e);
    }
    const double m = ks.dot(Kinv * y), v = std::exp(p.log_sf2) - ks.dot(Kinv * ks);
    EXPECT_NEAR(mean[s], m, 1e-8 * (1 + std::fabs(m)));
    EXPECT_NEAR(var[s], v, 1e-8 * (1 + std::fabs(v)));
  }
}

TEST(ExactGp, GradientMatchesFiniteDifferences) {
  const Matrix X = random_inputs(30, 3, 3);
  Vector y(30);
  for (int i = 0; i < 30; ++i) y[i] = std::sin(X(i, 0)) + 0.2 * X(i, 2);
  const auto p = se_params(3);
  std::vector<double> g;
  r2d::gp::exact_se_lml(p, X, y, &g);
  expect_gradient(
      [&](const std::vector<double>& v) {
        return r2d::gp::exact_se_lml(r2d::gp::ArdSe::from_vector(v), X, y, nullptr);
      },
      p.to_vector(), g, 1e-6, "exact SE");
}

// One output, one latent process: S^2 N(tau | 0, 2 len^2 + lat^2) is an ARD
// SE kernel with sf2 = S^2 prod (2 pi v_d)^-1/2 and l_d^2 = v_d.
TEST(ConvMogp, OneOutputReducesToTheSingleOutputGp) {
  const int D = 3, N = 25;
  r2d::gp::ConvParams c = conv_params(1, 1, D, 4);
  c.S[0] = 1.7;
  const r2d::gp::MoData d = [&] {
    auto m = mo_data(c, N, 5);
    m.count = Vector::Ones(N);
    return m;
  }();
  r2d::gp::ArdSe se;
  double logc = 0;
  for (int k = 0; k < D; ++k) {
    const double v = 2 * c.len2(0, 0, k) + c.lat2(0, k);
    se.log_len.push_back(0.5 * std::log(v));
    logc -= 0.5 * std::log(2 * M_PI * v);
  }
  se.log_sf2 = 2 * std::log(c.S[0]) + logc;
  se.log_sn2 = c.log_noise[0];
  const Vector y = d.Y.col(0);
  const double a = r2d::gp::mogp_exact_lml(c, d, nullptr);
  const double b = r2d::gp::exact_se_lml(se, d.X, y, nullptr);
  EXPECT_NEAR(a, b, 1e-9 * std::fabs(b));
  Vector mean, var;
  const RowMat xs = random_inputs(3, D, 6);  // row-major: rows are inputs
  r2d::gp::exact_se_predict(se, d.X, y, xs, &mean, &var);
  for (int s = 0; s < 3; ++s) {
    double m, v;
    r2d::gp::mogp_exact_predict(c, d, xs.row(s).data(), 0, &m, &v);
    EXPECT_NEAR(m, mean[s], 1e-9);
    EXPECT_NEAR(v, var[s], 1e-9);
  }
}

TEST(ConvMogp, ExactGradientMatchesFiniteDifferences) {
  const r2d::gp::ConvParams p = conv_params(3, 2, 2, 7);
  const r2d::gp::MoData d = mo_data(p, 12, 8);
  std::vector<double> g;
  r2d::gp::mogp_exact_lml(p, d, &g);
  expect_gradient(
      [&](const std::vector<double>& v) {
        r2d::gp::ConvParams q = p;
        q.from_vector(v);
        return r2d::gp::mogp_exact_lml(q, d, nullptr);
      },
      p.to_vector(), g, 1e-5, "exact MOGP");
}

TEST(ConvMogp, PitcGradientMatchesFiniteDifferences) {
  const r2d::gp::ConvParams p = conv_params(3, 2, 3, 9);
  const r2d::gp::MoData d = mo_data(p, 30, 10);
  const Matrix Z = random_inputs(8, 3, 11);
  std::vector<double> g;
  r2d::gp::mogp_pitc_lml(p, d, Z, &g);
  expect_gradient(
      [&](const std::vector<double>& v) {
        r2d::gp::ConvParams q = p;
        q.from_vector(v);
        return r2d::gp::mogp_pitc_lml(q, d, Z, nullptr);
      },
      p.to_vector(), g, 1e-5, "PITC MOGP");
}

// With delta-like smoothing kernels each output is a combination of the
// latent processes at the same input, so inducing variables at every
// training input capture the process exactly: PITC equals the exact GP.
TEST(ConvMogp, PitcWithInducingAtTheInputsEqualsExact) {
  r2d::gp::ConvParams p = conv_params(3, 2, 2, 12);
  for (auto& l : p.log_len) l = std::log(1e-5);
  const r2d::gp::MoData d = mo_data(p, 15, 13);
  const double exact = r2d::gp::mogp_exact_lml(p, d, nullptr);
  const double pitc = r2d::gp::mogp_pitc_lml(p, d, d.X, nullptr);
  EXPECT_NEAR(pitc, exact, 1e-6 * std::fabs(exact));
  const r2d::gp::PitcPosterior post = r2d::gp::mogp_pitc_posterior(p, d, d.X);
  const RowMat xs = random_inputs(4, 2, 14), Z = post.Z;
  for (int s = 0; s < 4; ++s) {
    for (int q = 0; q < 3; ++q) {
      double m, v;
      r2d::gp::mogp_exact_predict(p, d, xs.row(s).data(), q, &m, &v);
      Vector k(post.w.size());
      const int mm = static_cast<int>(post.Z.rows());
      for (int r = 0; r < p.R; ++r)
        for (int j = 0; j < mm; ++j)
          k[r * mm + j] = r2d::gp::kfu(p, q, r, xs.row(s).data(), Z.row(j).data());
      const double pm = k.dot(post.w);
      const double pv = r2d::gp::kff(p, q, q, xs.row(s).data(), xs.row(s).data()) -
                        post.Luu.triangularView<Eigen::Lower>().solve(k).squaredNorm() +
                        post.LA.triangularView<Eigen::Lower>().solve(k).squaredNorm();
      EXPECT_NEAR(pm, m, 1e-5 * (1 + std::fabs(m)));
      EXPECT_NEAR(pv, v, 1e-5 * (1 + std::fabs(v)));
    }
  }
}

TEST(Linalg, JitterLadderIsLoggedAndRescuesASingularMatrix) {
  Matrix K(3, 3);
  K << 1, 1, 0.5, 1, 1, 0.5, 0.5, 0.5, 1;  // rows 0 and 1 duplicate inputs
  std::vector<std::string> logs;
  Eigen::LLT<Matrix> llt;
  const double j = r2d::gp::cholesky_with_jitter(K, &llt, "test",
                                                 [&](const std::string& s) { logs.push_back(s); });
  EXPECT_GT(j, 0);
  ASSERT_EQ(logs.size(), 1u);
  EXPECT_NE(logs[0].find("test: Cholesky needed jitter"), std::string::npos);
  Matrix bad = -Matrix::Identity(2, 2);
  EXPECT_THROW(r2d::gp::cholesky_with_jitter(bad, &llt, "neg", {}), std::runtime_error);
}

// The onboard evaluator gives the posterior's own predictions (computed
// here with Eigen), on both paths, and allocates nothing per query.
TEST(PitcEvaluator, MatchesThePosteriorAndAllocatesNothing) {
  const r2d::gp::ConvParams p = conv_params(3, 2, 3, 21);
  const r2d::gp::MoData d = mo_data(p, 60, 22);
  const RowMat Z = random_inputs(10, 3, 23);
  const r2d::gp::PitcPosterior post = r2d::gp::mogp_pitc_posterior(p, d, Z);
  r2d::gp::PitcEvaluator ev(post);
  EXPECT_EQ(ev.inducing(), 20);
  const RowMat xs = random_inputs(20, 3, 24);
  for (int s = 0; s < xs.rows(); ++s) {
    double mean[3], var[3], mean_only[3];
    r2d::test::arm_alloc_counter();
    ev.predict(xs.row(s).data(), mean, var);
    ev.predict(xs.row(s).data(), mean_only, nullptr);
    EXPECT_EQ(r2d::test::disarm_alloc_counter(), 0);
    for (int q = 0; q < 3; ++q) {
      Vector k(20);
      for (int r = 0; r < 2; ++r)
        for (int j = 0; j < 10; ++j)
          k[r * 10 + j] = r2d::gp::kfu(p, q, r, xs.row(s).data(), Z.row(j).data());
      const double m = k.dot(post.w);
      const double v = r2d::gp::kff(p, q, q, xs.row(s).data(), xs.row(s).data()) -
                       post.Luu.triangularView<Eigen::Lower>().solve(k).squaredNorm() +
                       post.LA.triangularView<Eigen::Lower>().solve(k).squaredNorm();
      EXPECT_NEAR(mean[q], m, 1e-10 * (1 + std::fabs(m)));
      EXPECT_EQ(mean_only[q], mean[q]);
      EXPECT_NEAR(var[q], std::max(0.0, v), 1e-10 * (1 + std::fabs(v)));
    }
  }
}

// The evaluator's vectorised kernel values against std::exp: within a few
// ulp over the whole range a kernel can take, 0 below -708, exact at 0.
TEST(PitcEvaluator, KernelValuesMatchStdExp) {
  const int m = 4001;
  std::vector<double> zt(m), out(m);
  const double x = 0, iv = 1, lc = 0;                      // argument -0.5 z^2
  for (int j = 0; j < m; ++j) zt[j] = 40.0 * j / (m - 1);  // arguments 0 .. -800
  r2d::gp::kernel_values(&x, zt.data(), m, 1, &iv, lc, 2.5, out.data());
  double worst = 0;
  for (int j = 0; j < m; ++j) {
    const double a = -0.5 * zt[j] * zt[j];
    if (a < -708) {
      EXPECT_EQ(out[j], 0.0) << a;
      continue;
    }
    const double want = 2.5 * std::exp(a);
    worst = std::max(worst, std::fabs(out[j] - want) / want);
  }
  EXPECT_EQ(out[0], 2.5);
  EXPECT_LT(worst, 1e-15);
  // Positive arguments (a log constant above 0) too.
  const double lc2 = 5.0;
  r2d::gp::kernel_values(&x, zt.data(), 50, 1, &iv, lc2, 1.0, out.data());
  for (int j = 0; j < 50; ++j) {
    const double want = std::exp(lc2 - 0.5 * zt[j] * zt[j]);
    EXPECT_NEAR(out[j], want, 1e-15 * want);
  }
}

// The portable path (what a CPU without AVX2 + FMA, or another processor,
// runs) against the vectorised one: the same predictions to rounding (the
// test above holds the evaluator to the posterior); and the kernel values
// both ways against std::exp.
TEST(PitcEvaluator, PortablePathMatchesTheVectorisedOne) {
  const r2d::gp::ConvParams p = conv_params(5, 2, 8, 31);
  const r2d::gp::MoData d = mo_data(p, 200, 32);
  const RowMat Z = random_inputs(64, 8, 33);
  const r2d::gp::PitcPosterior post = r2d::gp::mogp_pitc_posterior(p, d, Z);
  r2d::gp::PitcEvaluator ev(post);
  const RowMat xs = random_inputs(40, 8, 34);
  const bool simd = r2d::gp::use_simd(true);
  double worst_mean = 0, worst_var = 0, smallest_var = 1e300;
  for (int s = 0; s < xs.rows(); ++s) {
    double m1[5], v1[5], m2[5], v2[5];
    r2d::gp::use_simd(true);
    ev.predict(xs.row(s).data(), m1, v1);
    r2d::gp::use_simd(false);
    ev.predict(xs.row(s).data(), m2, v2);
    for (int q = 0; q < 5; ++q) {
      worst_mean = std::max(worst_mean, std::fabs(m1[q] - m2[q]) / (1 + std::fabs(m2[q])));
      worst_var = std::max(worst_var, std::fabs(v1[q] - v2[q]) / (1e-12 + std::fabs(v2[q])));
      smallest_var = std::min(smallest_var, v2[q]);
    }
  }
  std::vector<double> zt(300), a(300), b(300);
  for (int j = 0; j < 300; ++j) zt[j] = 0.13 * j;
  const double x = 0, iv = 1;
  r2d::gp::use_simd(true);
  r2d::gp::kernel_values(&x, zt.data(), 300, 1, &iv, 0.3, 1.7, a.data());
  r2d::gp::use_simd(false);
  r2d::gp::kernel_values(&x, zt.data(), 300, 1, &iv, 0.3, 1.7, b.data());
  r2d::gp::use_simd(simd);
  for (int j = 0; j < 300; ++j) {
    const double want = 1.7 * std::exp(0.3 - 0.5 * zt[j] * zt[j]);
    EXPECT_NEAR(b[j], want, 1e-15 * want + 1e-300);
    EXPECT_NEAR(a[j], b[j], 1e-15 * want + 1e-300);
  }
  std::printf(
      "vectorised path %s; largest difference: mean %.2e, variance %.2e (relative; variances "
      "from %.2e)\n",
      r2d::gp::simd_available() ? "available" : "not available", worst_mean, worst_var,
      smallest_var);
  EXPECT_GT(smallest_var, 0.0);  // a real variance, not the clamp
  EXPECT_LT(worst_mean, 1e-12);
  EXPECT_LT(worst_var, 1e-9);
}
