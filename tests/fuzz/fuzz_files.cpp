// The loaders of every file r2d reads, given the fuzz input as the file.
// The files carry checksums, which random bytes never match; so a flag byte
// lets the target repair them first, and the parser behind the checksum is
// explored as well as the check itself.
#include <sys/stat.h>

#include <algorithm>
#include <cstring>
#include <exception>
#include <r2d/chassis_t.hpp>
#include <r2d/pose_t.hpp>
#include <r2d/sim_truth_t.hpp>
#include <string>

#include "core/file_output.hpp"
#include "core/model/kin_gp_ve_file.hpp"
#include "core/model/r2d_model.hpp"
#include "fuzz_support.hpp"
#include "io/log_reader.hpp"
#include "sim/terrain.hpp"
#include "sim/terrain_io.hpp"

namespace {

using r2d::fuzz::scratch;
using r2d::fuzz::write_bytes;

// body + a correct checksum line, as r2d's YAML writers end their files.
std::string with_checksum(const std::string& body) { return body + r2d::checksum_line(body); }

// Writes FNV-1a of the bytes before the last 8 into the last 8, as r2d's
// binary files (posterior block, terrain) end.
void repair_trailing_checksum(std::string* b) {
  if (b->size() < 8) return;
  r2d::Fnv1a64 h;
  h.add(b->data(), b->size() - 8);
  std::memcpy(&(*b)[b->size() - 8], &h.h, 8);
}

// Splits the input into pieces: a flag byte, then (count - 1) pieces each
// led by a little-endian u32 length (clamped to what is left), then the rest.
struct Pieces {
  uint8_t flags = 0;
  std::string part[4];
  Pieces(const uint8_t* d, size_t n, int count) {
    size_t at = 0;
    if (n > 0) flags = d[at++];
    for (int i = 0; i < count; ++i) {
      size_t len = n - at;
      if (i + 1 < count) {
        len = std::min<size_t>(r2d::fuzz::u32_at(d, n, at), n - std::min(n, at + 4));
        at = std::min(n, at + 4);
      }
      part[i].assign(reinterpret_cast<const char*>(d + at), len);
      at += len;
    }
  }
};

}  // namespace

R2D_FUZZ_TARGET(config) {
  const std::string path = scratch("config.yaml");
  write_bytes(path, data, size);
  try {
    const r2d::Config c = r2d::load_config(path);
    // A configuration that loads is one the onboard process can size itself from.
    R2D_FUZZ_CHECK(c.map.resolution > 0 && c.max_depth_bytes() > 0);
    ++r2d::fuzz::inputs_accepted;
  } catch (const std::exception& e) {
    r2d::fuzz::say(e.what());
    R2D_FUZZ_CHECK(std::strstr(e.what(), "config.yaml") != nullptr);  // names the file
  }
  return 0;
}

R2D_FUZZ_TARGET(kernel_file) {
  const Pieces p(data, size, 1);
  const std::string path = scratch("kin_gp_ve.yaml");
  const std::string text = (p.flags & 1) ? with_checksum(p.part[0]) : p.part[0];
  write_bytes(path, text.data(), text.size());
  try {
    const r2d::KinGpVeFile f = r2d::load_kin_gp_ve(path, r2d::fuzz::config());
    R2D_FUZZ_CHECK(f.config_hash == r2d::model_relevant_hash(r2d::fuzz::config()));
    ++r2d::fuzz::inputs_accepted;
  } catch (const r2d::ModelError& e) {
    r2d::fuzz::say(e.what());
    R2D_FUZZ_CHECK(std::strncmp(e.what(), path.c_str(), path.size()) == 0);
  }
  return 0;
}

