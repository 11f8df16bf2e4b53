// Why an input message was refused, and per-channel counters of it.
#pragma once

#include <array>
#include <cstdint>

namespace r2d {

// Values are the wire constants of channel_stats_t.REASON_* (checked by a
// static_assert in the LCM adapter).
enum class Reason : int8_t {
  kAccepted = -1,
  kDecodeFailed = 0,
  kSizeMismatch = 1,
  kTooLarge = 2,
  kNonFinite = 3,
  kOutOfRange = 4,
  kTimeBackwards = 5,
  kUnknownEncoding = 6,
  kBadImage = 7,
  kTimeJump = 8,
};
constexpr int kNumReasons = 9;

const char* reason_name(Reason r);

struct ChannelCounters {
  int64_t received = 0;
  int64_t accepted = 0;
  std::array<int64_t, kNumReasons> rejected{};
  int64_t last_utime = 0;
  // Messages that never arrived, estimated from utime gaps of the accepted
  // ones: a lost UDP fragment loses a whole message without a trace, so the
  // gap is the only evidence. 0 disables the estimate.
  int64_t nominal_period_us = 0;
  int64_t missed = 0;
  int64_t reanchored = 0;  // clock steps back the stream was re-anchored after

  void count(Reason r) {
    ++received;
    if (r == Reason::kAccepted) {
      ++accepted;
    } else {
      ++rejected[static_cast<int>(r)];
    }
  }
  // Records the utime of an accepted message (older than the last only when
  // the stream was re-anchored after a step back: no gap, no loss).
  // Gaps longer than max_gap_us are a pause or a clock reset, not losses.
  void accepted_at(int64_t utime, int64_t max_gap_us) {
    const int64_t gap = utime - last_utime;
    const int64_t p = nominal_period_us;
    // More than 1.5 periods: at least one message is missing.
    if (last_utime > 0 && p > 0 && gap > p + p / 2 && gap <= max_gap_us) {
      missed += gap / p + (gap % p >= p - p / 2 ? 1 : 0) - 1;
    }
    last_utime = utime;
  }
  int64_t total_rejected() const {
    int64_t n = 0;
    for (int64_t v : rejected) n += v;
    return n;
  }
};

}  // namespace r2d
