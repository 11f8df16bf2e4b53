#include "config.hpp"

#include <cmath>
#include <cstring>
#include <fstream>
#include <opencv2/core.hpp>
#include <sstream>

#include "core/model/r2d_bounds.hpp"
#include "document_check.hpp"
#include "file_output.hpp"

namespace r2d {

ConfigError::ConfigError(const std::string& file, const std::string& field,
                         const std::string& problem)
    : std::runtime_error(file + ": " + (field.empty() ? "" : field + ": ") + problem),
      file_(file),
      field_(field),
      problem_(problem) {}

namespace {

// Reads typed, range-checked fields by dotted path and turns every failure
// into a ConfigError that names the file and the field.
class FieldReader {
 public:
  FieldReader(const cv::FileStorage& fs, std::string file) : fs_(fs), file_(std::move(file)) {}

  double number(const std::string& path, double lo, double hi) const {
    const cv::FileNode n = node(path);
    if (!n.isReal() && !n.isInt()) fail(path, "expected a number");
    const double v = n.real();
    check_range(path, v, lo, hi);
    return v;
  }

  int integer(const std::string& path, int lo, int hi) const {
    const cv::FileNode n = node(path);
    if (!n.isInt()) fail(path, "expected an integer");
    const int v = static_cast<int>(n);
    check_range(path, v, lo, hi);
    return v;
  }

  std::string text(const std::string& path, bool allow_empty) const {
    const cv::FileNode n = node(path);
    if (!n.isString()) fail(path, "expected a string");
    std::string s = n.string();
    if (!allow_empty && s.empty()) fail(path, "must not be empty");
    return s;
  }

  std::array<double, 3> vec3(const std::string& path, double lo, double hi) const {
    const cv::FileNode n = node(path);
    if (!n.isSeq() || n.size() != 3) fail(path, "expected a list of 3 numbers");
    std::array<double, 3> v{};
    for (int i = 0; i < 3; ++i) {
      const cv::FileNode e = n[i];
      if (!e.isReal() && !e.isInt()) fail(path, "expected a list of 3 numbers");
      v[i] = e.real();
      check_range(path + "[" + std::to_string(i) + "]", v[i], lo, hi);
    }
    return v;
  }

  bool has(const std::string& path) const {
    const char* missing = nullptr;
    find(path, &missing);
    return missing == nullptr;
  }

  [[noreturn]] void fail(const std::string& path, const std::string& why) const {
    throw ConfigError(file_, path, why);
  }

 private:
  // The node at a dotted path, or an empty node and why it is missing.
  cv::FileNode find(const std::string& path, const char** missing) const {
    cv::FileNode n = fs_.root();
    size_t start = 0;
    while (true) {
      const size_t dot = path.find('.', start);
      const std::string key = path.substr(start, dot == std::string::npos ? dot : dot - start);
      if (!n.isMap()) {
        *missing = "missing (parent is not a mapping)";
        return cv::FileNode();
      }
      n = n[key];
      if (n.empty() || n.isNone()) {
        *missing = "missing";
        return cv::FileNode();
      }
      if (dot == std::string::npos) return n;
      start = dot + 1;
    }
  }

  cv::FileNode node(const std::string& path) const {
    const char* missing = nullptr;
    const cv::FileNode n = find(path, &missing);
    if (missing) fail(path, missing);
    return n;
  }

  template <typename T>
  void check_range(const std::string& path, T v, T lo, T hi) const {
    if (!std::isfinite(static_cast<double>(v)) || v < lo || v > hi) {
      fail(path, "value " + std::to_string(v) + " outside [" + std::to_string(lo) + ", " +
                     std::to_string(hi) + "]");
    }
  }

