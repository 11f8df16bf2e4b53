// Logs a rejected message at most once per (channel, reason) per interval,
// then says how many more were suppressed when the interval closes, so a
// flood of bad input cannot flood the log. Fixed memory.
#pragma once

#include <array>
#include <cstdint>
#include <cstdio>

#include "rejection.hpp"

namespace r2d {

constexpr int kMaxInputChannels = 5;

class RejectLog {
 public:
  explicit RejectLog(std::FILE* out) : out_(out) {}
  void set_channel_name(int channel, const char* name) { names_[channel] = name; }

  void note(int channel, Reason reason, const char* detail);
  // A stream re-anchored after its clock stepped back by step_us: always
  // logged (it happens once per clock correction, not per message).
  void note_reanchored(int channel, int64_t step_us, int after);
  // Reports the suppressed counts and opens a new interval.
  void close_interval();

 private:
  std::FILE* out_;
  std::array<const char*, kMaxInputChannels> names_{};
  std::array<std::array<int64_t, kNumReasons>, kMaxInputChannels> in_interval_{};
};

}  // namespace r2d
