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
};
constexpr int kNumReasons = 8;

const char* reason_name(Reason r);

struct ChannelCounters {
  int64_t received = 0;
  int64_t accepted = 0;
  std::array<int64_t, kNumReasons> rejected{};
  int64_t last_utime = 0;

  void count(Reason r) {
    ++received;
    if (r == Reason::kAccepted) {
      ++accepted;
    } else {
      ++rejected[static_cast<int>(r)];
    }
  }
  int64_t total_rejected() const {
    int64_t n = 0;
    for (int64_t v : rejected) n += v;
    return n;
  }
};

}  // namespace r2d
