// The main() of r2d's benchmarks: refuses to report from a build without
// NDEBUG (figures from a Debug build would mislead), otherwise runs them.
#pragma once

#include <benchmark/benchmark.h>

#include <cstdio>

namespace r2d::bench {

inline int run_release_benchmarks(const char* name, int argc, char** argv,
                                  benchmark::BenchmarkReporter* reporter = nullptr) {
#ifndef NDEBUG
  (void)argc;
  (void)argv;
  (void)reporter;
  std::fprintf(stderr,
               "%s: refusing to report from a build without NDEBUG (Debug); build with "
               "CMAKE_BUILD_TYPE=Release\n",
               name);
  return 1;
#else
  (void)name;
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks(reporter);
  benchmark::Shutdown();
  return 0;
#endif
}

}  // namespace r2d::bench
