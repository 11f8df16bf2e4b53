#include "kin_gp_ve_file.hpp"

#include <cinttypes>
#include <cstdio>
#include <fstream>
#include <opencv2/core/persistence.hpp>
#include <sstream>

#include "core/document_check.hpp"
#include "core/file_output.hpp"

namespace r2d {

namespace {

constexpr const char* kChecksumTag = "# fnv1a64 ";

std::string num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

}  // namespace

std::string yaml_quoted(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    o += c;
  }
  return o + "\"";
}

std::string checksum_line(const std::string& body) {
  Fnv1a64 h;
  h.add(body.data(), body.size());
  return std::string(kChecksumTag) + hex64(h.h) + "\n";
}

std::string verify_checksum(const std::string& path, const std::string& text) {
  const size_t at = text.rfind(kChecksumTag);
  if (at == std::string::npos || (at > 0 && text[at - 1] != '\n'))
    throw ModelError(path + ": no checksum line (truncated, or not an r2d model file)");
  const std::string body = text.substr(0, at);
  if (text.substr(at) != checksum_line(body))
    throw ModelError(path + ": checksum mismatch (the file is corrupt or was edited)");
  // A checksum only says the file is as written, not that what wrote it was
  // r2d: the parser still sees only documents of the form r2d writes.
  if (!is_plain_text(body))
    throw ModelError(path + ": holds bytes that are not text (not an r2d model file)");
  const std::string shape = document_problem(body);
  if (!shape.empty()) throw ModelError(path + ": not in the form r2d writes: " + shape);
  return body;
}

std::string format_kin_gp_ve(const KinGpVeFile& f, const Config& cfg) {
  std::ostringstream o;
  o << "%YAML:1.0\n---\n"
    << "# Kin-GP-VE kernel learnt by r2d-train from experienced configurations.\n"
    << "# Radians and metres. Each kernel: mean + signal_var * exp(-d^2 / (2 length_xy^2)\n"
    << "#   - (2 sin(dpsi/2))^2 / (2 length_yaw^2)); noise_var is a DEM-Kin sample's.\n"
    << "# A prediction's variance: the GP's + sd_var + map_gain * (DEM-Kin's map variance)\n"
    << "#   + footprint_gain * (DEM-Kin's footprint spread), both carried to the angle,\n"
    << "#   + pose_gain * (the squared gradient of the angle's DEM-Kin field, per m^2).\n"
    << "format: r2d-kin-gp-ve\n"
    << "format_version: " << kKinGpVeFormatVersion << "\n"
    << "config_hash: \"" << hex64(f.config_hash) << "\"\n"
    << "resolution: " << num(cfg.map.resolution) << "\n"
    << "heading_bins: " << cfg.heading_bins << "\n"
    << "half_cells: " << f.params.half_cells << "\n"
    << "half_headings: " << f.params.half_headings << "\n"
    << "kernels:\n";
  for (int a = 0; a < kNumAngles; ++a) {
    const StateKernel& k = f.params.kernel[a];
    o << "  " << kAngleNames[a] << ": { mean: " << num(k.mean)
      << ", signal_var: " << num(k.signal_var) << ", length_xy: " << num(k.length_xy)
      << ", length_yaw: " << num(k.length_yaw) << ", noise_var: " << num(k.noise_var)
      << ", sd_var: " << num(k.base_var()) << ", map_gain: " << num(k.map_gain)
      << ", footprint_gain: " << num(k.footprint_gain) << ", pose_gain: " << num(k.pose_gain)
      << " }\n";
  }
  o << "training:\n  logs: [";
  for (size_t i = 0; i < f.logs.size(); ++i) o << (i ? ", " : " ") << yaml_quoted(f.logs[i]);
  o << " ]\n"
    << "  states: " << f.states << "\n"
    << "  pairs: " << f.pairs << "\n"
    << "  residuals: " << f.residuals << "\n";
  const std::string body = o.str();
  return body + checksum_line(body);
}

void write_kin_gp_ve(const std::string& path, const KinGpVeFile& f, const Config& cfg, bool force) {
  write_file_atomically(path, format_kin_gp_ve(f, cfg), force);
}

