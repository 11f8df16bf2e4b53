// Duration statistics of one processing stage, in the spirit of PX4's perf
// counters: the last run, the worst and the count since the last report,
// and the worst and the count since start.
#pragma once

#include <chrono>
#include <cstdint>

namespace r2d {

struct PerfCounter {
  const char* name = "";
  double last_ms = 0;
  double max_ms = 0;          // since the last report
  int64_t interval_runs = 0;  // since the last report
  double worst_ms = 0;        // since start
  int64_t runs = 0;           // since start

  void record(double ms) {
    last_ms = ms;
    if (ms > max_ms) max_ms = ms;
    if (ms > worst_ms) worst_ms = ms;
    ++interval_runs;
    ++runs;
  }
  void reset_interval() {
    max_ms = 0;
    interval_runs = 0;
  }
};

// Records the lifetime of the scope into a PerfCounter.
class ScopedTimer {
 public:
  explicit ScopedTimer(PerfCounter& c) : c_(c), t0_(std::chrono::steady_clock::now()) {}
  ~ScopedTimer() {
    const auto dt = std::chrono::steady_clock::now() - t0_;
    c_.record(std::chrono::duration<double, std::milli>(dt).count());
  }
  ScopedTimer(const ScopedTimer&) = delete;
  ScopedTimer& operator=(const ScopedTimer&) = delete;

 private:
  PerfCounter& c_;
  std::chrono::steady_clock::time_point t0_;
};

}  // namespace r2d
