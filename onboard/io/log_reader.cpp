#include "io/log_reader.hpp"

#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace r2d {

namespace {

constexpr uint32_t kSyncWord = 0xEDA1DA01u;
constexpr size_t kHeaderBytes = 8 + 8 + 4 + 4;  // eventnum, timestamp, channellen, datalen

uint64_t be(const uint8_t* p, int n) {
  uint64_t v = 0;
  for (int i = 0; i < n; ++i) v = (v << 8) | p[i];
  return v;
}

int64_t stream_size(std::FILE* f) {
  struct stat st {};
  if (::fstat(fileno(f), &st) == 0 && S_ISREG(st.st_mode)) return static_cast<int64_t>(st.st_size);
  // fmemopen streams have no descriptor: find the end by seeking.
  const long here = std::ftell(f);
  if (here < 0 || std::fseek(f, 0, SEEK_END) != 0) return -1;
  const long end = std::ftell(f);
  std::fseek(f, here, SEEK_SET);
  return end < 0 ? -1 : static_cast<int64_t>(end);
}

}  // namespace

LogReader::LogReader(const std::string& path, size_t max_event_bytes)
    : name_(path), max_event_(max_event_bytes) {
  f_ = std::fopen(path.c_str(), "rb");
  if (f_ == nullptr) throw std::runtime_error(path + ": cannot be read: " + std::strerror(errno));
  owned_ = true;
  size_ = stream_size(f_);
}

LogReader::LogReader(std::FILE* f, std::string name, size_t max_event_bytes)
    : f_(f), name_(std::move(name)), max_event_(max_event_bytes) {
  size_ = stream_size(f_);
}

LogReader::~LogReader() {
  if (owned_) std::fclose(f_);
}

bool LogReader::fail(int64_t at, const std::string& why) {
  error_ = name_ + ": byte " + std::to_string(at) + ": " + why;
  return false;
}

bool LogReader::read_exact(void* dst, size_t n) {
  if (n == 0) return true;
  const size_t got = std::fread(dst, 1, n, f_);
  offset_ += static_cast<int64_t>(got);
  return got == n;
}

bool LogReader::next(LogEvent* ev) {
  if (!error_.empty()) return false;
  // Find the sync word; bytes before it are garbage between records.
  uint32_t window = 0;
  int64_t scanned = 0;
  for (;;) {
    const int c = std::fgetc(f_);
    if (c == EOF) {
      // Trailing bytes that never formed a sync word: a torn last write.
      if (scanned > 0)
        return fail(offset_ - scanned, std::to_string(scanned) + " bytes without a record");
      return false;
    }
    ++offset_;
    ++scanned;
    window = (window << 8) | static_cast<uint32_t>(c);
    if (window == kSyncWord) break;
  }
  skipped_ += scanned - 4;
  const int64_t start = offset_ - 4;
  uint8_t h[kHeaderBytes];
  if (!read_exact(h, sizeof h)) return fail(start, "record header truncated");
  const int64_t eventnum = static_cast<int64_t>(be(h, 8));
  const int64_t timestamp = static_cast<int64_t>(be(h + 8, 8));
  const auto channellen = static_cast<int32_t>(be(h + 16, 4));
  const auto datalen = static_cast<int32_t>(be(h + 20, 4));
  if (channellen <= 0 || channellen > kMaxChannelBytes)
    return fail(start, "channel length " + std::to_string(channellen) + " is not 1.." +
                           std::to_string(kMaxChannelBytes));
  if (datalen < 0) return fail(start, "negative data length " + std::to_string(datalen));
  const uint64_t body = static_cast<uint64_t>(channellen) + static_cast<uint64_t>(datalen);
  if (size_ >= 0 && body > static_cast<uint64_t>(size_ - offset_))
    return fail(start, "record declares " + std::to_string(body) + " bytes, the file holds " +
                           std::to_string(size_ - offset_) + " more (truncated?)");
  if (static_cast<uint64_t>(datalen) > max_event_)
    return fail(start, "event of " + std::to_string(datalen) + " bytes, above the " +
                           std::to_string(max_event_) + "-byte limit");
  channel_.resize(static_cast<size_t>(channellen) + 1);
  if (data_.size() < static_cast<size_t>(datalen)) data_.resize(static_cast<size_t>(datalen));
  if (!read_exact(channel_.data(), static_cast<size_t>(channellen)) ||
      !read_exact(data_.data(), static_cast<size_t>(datalen)))
    return fail(start, "record truncated");
  channel_[static_cast<size_t>(channellen)] = '\0';
  ev->eventnum = eventnum;
  ev->timestamp = timestamp;
  ev->channel = channel_.data();
  ev->data = data_.data();
  ev->size = static_cast<size_t>(datalen);
  ++events_;
  return true;
}

}  // namespace r2d
