// Reads an LCM log event by event with every declared length checked before
// it is used. liblcm's own reader (lcm_eventlog_read_next_event, 1.3.1)
// allocates whatever length a record declares before looking at the file and
// overflows on a length of 2^31 - 1 (a 124-byte file crashes it); this one
// never allocates more than the bytes the file still holds, nor more than
// max_event_bytes, and says where and why it stopped.
#pragma once

#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace r2d {

struct LogEvent {
  int64_t eventnum = 0;
  int64_t timestamp = 0;
  const char* channel = "";  // NUL-terminated, valid until the next call
  const uint8_t* data = nullptr;
  size_t size = 0;
};

class LogReader {
 public:
  static constexpr size_t kDefaultMaxEventBytes = size_t{64} << 20;
  static constexpr int kMaxChannelBytes = 999;  // liblcm's own limit

  // Throws std::runtime_error("PATH: cannot be read: ...") if it cannot open.
  explicit LogReader(const std::string& path, size_t max_event_bytes = kDefaultMaxEventBytes);
  // Reads from an open stream it does not own (tests, fuzzing: fmemopen).
  LogReader(std::FILE* f, std::string name, size_t max_event_bytes = kDefaultMaxEventBytes);
  ~LogReader();
  LogReader(const LogReader&) = delete;
  LogReader& operator=(const LogReader&) = delete;

  // The next event, or false at the end of the log or at a record that
  // cannot be read (then error() says which and where).
  bool next(LogEvent* ev);

  // "" after a clean end; otherwise "NAME: byte OFFSET: why".
  const std::string& error() const { return error_; }
  bool ended_early() const { return !error_.empty(); }
  int64_t events() const { return events_; }
  // Bytes before a record's sync word that were stepped over (liblcm skips
  // them silently; a clean log has none).
  int64_t skipped_bytes() const { return skipped_; }
  // Offset just past the last event read (or where reading stopped).
  int64_t offset() const { return offset_; }
  int64_t file_bytes() const { return size_; }

 private:
  bool fail(int64_t at, const std::string& why);
  bool read_exact(void* dst, size_t n);
  std::FILE* f_ = nullptr;
  bool owned_ = false;
  std::string name_;
  size_t max_event_;
  int64_t size_ = -1;  // -1: not known (a pipe)
  int64_t offset_ = 0;
  int64_t events_ = 0, skipped_ = 0;
  std::string error_;
  std::vector<char> channel_;
  std::vector<uint8_t> data_;
};

// Every message of type T on `channel` that decodes whole (others are
// skipped); throws std::runtime_error if the log cannot be read or ends early.
template <typename T>
std::vector<T> read_channel(const std::string& path, const std::string& channel) {
  LogReader log(path);
  std::vector<T> out;
  LogEvent ev;
  while (log.next(&ev)) {
    T m;
    const int len = static_cast<int>(ev.size);
    if (channel == ev.channel && m.decode(ev.data, 0, len) == len) out.push_back(std::move(m));
  }
  if (log.ended_early()) throw std::runtime_error(log.error());
  return out;
}

}  // namespace r2d
