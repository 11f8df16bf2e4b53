#include "terrain_io.hpp"

#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "core/file_output.hpp"

namespace r2d::sim {

namespace {

constexpr char kMagic[8] = {'R', '2', 'D', 'T', 'E', 'R', 'R', 'N'};
constexpr uint32_t kVersion = 1;

uint64_t fnv1a(const std::string& b) {
  Fnv1a64 f;
  f.add(b.data(), b.size());
  return f.h;
}

template <typename T>
void put(std::string& b, const T& v) {
  b.append(reinterpret_cast<const char*>(&v), sizeof v);
}

template <typename T>
T get(const std::string& b, size_t& at, const std::string& path) {
  if (at + sizeof(T) > b.size()) throw std::runtime_error(path + ": truncated terrain file");
  T v;
  std::memcpy(&v, b.data() + at, sizeof v);
  at += sizeof v;
  return v;
}

}  // namespace

TerrainSnapshot snapshot_of(const Terrain& t) {
  TerrainSnapshot s;
  s.spec = t.spec();
  s.height = t.surface().data();
  s.material.resize(s.spec.cells());
  for (int j = 0; j < s.spec.ny; ++j) {
    for (int i = 0; i < s.spec.nx; ++i) {
      s.material[s.spec.index(i, j)] =
          static_cast<uint8_t>(t.material_at(s.spec.x_of(i), s.spec.y_of(j)));
    }
  }
  return s;
}

void save_terrain(const TerrainSnapshot& s, const std::string& path, bool force) {
  refuse_to_replace(path, force);
  std::string b;
  b.append(kMagic, 8);
  put(b, kVersion);
  put(b, static_cast<int32_t>(s.spec.nx));
  put(b, static_cast<int32_t>(s.spec.ny));
  put(b, s.spec.origin_x);
  put(b, s.spec.origin_y);
  put(b, s.spec.resolution);
  b.append(reinterpret_cast<const char*>(s.height.data()), s.height.size() * sizeof(float));
  b.append(reinterpret_cast<const char*>(s.material.data()), s.material.size());
  put(b, fnv1a(b));
  write_file_atomically(path, b, true);
}

TerrainSnapshot load_terrain(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open terrain file");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string b = ss.str();
  if (b.size() < 8 || std::memcmp(b.data(), kMagic, 8) != 0) {
    throw std::runtime_error(path + ": not an r2d terrain file");
  }
  size_t at = 8;
  const auto version = get<uint32_t>(b, at, path);
  if (version != kVersion) {
    throw std::runtime_error(path + ": terrain format version " + std::to_string(version) +
                             ", this build reads " + std::to_string(kVersion));
  }
  TerrainSnapshot s;
  s.spec.nx = get<int32_t>(b, at, path);
  s.spec.ny = get<int32_t>(b, at, path);
  s.spec.origin_x = get<double>(b, at, path);
  s.spec.origin_y = get<double>(b, at, path);
  s.spec.resolution = get<double>(b, at, path);
  if (s.spec.nx <= 0 || s.spec.ny <= 0 || s.spec.nx > 100000 || s.spec.ny > 100000 ||
      !(s.spec.resolution > 0)) {
    throw std::runtime_error(path + ": implausible grid size in header");
  }
  const size_t n = s.spec.cells();
  if (b.size() != at + n * sizeof(float) + n + sizeof(uint64_t)) {
    throw std::runtime_error(path + ": size " + std::to_string(b.size()) +
                             " bytes does not match its header (truncated?)");
  }
  s.height.resize(n);
  std::memcpy(s.height.data(), b.data() + at, n * sizeof(float));
  at += n * sizeof(float);
  s.material.assign(b.begin() + static_cast<std::ptrdiff_t>(at),
                    b.begin() + static_cast<std::ptrdiff_t>(at + n));
  at += n;
  uint64_t stored;
  std::memcpy(&stored, b.data() + at, sizeof stored);
  if (stored != fnv1a(b.substr(0, at)))
    throw std::runtime_error(path + ": checksum mismatch (corrupt)");
  return s;
}

}  // namespace r2d::sim
