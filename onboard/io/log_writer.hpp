// Writes an LCM log atomically: events go to a temporary file beside the
// target, which replaces the target only on commit(). Refuses to replace an
// existing file unless forced.
#pragma once

#include <lcm/eventlog.h>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace r2d {

class LogWriter {
 public:
  LogWriter(const std::string& path, bool force);
  ~LogWriter();  // without commit(): removes the temporary file
  LogWriter(const LogWriter&) = delete;
  LogWriter& operator=(const LogWriter&) = delete;

  template <typename Msg>
  void write(const std::string& channel, int64_t utime, const Msg& msg) {
    buf_.resize(static_cast<size_t>(msg.getEncodedSize()));
    if (msg.encode(buf_.data(), 0, static_cast<int>(buf_.size())) < 0) {
      throw std::runtime_error("encoding a message for " + channel + " failed");
    }
    write_raw(channel, utime, buf_.data(), buf_.size());
  }
  void write_raw(const std::string& channel, int64_t utime, const void* data, size_t len);
  void commit();

 private:
  std::string path_, tmp_;
  lcm_eventlog_t* log_ = nullptr;
  int64_t next_event_ = 0;
  std::vector<uint8_t> buf_;
};

}  // namespace r2d
