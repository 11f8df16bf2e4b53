#include "core/experience/binary_record.hpp"

#include <fstream>
#include <sstream>

#include "core/file_output.hpp"

namespace r2d {

std::string read_record_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot be read");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void seal_record(std::string* b) {
  Fnv1a64 h;
  h.add(b->data(), b->size());
  put_bytes(b, h.h);
}

void check_record_tags(RecordReader* r, uint32_t version, const std::string& model_id,
                       uint64_t config_hash) {
  const std::string& path = r->path;
  const uint32_t v = r->get<uint32_t>();
  if (v != version)
    throw std::runtime_error(path + ": format version " + std::to_string(v) +
                             " (this build reads " + std::to_string(version) + ")");
  const std::string id = r->text();
  if (id != model_id)
    throw std::runtime_error(path + ": learnt with model " + id + ", this rover runs " +
                             (model_id.empty() ? "none" : model_id));
  const uint64_t ch = r->get<uint64_t>();
  if (ch != config_hash)
    throw std::runtime_error(path + ": learnt for another rover configuration (config hash " +
                             hex64(ch) + ", this one " + hex64(config_hash) + ")");
}

void check_record(const std::string& b, const std::string& path, const char* magic,
                  const char* what) {
  constexpr size_t kMagicBytes = 8;
  if (b.size() < kMagicBytes + 8 || std::memcmp(b.data(), magic, kMagicBytes) != 0)
    throw std::runtime_error(path + ": not " + what);
  Fnv1a64 h;
  h.add(b.data(), b.size() - 8);
  uint64_t stored;
  std::memcpy(&stored, b.data() + b.size() - 8, 8);
  if (stored != h.h) throw std::runtime_error(path + ": checksum mismatch (the file is corrupt)");
}

}  // namespace r2d