  const cv::FileStorage& fs_;
  std::string file_;
};

}  // namespace

constexpr size_t kMaxConfigBytes = 1 << 20;

namespace {

// The file read, size- and shape-checked and parsed: what load_config and
// the key report both start from.
void open_document(const std::string& path, cv::FileStorage* fs) {
  std::string text;
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw ConfigError(path, "", "cannot open file");
    std::ostringstream ss;
    ss << in.rdbuf();
    text = ss.str();
  }
  if (text.size() > kMaxConfigBytes)
    throw ConfigError(path, "", "larger than " + std::to_string(kMaxConfigBytes) + " bytes");
  if (!is_plain_text(text)) throw ConfigError(path, "", "holds bytes that are not text");
  const std::string shape = document_problem(text);
  if (!shape.empty()) throw ConfigError(path, "", "not in the YAML/JSON form r2d reads: " + shape);
  try {
    fs->open(text, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_AUTO);
  } catch (const cv::Exception& e) {
    throw ConfigError(path, "", std::string("not valid YAML/JSON: ") + e.what());
  }
  if (!fs->isOpened()) throw ConfigError(path, "", "not valid YAML/JSON");
}

void collect_keys(const cv::FileNode& n, const std::string& prefix, std::vector<std::string>* out) {
  for (auto it = n.begin(); it != n.end(); ++it) {
    const cv::FileNode c = *it;
    const std::string path = prefix.empty() ? c.name() : prefix + "." + c.name();
    out->push_back(path);
    if (c.isMap()) collect_keys(c, path, out);
  }
}

}  // namespace

