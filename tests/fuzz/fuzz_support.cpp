#include "fuzz_support.hpp"

#include <sys/stat.h>

#include <stdexcept>

namespace r2d::fuzz {

int inputs_accepted = 0;

const Config& config() {
  static const Config c = load_config(R2D_SOURCE_DIR "/config/r2d-default.yaml");
  return c;
}

std::string scratch(const std::string& name) {
  static const std::string dir = [] {
    struct stat st {};
    const std::string base = ::stat("/dev/shm", &st) == 0 ? "/dev/shm" : "/tmp";
    return base + "/r2d-fuzz-" + std::to_string(::getpid());
  }();
  ::mkdir(dir.c_str(), 0700);  // each time: something may have cleaned up
  return dir + "/" + name;
}

void write_bytes(const std::string& path, const void* data, size_t size) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) throw std::runtime_error("fuzz: cannot write " + path);
  const bool ok = std::fwrite(data, 1, size, f) == size;
  if (std::fclose(f) != 0 || !ok) throw std::runtime_error("fuzz: cannot write " + path);
}

void say(const char* why) {
  static const bool verbose = std::getenv("R2D_FUZZ_VERBOSE") != nullptr;
  if (verbose) std::fprintf(stderr, "refused: %s\n", why);
}

uint32_t u32_at(const uint8_t* data, size_t size, size_t at) {
  uint32_t v = 0;
  for (size_t i = 0; i < 4 && at + i < size; ++i)
    v |= static_cast<uint32_t>(data[at + i]) << (8 * i);
  return v;
}

}  // namespace r2d::fuzz