// Input: flags, kin_gp_ve.yaml, model.yaml, posterior.bin. Flags: 1 repairs
// the YAML checksums, 2 the posterior block's own checksum, 4 makes
// model.yaml name the posterior's checksum.
R2D_FUZZ_TARGET(model_dir) {
  Pieces p(data, size, 3);
  std::string& post = p.part[2];
  if ((p.flags & 2) && post.size() >= 16) repair_trailing_checksum(&post);
  std::string& yaml = p.part[1];
  if ((p.flags & 4) && post.size() >= 8) {
    uint64_t stored;
    std::memcpy(&stored, post.data() + post.size() - 8, 8);
    const std::string key = "fnv1a64: \"";
    const size_t at = yaml.find(key);
    if (at != std::string::npos && at + key.size() + 16 <= yaml.size())
      yaml.replace(at + key.size(), 16, r2d::hex64(stored));
  }
  const std::string dir = scratch("model");
  ::mkdir(dir.c_str(), 0700);
  const bool fix = p.flags & 1;
  const std::string kin = fix ? with_checksum(p.part[0]) : p.part[0];
  const std::string model = fix ? with_checksum(yaml) : yaml;
  write_bytes(dir + "/kin_gp_ve.yaml", kin.data(), kin.size());
  write_bytes(dir + "/model.yaml", model.data(), model.size());
  write_bytes(dir + "/posterior.bin", post.data(), post.size());
  try {
    const r2d::R2dModel m = r2d::load_r2d_model(dir, r2d::fuzz::config(), (p.flags & 8) == 0);
    R2D_FUZZ_CHECK(m.input_count() == r2d::r2d_input_count(m.inputs));
    R2D_FUZZ_CHECK(m.posterior.Z.cols() == m.input_count());
    ++r2d::fuzz::inputs_accepted;
  } catch (const r2d::ModelError& e) {
    r2d::fuzz::say(e.what());
    R2D_FUZZ_CHECK(std::strncmp(e.what(), dir.c_str(), dir.size()) == 0);
  }
  return 0;
}

// Input: flags, then the file; flag 1 repairs the trailing checksum.
R2D_FUZZ_TARGET(terrain_file) {
  Pieces p(data, size, 1);
  std::string& b = p.part[0];
  if (p.flags & 1) repair_trailing_checksum(&b);
  const std::string path = scratch("t.r2dterrain");
  write_bytes(path, b.data(), b.size());
  try {
    const r2d::sim::TerrainSnapshot s = r2d::sim::load_terrain(path);
    R2D_FUZZ_CHECK(s.height.size() == s.spec.cells() && s.material.size() == s.spec.cells());
    ++r2d::fuzz::inputs_accepted;
  } catch (const std::runtime_error& e) {
    r2d::fuzz::say(e.what());
    R2D_FUZZ_CHECK(std::strncmp(e.what(), path.c_str(), path.size()) == 0);
  }
  return 0;
}

// An LCM log as the trainer reads it: every event, the encoder, pose and
// truth channels decoded with the generated decoders.
R2D_FUZZ_TARGET(log_reader) {
  std::FILE* f = fmemopen(const_cast<uint8_t*>(data), size, "rb");
  if (f == nullptr) return 0;  // fmemopen refuses size 0
  {
    r2d::LogReader in(f, "fuzz.log", 1 << 20);
    const r2d::Config& cfg = r2d::fuzz::config();
    r2d::LogEvent ev;
    size_t total = 0;
    while (in.next(&ev)) {
      total += ev.size + std::strlen(ev.channel);
      R2D_FUZZ_CHECK(total <= size);
      const int len = static_cast<int>(ev.size);
      if (cfg.channels.chassis == ev.channel) {
        r2d::chassis_t m;
        m.decode(ev.data, 0, len);
      } else if (cfg.channels.pose == ev.channel) {
        r2d::pose_t m;
        m.decode(ev.data, 0, len);
      } else if (cfg.channels.truth == ev.channel) {
        r2d::sim_truth_t m;
        m.decode(ev.data, 0, len);
      }
    }
    R2D_FUZZ_CHECK(in.offset() <= static_cast<int64_t>(size));
    if (in.events() > 0 && !in.ended_early()) ++r2d::fuzz::inputs_accepted;
  }
  std::fclose(f);
  return 0;
}