// The fields, each checked; load_config below turns other failures into errors.
static Config read_config(const std::string& path) {
  cv::FileStorage fs;
  open_document(path, &fs);
  const FieldReader r(fs, path);
  Config c;
  c.source = path;

  RoverGeometry& g = c.rover;
  g.wheel_radius = r.number("rover.wheel_radius", 0.01, 1.0);
  g.wheel_width = r.number("rover.wheel_width", 0.005, 1.0);
  // Optional (configs written before it get the rim).
  if (r.has("rover.wheel_contact")) {
    const std::string w = r.text("rover.wheel_contact", false);
    if (w == "rim") {
      g.contact = WheelContact::kRim;
    } else if (w == "patch") {
      g.contact = WheelContact::kPatch;
    } else {
      r.fail("rover.wheel_contact", "expected rim or patch, got '" + w + "'");
    }
  }
  g.half_track = r.number("rover.half_track", 0.05, 3.0);
  g.front_wheel_x = r.number("rover.front_wheel_x", 0.0, 5.0);
  g.bogie_pivot_x = r.number("rover.bogie_pivot_x", -5.0, 5.0);
  g.bogie_pivot_z = r.number("rover.bogie_pivot_z", -5.0, 5.0);
  g.middle_wheel_x = r.number("rover.middle_wheel_x", -5.0, 5.0);
  g.rear_wheel_x = r.number("rover.rear_wheel_x", -5.0, 0.0);
  g.axle_z = r.number("rover.axle_z", -5.0, 0.0);
  g.body_length = r.number("rover.body_length", 0.05, 10.0);
  g.body_width = r.number("rover.body_width", 0.05, 10.0);
  g.belly_z = r.number("rover.belly_z", -5.0, 5.0);
  g.mass = r.number("rover.mass", 0.1, 10000.0);
  // Optional (configs written before it get the default above).
  if (r.has("rover.com_xyz")) g.com_xyz = r.vec3("rover.com_xyz", -5.0, 5.0);
  // The kinematics rely on this ordering along the body.
  if (!(g.rear_wheel_x < g.bogie_pivot_x && g.bogie_pivot_x < g.middle_wheel_x &&
        g.middle_wheel_x < g.front_wheel_x)) {
    r.fail("rover", "need rear_wheel_x < bogie_pivot_x < middle_wheel_x < front_wheel_x");
  }
  if (g.bogie_pivot_z <= g.axle_z) r.fail("rover.bogie_pivot_z", "must be above axle_z");
  if (g.belly_z <= g.axle_z - g.wheel_radius) {
    r.fail("rover.belly_z", "belly below the bottom of the wheels");
  }

  CameraConfig& cam = c.camera;
  cam.width = r.integer("camera.width", 8, 8192);
  cam.height = r.integer("camera.height", 8, 8192);
  cam.fx = r.number("camera.fx", 1.0, 1e5);
  cam.fy = r.number("camera.fy", 1.0, 1e5);
  cam.cx = r.number("camera.cx", 0.0, cam.width);
  cam.cy = r.number("camera.cy", 0.0, cam.height);
  cam.metres_per_unit = r.number("camera.metres_per_unit", 1e-5, 0.1);
  cam.min_range = r.number("camera.min_range", 0.0, 100.0);
  cam.max_range = r.number("camera.max_range", 0.1, 1000.0);
  if (cam.max_range <= cam.min_range) r.fail("camera.max_range", "must exceed camera.min_range");
  cam.rate = r.number("camera.rate", 0.1, 1000.0);
  cam.mount_xyz = r.vec3("camera.mount_xyz", -10.0, 10.0);
  cam.mount_rpy = r.vec3("camera.mount_rpy", -M_PI, M_PI);

  c.map.resolution = r.number("map.resolution", 0.005, 1.0);
  c.map.size_cells = r.integer("map.size_cells", 16, 8192);
  c.map.pose_max_gap = r.number("map.pose_max_gap", 0.001, 10.0);
  c.map.depth_noise_k = r.number("map.depth_noise_k", 0.0, 0.1);
  c.map.publish_rate = r.number("map.publish_rate", 0.0, 100.0);
  c.map.publish_cells = r.integer("map.publish_cells", 1, c.map.size_cells);
  // Optional (configs written before it fuse at the default).
  if (r.has("map.max_fusion_rate"))
    c.map.max_fusion_rate = r.number("map.max_fusion_rate", 0.0, 1000.0);
  if (r.has("map.registration")) {
    RegistrationConfig& rg = c.map.registration;
    rg.enabled = r.integer("map.registration.enabled", 0, 1) == 1;
    rg.stride = r.integer("map.registration.stride", 1, 64);
    rg.iterations = r.integer("map.registration.iterations", 1, 20);
    rg.min_points = r.integer("map.registration.min_points", 10, 1 << 24);
    rg.min_cell_count = r.integer("map.registration.min_cell_count", 1, 65535);
    rg.max_cell_std = r.number("map.registration.max_cell_std", 1e-4, 1.0);
    rg.max_posterior_ratio = r.number("map.registration.max_posterior_ratio", 0.01, 1.0);
    rg.max_offset_sigma = r.number("map.registration.max_offset_sigma", 0.5, 100.0);
    rg.max_range = r.number("map.registration.max_range", 0.1, 1000.0);
    rg.tilt_gain = r.number("map.registration.tilt_gain", 0.0, 1.0);
    rg.height_gain = r.number("map.registration.height_gain", 0.0, 1.0);
  }

  c.heading_bins = r.integer("headings.bins", 1, 1024);

  Channels& ch = c.channels;
  ch.depth = r.text("channels.depth", false);
  ch.pose = r.text("channels.pose", false);
  ch.chassis = r.text("channels.chassis", false);
  ch.elevation = r.text("channels.elevation", false);
  ch.traversability = r.text("channels.traversability", false);
  ch.query = r.text("channels.query", false);
  ch.reply = r.text("channels.reply", false);
  ch.status = r.text("channels.status", false);
  ch.truth = r.text("channels.truth", false);
  // Optional: configurations written before colour (and depth-only rovers)
  // have no colour channel.
  if (r.has("channels.color")) ch.color = r.text("channels.color", true);
  const std::string* all[] = {&ch.depth, &ch.pose,  &ch.chassis, &ch.elevation, &ch.traversability,
                              &ch.query, &ch.reply, &ch.status,  &ch.truth,     &ch.color};
  for (size_t i = 0; i < std::size(all); ++i) {
    // An unquoted YAML value keeps a trailing comment as part of the text.
    if (all[i]->find_first_of(" \t#") != std::string::npos)
      r.fail("channels", "channel name '" + *all[i] +
                             "' holds a space or '#' (a comment after an unquoted value?)");
    for (size_t j = i + 1; j < std::size(all); ++j) {
      if (!all[i]->empty() && *all[i] == *all[j])
        r.fail("channels", "channel name '" + *all[i] + "' used twice");
    }
  }

  OnboardConfig& ob = c.onboard;
  ob.lcm_url = r.text("onboard.lcm_url", true);
  if (r.has("onboard.image_lcm_url")) ob.image_lcm_url = r.text("onboard.image_lcm_url", true);
  ob.status_period = r.number("onboard.status_period", 0.01, 3600.0);
  ob.pose_rate = r.number("onboard.pose_rate", 0.1, 10000.0);
  ob.chassis_rate = r.number("onboard.chassis_rate", 0.1, 10000.0);
  ob.max_time_jump = r.number("onboard.max_time_jump", 0.01, 86400.0);
  if (r.has("onboard.reanchor_after"))
    ob.reanchor_after = r.integer("onboard.reanchor_after", 0, 100000);
  ob.max_depth_width = r.integer("onboard.max_depth_width", 8, 8192);
  ob.max_depth_height = r.integer("onboard.max_depth_height", 8, 8192);
  ob.max_query_poses = r.integer("onboard.max_query_poses", 1, 1000000);
  ob.memory_budget_mb = r.integer("onboard.memory_budget_mb", 1, 1 << 20);
  ob.refresh_nice = r.integer("onboard.refresh_nice", 0, 19);
  if (ob.max_depth_width < cam.width || ob.max_depth_height < cam.height) {
    r.fail("onboard.max_depth_width", "smaller than the configured camera image");
  }

  TraversabilityConfig& tv = c.traversability;
  tv.region_cells = r.integer("traversability.region_cells", 8, c.map.size_cells);
  tv.ahead = r.number("traversability.ahead", -100.0, 100.0);
  tv.refresh_rate = r.number("traversability.refresh_rate", 0.0, 100.0);
  tv.publish_stride = r.integer("traversability.publish_stride", 1, tv.region_cells);
  tv.publish_heading_stride = r.integer("traversability.publish_heading_stride", 1, c.heading_bins);
  tv.max_pose_age = r.number("traversability.max_pose_age", 0.001, 3600.0);
  tv.reuse_tolerance = r.number("traversability.reuse_tolerance", 0.0, 1.0);
  tv.height_tolerance = r.number("traversability.height_tolerance", 0.0, 0.1);
  if (r.has("traversability.appearance_reuse_tolerance"))
    tv.appearance_reuse_tolerance = r.number("traversability.appearance_reuse_tolerance", 0.0, 1.0);
  if (r.has("traversability.bound_confidence")) {
    tv.bound_confidence = r.number("traversability.bound_confidence", 0.0, 1.0);
    if (bound_level(tv.bound_confidence) < 0)
      r.fail("traversability.bound_confidence",
             "expected 0.95 or 0.99 (the levels models calibrate)");
  }
  if (r.has("traversability.bound_kind")) {
    const std::string k = r.text("traversability.bound_kind", false);
    if (!parse_bound_kind(k, &tv.bound_kind))
      r.fail("traversability.bound_kind", "expected worst_ground or marginal, got '" + k + "'");
  }
  if (c.heading_bins % tv.publish_heading_stride != 0)
    r.fail("traversability.publish_heading_stride", "must divide headings.bins");
  if (tv.region_cells % tv.publish_stride != 0)
    r.fail("traversability.publish_stride", "must divide traversability.region_cells");
  // The region must fit inside the map with its footprint margin.
  if (std::fabs(tv.ahead) + 0.5 * tv.region_cells * c.map.resolution + 0.5 >
      0.5 * c.map.size_cells * c.map.resolution)
    r.fail("traversability",
           "region (ahead + half its side + 0.5 m margin) does not fit in the map");

  c.model_path = r.text("model.path", true);
  c.model_inputs = r.text("model.inputs", false);
  if (c.model_inputs != "paper" && c.model_inputs != "extended" && c.model_inputs != "appearance")
    r.fail("model.inputs",
           "must be paper, extended or appearance (an oracle model is the trainer's: it needs "
           "the simulator's truth)");
  if (c.model_inputs == "appearance" && c.channels.color.empty())
    r.fail("model.inputs", "appearance needs the colour stream, and channels.color is empty");
  ExperienceConfig& e = c.experience;
  e.enabled = r.integer("experience.enabled", 0, 1) != 0;
  e.site = r.number("experience.site", 0.01, 2.0);
  e.sectors = r.integer("experience.sectors", 1, 64);
  e.neighbours = r.integer("experience.neighbours", 1, 64);
  e.spacing = r.number("experience.spacing", 0.0, 10.0);
  e.world_frame = r.text("experience.world_frame", false);
  e.path = r.text("experience.path", true);
  if (r.has("experience.appearance")) e.appearance = r.integer("experience.appearance", 0, 1) != 0;
  if (r.has("experience.appearance_prototypes"))
    e.appearance_prototypes = r.integer("experience.appearance_prototypes", 2, 4096);
  if (r.has("experience.appearance_max_count"))
    e.appearance_max_count = r.number("experience.appearance_max_count", 1.0, 1e6);
  LimitsConfig& lim = c.limits;
  if (r.has("limits.max_tilt")) lim.max_tilt = r.number("limits.max_tilt", 0.01, 1.5);
  if (r.has("limits.max_bogie")) lim.max_bogie = r.number("limits.max_bogie", 0.01, 1.5);
  if (r.has("limits.max_rocker")) lim.max_rocker = r.number("limits.max_rocker", 0.01, 1.5);
  if (r.has("limits.min_clearance")) lim.min_clearance = r.number("limits.min_clearance", 0.0, 1.0);
  if (r.has("limits.min_tip_margin"))
    lim.min_tip_margin = r.number("limits.min_tip_margin", 0.0, 1.5);
  return c;
}