static KinGpVeFile read_kin_gp_ve(const std::string& path, const Config& cfg) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ModelError(path + ": cannot be read");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string body = verify_checksum(path, ss.str());
  cv::FileStorage fs;
  try {
    fs.open(body, cv::FileStorage::READ | cv::FileStorage::MEMORY);
  } catch (const std::exception&) {
    throw ModelError(path + ": not valid YAML");
  }
  if (!fs.isOpened()) throw ModelError(path + ": not valid YAML");
  auto field = [&](const cv::FileNode& parent, const char* name, const std::string& where) {
    const cv::FileNode n = parent[name];
    if (n.empty()) throw ModelError(path + ": " + where + name + ": missing");
    return n;
  };
  const cv::FileNode root = fs.root();
  if (static_cast<std::string>(field(root, "format", "")) != "r2d-kin-gp-ve")
    throw ModelError(path + ": format: not an r2d-kin-gp-ve file");
  const int version = static_cast<int>(field(root, "format_version", ""));
  if (version != kKinGpVeFormatVersion && version != 1)
    throw ModelError(path + ": format_version " + std::to_string(version) + " (this build reads " +
                     std::to_string(kKinGpVeFormatVersion) + ")");
  KinGpVeFile f;
  const std::string h = static_cast<std::string>(field(root, "config_hash", ""));
  f.config_hash = std::strtoull(h.c_str(), nullptr, 16);
  if (f.config_hash != model_relevant_hash(cfg))
    throw ModelError(path + ": config_hash " + h + " is not this configuration's (" +
                     hex64(model_relevant_hash(cfg)) + " from " + cfg.source +
                     "): it was learnt for another rover, camera, map or heading discretisation");
  if (static_cast<int>(field(root, "heading_bins", "")) != cfg.heading_bins ||
      static_cast<double>(field(root, "resolution", "")) != cfg.map.resolution)
    throw ModelError(path + ": resolution or heading_bins differ from the configuration");
  f.params.half_cells = static_cast<int>(field(root, "half_cells", ""));
  f.params.half_headings = static_cast<int>(field(root, "half_headings", ""));
  const cv::FileNode ks = field(root, "kernels", "");
  for (int a = 0; a < kNumAngles; ++a) {
    const std::string w = std::string("kernels.") + kAngleNames[a] + ".";
    const cv::FileNode k = field(ks, kAngleNames[a], "kernels.");
    StateKernel& s = f.params.kernel[a];
    s.mean = static_cast<double>(field(k, "mean", w));
    s.signal_var = static_cast<double>(field(k, "signal_var", w));
    s.length_xy = static_cast<double>(field(k, "length_xy", w));
    s.length_yaw = static_cast<double>(field(k, "length_yaw", w));
    s.noise_var = static_cast<double>(field(k, "noise_var", w));
    if (version >= 2) {
      s.sd_var = static_cast<double>(field(k, "sd_var", w));
      s.map_gain = static_cast<double>(field(k, "map_gain", w));
      s.footprint_gain = static_cast<double>(field(k, "footprint_gain", w));
      s.pose_gain = static_cast<double>(field(k, "pose_gain", w));
      if (!(s.sd_var >= 0)) throw ModelError(path + ": " + w + "sd_var: must be >= 0");
    }
  }
  const std::string err = check_params(f.params, cfg.heading_bins);
  if (!err.empty()) throw ModelError(path + ": " + err);
  const cv::FileNode t = field(root, "training", "");
  for (const auto& l : t["logs"]) f.logs.push_back(static_cast<std::string>(l));
  f.states = static_cast<int>(t["states"]);
  f.pairs = static_cast<int>(t["pairs"]);
  f.residuals = static_cast<int>(t["residuals"]);
  return f;
}

KinGpVeFile load_kin_gp_ve(const std::string& path, const Config& cfg) {
  // A node of the wrong kind makes OpenCV throw cv::Exception (found by
  // fuzzing): say which file rather than let it escape.
  try {
    return read_kin_gp_ve(path, cfg);
  } catch (const ModelError&) {
    throw;
  } catch (const std::exception& e) {
    throw ModelError(path + ": malformed (" + e.what() + ")");
  }
}

}  // namespace r2d
