// The bytes of the experience files (positional and appearance): values
// appended as they lie in memory, and a reader that refuses to run past the
// end, naming the file. Shared so the two formats cannot drift apart in how
// a field is read.
#pragma once

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>

namespace r2d {

template <typename T>
void put_bytes(std::string* s, const T& v) {
  s->append(reinterpret_cast<const char*>(&v), sizeof v);
}
inline void put_text(std::string* s, const std::string& t) {
  put_bytes(s, static_cast<uint32_t>(t.size()));
  s->append(t);
}

struct RecordReader {
  const std::string& b;
  const std::string& path;
  size_t at = 0;
  template <typename T>
  T get() {
    if (at + sizeof(T) > b.size()) throw std::runtime_error(path + ": truncated");
    T v;
    std::memcpy(&v, b.data() + at, sizeof v);
    at += sizeof v;
    return v;
  }
  std::string text() {
    const uint32_t n = get<uint32_t>();
    if (n > 4096 || at + n > b.size()) throw std::runtime_error(path + ": truncated");
    std::string t = b.substr(at, n);
    at += n;
    return t;
  }
};

// The whole file; std::runtime_error when it cannot be read.
std::string read_record_file(const std::string& path);
// Appends the FNV-1a of everything before it.
void seal_record(std::string* b);
// Reads the format version, model id and config hash that follow the magic
// and refuses (std::runtime_error naming the file) any that is not this
// build's and this rover's.
void check_record_tags(RecordReader* r, uint32_t version, const std::string& model_id,
                       uint64_t config_hash);
// Checks the magic and the trailing FNV-1a (std::runtime_error saying
// which failed, `what` naming the kind of file).
void check_record(const std::string& b, const std::string& path, const char* magic,
                  const char* what);

}  // namespace r2d