namespace {
struct ValueHash : Fnv1a64 {
  void num(double v) { add(&v, sizeof v); }
  void num(int v) { add(&v, sizeof v); }
};
}  // namespace

uint64_t model_relevant_hash(const Config& c) {
  ValueHash f;
  const RoverGeometry& g = c.rover;
  for (double v : {g.wheel_radius, g.wheel_width, g.half_track, g.front_wheel_x, g.bogie_pivot_x,
                   g.bogie_pivot_z, g.middle_wheel_x, g.rear_wheel_x, g.axle_z, g.body_length,
                   g.body_width, g.belly_z, g.mass}) {
    f.num(v);
  }
  // Only the rim enters, so that models fitted before it existed (on the
  // patch) keep their hash under `wheel_contact: patch`.
  if (g.contact == WheelContact::kRim) f.num(1.0);
  const CameraConfig& k = c.camera;
  f.num(k.width);
  f.num(k.height);
  for (double v : {k.fx, k.fy, k.cx, k.cy, k.metres_per_unit, k.min_range, k.max_range}) f.num(v);
  for (double v : k.mount_xyz) f.num(v);
  for (double v : k.mount_rpy) f.num(v);
  f.num(c.map.resolution);
  f.num(c.map.size_cells);
  f.num(c.heading_bins);
  return f.h;
}

std::vector<std::string> config_file_keys(const std::string& path) {
  try {
    cv::FileStorage fs;
    open_document(path, &fs);
    std::vector<std::string> keys;
    if (fs.root().isMap()) collect_keys(fs.root(), "", &keys);
    return keys;
  } catch (const ConfigError&) {
    throw;
  } catch (const std::exception& e) {
    throw ConfigError(path, "", std::string("malformed (") + e.what() + ")");
  }
}

Config load_config(const std::string& path) {
  // OpenCV's parser and node accessors throw their own exceptions (an
  // assertion, std::length_error) on some malformed documents (found by
  // fuzzing): every one becomes a ConfigError naming the file.
  try {
    return read_config(path);
  } catch (const ConfigError&) {
    throw;
  } catch (const std::exception& e) {
    throw ConfigError(path, "", std::string("malformed (") + e.what() + ")");
  }
}

}  // namespace r2d
