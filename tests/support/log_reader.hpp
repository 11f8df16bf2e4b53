// Reads every message of one type from one channel of an LCM log.
#pragma once

#include <lcm/eventlog.h>

#include <cstdint>
#include <string>
#include <vector>

namespace r2d::test {

template <typename T>
std::vector<T> read_messages(const std::string& path, const std::string& channel,
                             int* bad = nullptr) {
  std::vector<T> out;
  int undecodable = 0;
  lcm_eventlog_t* log = lcm_eventlog_create(path.c_str(), "r");
  if (log == nullptr) return out;
  while (lcm_eventlog_event_t* ev = lcm_eventlog_read_next_event(log)) {
    if (channel == ev->channel) {
      T m;
      if (m.decode(ev->data, 0, ev->datalen) == ev->datalen) {
        out.push_back(m);
      } else {
        ++undecodable;
      }
    }
    lcm_eventlog_free_event(ev);
  }
  lcm_eventlog_destroy(log);
  if (bad) *bad = undecodable;
  return out;
}

// Every top-level r2d type starts with its 8-byte hash, then int64 utime:
// shifts that utime in an encoded message, in place (for replaying a log
// back to back with its streams running on).
inline void shift_message_utime(std::vector<uint8_t>* b, int64_t by) {
  uint64_t v = 0;
  for (int i = 8; i < 16; ++i) v = (v << 8) | (*b)[i];
  v += static_cast<uint64_t>(by);
  for (int i = 15; i >= 8; --i, v >>= 8) (*b)[i] = static_cast<uint8_t>(v & 0xff);
}

}  // namespace r2d::test
