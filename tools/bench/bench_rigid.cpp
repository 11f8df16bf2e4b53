// The rigid-terrain stages, each side by side with a naive reference:
// DEM-Kin heading layers vs the simulator's iterative contact solver;
// the Kin-GP-VE refresh of a region at every heading vs a dense solve per
// node; curvature layers vs a least-squares quadratic fit per cell.
#include <benchmark/benchmark.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <vector>

#include "core/config.hpp"
#include "core/kinematics/curvature.hpp"
#include "core/kinematics/dem_kin.hpp"
#include "core/kinematics/kin_gp_ve.hpp"
#include "release_main.hpp"
#include "sim/contact_solver.hpp"
#include "sim/noise.hpp"

namespace {

const r2d::Config& cfg() {
  static const r2d::Config c = r2d::load_config(R2D_SOURCE_DIR "/config/r2d-default.yaml");
  return c;
}

const r2d::ElevationGrid& grid() {
  static const r2d::ElevationGrid g = [] {
    r2d::ElevationGrid e(0.05, 256);
    e.recenter(0, 0);
    for (int64_t gy = e.origin_gy(); gy < e.origin_gy() + e.size(); ++gy) {
      for (int64_t gx = e.origin_gx(); gx < e.origin_gx() + e.size(); ++gx) {
        const double x = (static_cast<double>(gx) + 0.5) * 0.05,
                     y = (static_cast<double>(gy) + 0.5) * 0.05;
        e.fuse(e.index(gx, gy), static_cast<float>(0.05 * r2d::sim::fractal_noise(3, x, y, 1.0, 3)),
               1e-4f, 1, 3, 3, 1e-6f);
      }
    }
    return e;
  }();
  return g;
}

// One heading layer of a 6 m x 6 m region (120 x 120 cells); the rim, and
// the flat patch it replaced (state.range(0) = 1).
void BM_DemKinHeadingLayer(benchmark::State& state) {
  r2d::RoverGeometry rover = cfg().rover;
  if (state.range(0) == 1) rover.contact = r2d::WheelContact::kPatch;
  const r2d::DemKin k(rover, 0.05);
  std::vector<r2d::DemKinResult> out(120 * 120);
  int h = 0;
  for (auto _ : state) {
    k.layer(grid(), -60, -60, 120, 120, 2 * M_PI * (h++ % 32) / 32, out.data());
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * 120 * 120);
}

// The naive reference: the iterative full-3-D contact solver, per pose, on a
// 1 cm field of the same terrain.
void BM_ContactSolverPoses(benchmark::State& state) {
  r2d::sim::GridSpec s;
  s.resolution = 0.01;
  s.nx = s.ny = 801;
  s.origin_x = s.origin_y = -4.0;
  static r2d::sim::HeightGrid fine(s);
  for (int j = 0; j < s.ny; ++j) {
    for (int i = 0; i < s.nx; ++i) {
      fine.at(i, j) =
          static_cast<float>(0.05 * r2d::sim::fractal_noise(3, s.x_of(i), s.y_of(j), 1.0, 3));
    }
  }
  const r2d::sim::ContactSolver solver(cfg().rover);
  int k = 0;
  for (auto _ : state) {
    const double x = -1.5 + 0.05 * (k % 60), y = -1.5 + 0.05 * ((k / 60) % 60);
    benchmark::DoNotOptimize(solver.solve(fine, x, y, 0.3 * (k % 21)));
    ++k;
  }
  state.SetItemsProcessed(state.iterations());
}

// A 6 m x 6 m region at 32 headings (460 800 nodes) as a mapped region
// looks: a 3 m x 6 m band never seen (behind the rover) and occlusion
// shadows, so that windows are complete, partial and empty.
constexpr int kRows = 120, kCols = 120, kBins = 32;
constexpr size_t kLayer = static_cast<size_t>(kRows) * kCols, kNodes = kLayer * kBins;

struct Region {
  std::array<std::vector<float>, r2d::kNumAngles> f;
  std::vector<uint8_t> valid;
  r2d::LatticeIn in() const {
    return {
        kRows, kCols, kBins, {f[0].data(), f[1].data(), f[2].data(), f[3].data()}, valid.data()};
  }
};

const r2d::ElevationGrid& mapped_grid() {
  static const r2d::ElevationGrid g = [] {
    r2d::ElevationGrid e(0.05, 256);
    e.recenter(0, 0);
    for (int64_t gy = e.origin_gy(); gy < e.origin_gy() + e.size(); ++gy) {
      for (int64_t gx = e.origin_gx(); gx < e.origin_gx() + e.size(); ++gx) {
        const double x = (static_cast<double>(gx) + 0.5) * 0.05,
                     y = (static_cast<double>(gy) + 0.5) * 0.05;
        if (x < -1.5) continue;                                         // never seen
        if (r2d::sim::fractal_noise(9, x, y, 1.5, 2) > 0.55) continue;  // shadows
        e.fuse(e.index(gx, gy), static_cast<float>(0.05 * r2d::sim::fractal_noise(3, x, y, 1.0, 3)),
               1e-4f, 1, 3, 3, 1e-6f);
      }
    }
    return e;
  }();
  return g;
}

const Region& region() {
  static const Region r = [] {
    Region q;
    for (auto& v : q.f) v.resize(kNodes);
    q.valid.resize(kNodes);
    const r2d::DemKin k(cfg().rover, 0.05);
    std::vector<r2d::DemKinResult> out(kLayer);
    for (int b = 0; b < kBins; ++b) {
      k.layer(mapped_grid(), -60, -60, kRows, kCols, 2 * M_PI * b / kBins, out.data());
      for (size_t i = 0; i < kLayer; ++i) {
        const float a4[4] = {static_cast<float>(out[i].roll), static_cast<float>(out[i].pitch),
                             static_cast<float>(out[i].bogie_left),
                             static_cast<float>(out[i].bogie_right)};
        for (int a = 0; a < 4; ++a) q.f[a][b * kLayer + i] = a4[a];
        q.valid[b * kLayer + i] = out[i].valid;
      }
    }
    return q;
  }();
  return r;
}

r2d::KinGpVeParams gp_params() {
  r2d::KinGpVeParams p;
  const double lxy[4] = {0.37, 0.19, 0.08, 0.09};
  for (int a = 0; a < 4; ++a) p.kernel[a] = {0, 0.0007, lxy[a], 1.0, 0.0005};
  return p;
}

void refresh_bench(benchmark::State& state, bool with_var) {
  r2d::KinGpVe gp(gp_params(), 0.05, kBins);
  const Region& q = region();
  std::array<std::vector<float>, 4> mean, var;
  for (auto& v : mean) v.resize(kNodes);
  for (auto& v : var) v.resize(kNodes);
  std::vector<uint8_t> support(kNodes);
  r2d::LatticeOut out{
      {mean[0].data(), mean[1].data(), mean[2].data(), mean[3].data()}, {}, support.data()};
  if (with_var) out.var = {var[0].data(), var[1].data(), var[2].data(), var[3].data()};
  r2d::RefreshStats st;
  for (auto _ : state) {
    st = {};
    gp.refresh(q.in(), out, &st);
    benchmark::DoNotOptimize(mean[0].data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(kNodes));
  const double n = static_cast<double>(kNodes);
  state.counters["full_%"] = 100.0 * static_cast<double>(st.full) / n;
  state.counters["partial_%"] = 100.0 * static_cast<double>(st.partial) / n;
  state.counters["empty_%"] = 100.0 * static_cast<double>(st.none) / n;
}

// The whole region, every heading, four angles, mean and variance.
void BM_KinGpVeRefresh(benchmark::State& state) { refresh_bench(state, true); }
void BM_KinGpVeRefreshMeanOnly(benchmark::State& state) { refresh_bench(state, false); }

// The naive reference: per node, a dense GP solve (Eigen LLT) on the
// known samples of its window, for the four angles. One heading layer's
// worth of nodes per iteration, spread over all headings.
void BM_KinGpVeDenseWindowSolve(benchmark::State& state) {
  const r2d::KinGpVeParams p = gp_params();
  r2d::KinGpVe gp(p, 0.05, kBins);  // only for its window offsets
  const Region& q = region();
  const double bin = 2 * M_PI / kBins;
  size_t node = 0;
  int64_t items = 0;
  double sink = 0;
  for (auto _ : state) {
    for (int i = 0; i < 1000; ++i, node = (node + 461) % kNodes) {
      const int b = static_cast<int>(node / kLayer), r = static_cast<int>(node % kLayer) / kCols,
                c = static_cast<int>(node % kCols);
      std::vector<r2d::KinGpVe::Offset> s;
      std::vector<size_t> idx;
      for (const auto& o : gp.offsets()) {
        const int rr = r + o.dr, cc = c + o.dc, bb = ((b + o.db) % kBins + kBins) % kBins;
        if (rr < 0 || cc < 0 || rr >= kRows || cc >= kCols) continue;
        const size_t k = bb * kLayer + static_cast<size_t>(rr) * kCols + cc;
        if (!q.valid[k]) continue;
        s.push_back(o);
        idx.push_back(k);
      }
      ++items;
      if (s.empty()) continue;
      const int n = static_cast<int>(s.size());
      for (int a = 0; a < 4; ++a) {
        const r2d::StateKernel& kn = p.kernel[a];
        Eigen::MatrixXd K(n, n);
        Eigen::VectorXd ks(n), y(n);
        for (int u = 0; u < n; ++u) {
          for (int v = 0; v < n; ++v)
            K(u, v) = kn.cov((s[u].dc - s[v].dc) * 0.05, (s[u].dr - s[v].dr) * 0.05,
                             (s[u].db - s[v].db) * bin);
          K(u, u) += kn.noise_var;
          ks[u] = kn.cov(s[u].dc * 0.05, s[u].dr * 0.05, s[u].db * bin);
          y[u] = q.f[a][idx[u]] - kn.mean;
        }
        const Eigen::LLT<Eigen::MatrixXd> llt(K);
        sink += kn.mean + ks.dot(llt.solve(y)) + kn.signal_var - ks.dot(llt.solve(ks));
      }
    }
  }
  benchmark::DoNotOptimize(sink);
  state.SetItemsProcessed(items);
}

// Curvature of one angle's field over one 120 x 120 heading layer.
void BM_CurvatureLayer(benchmark::State& state) {
  const Region& q = region();
  std::vector<float> out(kLayer);
  std::vector<uint8_t> ok(kLayer);
  int b = 0;
  for (auto _ : state) {
    const size_t o = static_cast<size_t>(b++ % kBins) * kLayer;
    r2d::curvature_layer(q.f[0].data() + o, q.valid.data() + o, kRows, kCols, out.data(),
                         ok.data());
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(kLayer));
}

// The naive reference: per cell, a least-squares fit of the quadratic
// z = a x^2 + b y^2 + c xy + d x + e y + f to the 3 x 3 neighbourhood
// (Eigen QR), then profile and planform curvature from its coefficients.
void BM_CurvatureLeastSquaresFit(benchmark::State& state) {
  const Region& q = region();
  Eigen::Matrix<double, 9, 6> A;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      const double x = c - 1, y = 1 - r;
      A.row(r * 3 + c) << x * x, y * y, x * y, x, y, 1;
    }
  }
  std::vector<float> out(kLayer);
  int b = 0;
  for (auto _ : state) {
    const size_t o = static_cast<size_t>(b++ % kBins) * kLayer;
    for (int i = 1; i < kRows - 1; ++i) {
      for (int j = 1; j < kCols - 1; ++j) {
        Eigen::Matrix<double, 9, 1> z;
        bool ok = true;
        for (int r = 0; r < 3; ++r) {
          for (int c = 0; c < 3; ++c) {
            const size_t k = o + static_cast<size_t>(i + r - 1) * kCols + (j + c - 1);
            ok &= q.valid[k] != 0;
            z[r * 3 + c] = q.f[0][k];
          }
        }
        if (!ok) continue;
        const Eigen::Matrix<double, 6, 1> p = A.colPivHouseholderQr().solve(z);
        const double D = p[0], E = p[1], F = 0.5 * p[2], G = p[3], H = p[4];
        const double gh = G * G + H * H;
        out[static_cast<size_t>(i) * kCols + j] =
            gh == 0 ? 0.f
                    : static_cast<float>(2 * (D * G * G + E * H * H + F * G * H) / gh +
                                         2 * (D * H * H + E * G * G - F * G * H) / gh);
      }
    }
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(kLayer));
}

}  // namespace

BENCHMARK(BM_KinGpVeRefresh)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_KinGpVeRefreshMeanOnly)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_KinGpVeDenseWindowSolve)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CurvatureLayer)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_CurvatureLeastSquaresFit)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_DemKinHeadingLayer)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ContactSolverPoses)->Unit(benchmark::kMicrosecond);

int main(int argc, char** argv) {
  return r2d::bench::run_release_benchmarks("bench_rigid", argc, argv);
}
