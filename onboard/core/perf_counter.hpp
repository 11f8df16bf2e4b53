// Duration statistics of one processing stage, in the spirit of PX4's perf
// counters: last, worst since the last report, and a run count.
#pragma once

#include <chrono>
#include <cstdint>

namespace r2d {

struct PerfCounter {
  const char* name = "";
  double last_ms = 0;
  double max_ms = 0;  // since the last report
  int64_t runs = 0;

  void record(double ms) {
    last_ms = ms;
    if (ms > max_ms) max_ms = ms;
    ++runs;
  }
  void reset_interval() { max_ms = 0; }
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
