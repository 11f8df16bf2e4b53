// The Kin-GP-VE kernel file: human-readable YAML, versioned, tied to the
// configuration it was learnt for, and closed by a checksum line so that a
// truncated or edited file is refused on load.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/config.hpp"
#include "core/kinematics/kin_gp_ve.hpp"

namespace r2d {

// 2: each kernel's σ model (sd_var, map_gain, footprint_gain). Files of
// version 1 still load, with the σ they were written with (sd_var < 0,
// gains 0).
constexpr int kKinGpVeFormatVersion = 2;

struct KinGpVeFile {
  KinGpVeParams params;
  uint64_t config_hash = 0;
  // What it was learnt from.
  std::vector<std::string> logs;
  long long states = 0;     // experienced states used
  long long pairs = 0;      // state pairs in the empirical covariance
  long long residuals = 0;  // states behind each angle's noise estimate
};

// Thrown for any problem loading a model file; what() starts "PATH: ".
class ModelError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The file's text (deterministic for the same contents).
std::string format_kin_gp_ve(const KinGpVeFile& f, const Config& cfg);
// Atomic; refuses to replace an existing file unless forced.
void write_kin_gp_ve(const std::string& path, const KinGpVeFile& f, const Config& cfg, bool force);
// Refuses a missing, truncated, corrupt or mismatched file (other config,
// other format version, unusable parameters) with a ModelError naming it.
KinGpVeFile load_kin_gp_ve(const std::string& path, const Config& cfg);

// Shared by r2d's text model files: the checksum line that ends them, and
// its check (returns the text before it, or throws ModelError).
std::string checksum_line(const std::string& body);
// A YAML double-quoted scalar ("\" and \" escaped).
std::string yaml_quoted(const std::string& s);
std::string verify_checksum(const std::string& path, const std::string& text);

}  // namespace r2d
