// The R2D-TTE posterior evaluator against the m*d floor for its m (one
// multiply-add per inducing coordinate per output, no exp, no solve) and
// against a naive loop (the kernel functions as the trainer writes them,
// Eigen solves that allocate), side by side.
#include <benchmark/benchmark.h>

#include <Eigen/Dense>
#include <cstdio>
#include <random>

#include "core/gp/conv_kernel.hpp"
#include "core/gp/pitc_evaluator.hpp"
#include "release_main.hpp"

namespace {

constexpr int kQ = 5, kD = 8;

r2d::gp::PitcPosterior posterior(int m, int R) {
  std::mt19937 rng(1);
  std::normal_distribution<double> g(0, 1);
  r2d::gp::PitcPosterior p;
  p.params = r2d::gp::ConvParams(kQ, R, kD);
  for (auto& s : p.params.S) s = 50 + g(rng);
  for (auto& l : p.params.log_len) l = std::log(0.7) + 0.1 * g(rng);
  for (auto& l : p.params.log_lat) l = 0.1 * g(rng);
  p.Z.resize(m, kD);
  for (int j = 0; j < m; ++j)
    for (int d = 0; d < kD; ++d) p.Z(j, d) = g(rng);
  const int M = m * R;
  p.w = r2d::gp::Vector::Random(M);
  r2d::gp::Matrix A = r2d::gp::Matrix::Random(M, M);
  A = A * A.transpose() + M * r2d::gp::Matrix::Identity(M, M);
  p.Luu = A.llt().matrixL();
  p.LA = (A + r2d::gp::Matrix::Identity(M, M)).llt().matrixL();
  return p;
}

std::vector<double> queries(int n) {
  std::mt19937 rng(2);
  std::normal_distribution<double> g(0, 1);
  std::vector<double> x(static_cast<size_t>(n) * kD);
  for (auto& v : x) v = g(rng);
  return x;
}

void BM_R2dEvalMeanOnly(benchmark::State& state) {
  const int m = static_cast<int>(state.range(0)), R = 2;
  r2d::gp::PitcEvaluator ev(posterior(m, R));
  const auto x = queries(1024);
  double mean[kQ];
  size_t i = 0;
  for (auto _ : state) {
    ev.predict(&x[(i++ % 1024) * kD], mean, nullptr);
    benchmark::DoNotOptimize(mean);
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["M"] = m * R;
}

void BM_R2dEvalMeanAndVariance(benchmark::State& state) {
  const int m = static_cast<int>(state.range(0)), R = 2;
  r2d::gp::PitcEvaluator ev(posterior(m, R));
  const auto x = queries(1024);
  double mean[kQ], var[kQ];
  size_t i = 0;
  for (auto _ : state) {
    ev.predict(&x[(i++ % 1024) * kD], mean, var);
    benchmark::DoNotOptimize(var);
  }
  state.SetItemsProcessed(state.iterations());
}

// The floor: every inducing coordinate of every output's kernels touched
// once with one multiply-add (Q * m * R * D), nothing else.
void BM_InducingFloor(benchmark::State& state) {
  const int m = static_cast<int>(state.range(0)), R = 2;
  const auto p = posterior(m, R);
  std::vector<double> z(static_cast<size_t>(m) * kD);
  for (int j = 0; j < m; ++j)
    for (int d = 0; d < kD; ++d) z[static_cast<size_t>(j) * kD + d] = p.Z(j, d);
  const auto x = queries(1024);
  std::vector<double> iv(kD, 0.7);
  size_t i = 0;
  for (auto _ : state) {
    const double* q = &x[(i++ % 1024) * kD];
    double acc = 0;
    for (int o = 0; o < kQ * R; ++o) {
      for (int j = 0; j < m; ++j) {
        const double* zj = &z[static_cast<size_t>(j) * kD];
        for (int d = 0; d < kD; ++d) acc += (q[d] - zj[d]) * iv[d];
      }
    }
    benchmark::DoNotOptimize(acc);
  }
  state.SetItemsProcessed(state.iterations());
}

// Naive: the trainer's generic kernel function per entry, Eigen vectors
// and triangular solves built per query.
void BM_R2dEvalNaive(benchmark::State& state) {
  const int m = static_cast<int>(state.range(0)), R = 2;
  const auto p = posterior(m, R);
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Z = p.Z;
  const auto x = queries(1024);
  size_t i = 0;
  for (auto _ : state) {
    const double* q = &x[(i++ % 1024) * kD];
    double out = 0;
    for (int o = 0; o < kQ; ++o) {
      r2d::gp::Vector k(m * R);
      for (int r = 0; r < R; ++r)
        for (int j = 0; j < m; ++j) k[r * m + j] = r2d::gp::kfu(p.params, o, r, q, Z.row(j).data());
      const r2d::gp::Vector a = p.Luu.triangularView<Eigen::Lower>().solve(k);
      const r2d::gp::Vector b = p.LA.triangularView<Eigen::Lower>().solve(k);
      out += k.dot(p.w) + b.squaredNorm() - a.squaredNorm();
    }
    benchmark::DoNotOptimize(out);
  }
  state.SetItemsProcessed(state.iterations());
}

}  // namespace

BENCHMARK(BM_InducingFloor)->Arg(32)->Arg(64)->Arg(128);
BENCHMARK(BM_R2dEvalMeanOnly)->Arg(32)->Arg(64)->Arg(128);
BENCHMARK(BM_R2dEvalMeanAndVariance)->Arg(32)->Arg(64)->Arg(128);
BENCHMARK(BM_R2dEvalNaive)->Arg(32)->Arg(64)->Arg(128);

int main(int argc, char** argv) {
  return r2d::bench::run_release_benchmarks("bench_gp", argc, argv);
}
