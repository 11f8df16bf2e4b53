// Reads every message of one type from one channel of an LCM log.
#pragma once

#include <lcm/eventlog.h>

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

}  // namespace r2d::test
