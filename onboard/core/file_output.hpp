// What every file r2d writes shares: a 64-bit FNV-1a checksum, refusing to
// replace an existing file unless forced, and writing to a temporary name
// beside the target that is renamed over it only when complete, so a reader
// never sees half a file and an interrupted write leaves the old one intact.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>

namespace r2d {

// FNV-1a, 64 bit; feed it in pieces.
struct Fnv1a64 {
  uint64_t h = 1469598103934665603ull;
  void add(const void* p, size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (size_t i = 0; i < n; ++i) {
      h ^= b[i];
      h *= 1099511628211ull;
    }
  }
};

// True if every byte is printable ASCII, UTF-8, tab, CR or LF. r2d's YAML
// files are text; OpenCV 4.6's YAML parser can loop forever on some inputs
// with NUL bytes in them (found by fuzzing), so they are refused before it
// sees them.
bool is_plain_text(const std::string& s);

// A checksum or hash as r2d's files and messages print it: 16 hex digits.
std::string hex64(uint64_t v);

// Throws std::runtime_error("PATH exists; pass --force to replace it").
void refuse_to_replace(const std::string& path, bool force);
// Every writer below goes through a temporary beside its target,
// "TARGET.partial.PID", which replaces the target by rename only once it is
// complete and synced: a reader of TARGET sees the old file or the new one,
// never part of one, and a glob for TARGET's extension never matches a
// temporary. A writer killed mid-write leaves its temporary behind; the next
// writer of the same target removes those of processes that no longer run.
std::string temporary_path_for(const std::string& path);
// Removes TARGET.partial.PID files and directories whose PID is not running.
void remove_stale_partials(const std::string& path);
// Syncs and renames `tmp` over `path`; on failure removes `tmp` and throws
// std::runtime_error("cannot write PATH: why").
void commit_temporary(const std::string& tmp, const std::string& path);
// The whole sequence for bytes in memory.
void write_file_atomically(const std::string& path, const std::string& bytes, bool force);
// The same for a directory: fill(tmp) writes its files into a fresh
// temporary directory beside `dir`, which then takes `dir`'s place in one
// atomic exchange (refused if it exists, unless forced). If fill throws, the
// temporary is removed and any old `dir` is left as it was.
void write_directory_atomically(const std::string& dir, bool force,
                                const std::function<void(const std::string& tmp)>& fill);

}  // namespace r2d
