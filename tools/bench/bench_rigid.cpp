// DEM-Kin throughput on heading layers, side by side with a naive reference:
// the simulator's iterative contact solver on the same poses.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "core/config.hpp"
#include "core/kinematics/dem_kin.hpp"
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

// One heading layer of a 6 m x 6 m region (120 x 120 cells).
void BM_DemKinHeadingLayer(benchmark::State& state) {
  const r2d::DemKin k(cfg().rover, 0.05);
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

}  // namespace

BENCHMARK(BM_DemKinHeadingLayer)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ContactSolverPoses)->Unit(benchmark::kMicrosecond);

int main(int argc, char** argv) {
#ifndef NDEBUG
  std::fprintf(stderr, "bench_rigid: refusing to report from a build without NDEBUG (Debug)\n");
  return 1;
#endif
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
