// r2d configuration: one file, validated once at start-up.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/model/r2d_bounds.hpp"

namespace r2d {

// Rocker-bogie geometry. x along the body, z relative to the rocker pivot,
// both at the nominal pose (flat ground, every joint at zero).
// How DEM-Kin rests a wheel on the grid's cells.
enum class WheelContact : uint8_t {
  // The rim over the wheel's whole length: each cell under it lifts the
  // wheel by its height less the rim's rise above the lowest point there,
  // as a rigid wheel of that radius meets a step ahead of its axle.
  kRim,
  // A flat ground patch a third of a diameter long under the axle (models
  // trained before the rim keep their config hash with it).
  kPatch,
};

struct RoverGeometry {
  WheelContact contact = WheelContact::kRim;
  double wheel_radius;
  double wheel_width;
  double half_track;
  double front_wheel_x;
  double bogie_pivot_x;
  double bogie_pivot_z;
  double middle_wheel_x;
  double rear_wheel_x;
  double axle_z;
  double body_length;
  double body_width;
  double belly_z;
  double mass;
  // Centre of mass in the body frame (m): what the static tip-over margin
  // stands on. Not part of any model (nothing learnt depends on it).
  std::array<double, 3> com_xyz{0.02, 0.0, 0.06};
};

struct CameraConfig {
  int width;
  int height;
  double fx, fy, cx, cy;
  double metres_per_unit;
  double min_range;
  double max_range;
  double rate;
  std::array<double, 3> mount_xyz;
  std::array<double, 3> mount_rpy;
};

// Each depth frame's small height and tilt offset, estimated against the
// well-observed cells it overlaps and removed before it is fused (see
// FrameAligner). Optional in the file: a config without it gets these values.
struct RegistrationConfig {
  bool enabled = true;
  int stride = 4;                    // px, subsample of the frame in both directions
  int iterations = 3;                // Gauss-Newton steps
  int min_points = 300;              // overlapping points needed to try
  int min_cell_count = 3;            // observations a map cell needs to serve as reference
  double max_cell_std = 0.02;        // m, and the largest standard deviation it may have
  double max_posterior_ratio = 0.5;  // posterior / prior std allowed along any direction
  double max_offset_sigma = 4.0;     // largest accepted offset, in the pose's standard deviations
  double max_range = 3.0;            // m, depth beyond which points take no part
  double tilt_gain = 0.9;            // share of the estimated tilt applied
  double height_gain = 0.9;          // share of the estimated height offset applied
};

struct MapConfig {
  double resolution;
  int size_cells;
  double pose_max_gap;
  double depth_noise_k;  // sigma_depth = k * Z^2
  double publish_rate;   // Hz; 0 = never
  int publish_cells;     // side of the published window, centred on the rover
  // Hz; 0 = every frame. A 30 Hz camera on a rover at 0.2 m/s sees the same
  // ground from 7 mm further on each frame: fusing each costs 13 % of a core
  // and adds views that share the pose error, not new ground.
  double max_fusion_rate = 10.0;
  RegistrationConfig registration;
};

struct Channels {
  std::string depth, pose, chassis;
  std::string color;  // "" (optional key): a depth-only rover, no colour channel
  std::string elevation, traversability;
  std::string query, reply;
  std::string status, truth;
};

struct OnboardConfig {
  std::string lcm_url;
  // Depth and colour frames' own LCM provider ("": lcm_url's). Optional key.
  std::string image_lcm_url;
  double status_period;
  double pose_rate;      // Hz, nominal; used to estimate lost messages
  double chassis_rate;   // Hz, nominal
  double max_time_jump;  // s, largest forward step of utime accepted at once
  // Consecutive messages older than a stream's last accepted utime after
  // which the stream is taken to have stepped back (a clock correction) and
  // is re-anchored; 0: never (the stream waits until its time passes the
  // last accepted one). Optional key: absent is the default's 10.
  int reanchor_after = 10;
  int max_depth_width;
  int max_depth_height;
  int max_query_poses;
  int memory_budget_mb;  // start-up refuses buffers beyond it
  int refresh_nice;  // nice of the live refresh worker (0-19): below the inputs and the rover's own
                     // processes
};

// The region ahead of the rover whose traversability the onboard process
// keeps, and what it publishes of it.
struct TraversabilityConfig {
  int region_cells;            // side of the square region, in grid cells
  double ahead;                // m, region centre ahead of the rover along its heading
  double refresh_rate;         // Hz
  int publish_stride;          // every n-th cell in x and y is published
  int publish_heading_stride;  // every n-th heading bin is published
  double max_pose_age;         // s, older than this the predictions are flagged stale
  double
      reuse_tolerance;  // R2D-TTE inputs moved less than this (in input std) keep their correction
  double height_tolerance;  // m, a map cell the region uses moved less than this is not recomputed
  // The same as reuse_tolerance for the appearance descriptors (in input
  // std): fused colour moves a little with every frame the camera adds.
  double appearance_reuse_tolerance = 0.25;
  // The confidence of the published bounds (core/model/r2d_bounds.hpp).
  double bound_confidence = 0.95;
  // Which bound (core/model/r2d_bounds.hpp): on each kind of ground, or
  // over ground mixed as in training.
  BoundKind bound_kind = BoundKind::kWorstGround;
};

// The rover's own experience (core/experience).
struct ExperienceConfig {
  bool enabled;             // take in and use it (needs a model with an experience kernel)
  double site;              // m, edge of a site's cell
  int sectors;              // heading sectors per cell
  int neighbours;           // sites a prediction rests on, at most
  double spacing;           // m of travel between states taken in
  std::string world_frame;  // tag of the frame poses are in: saved experience must match
  std::string path;         // saved at shutdown and loaded at start-up; "" = kept in memory only
  // Experience in appearance space (optional keys): used when the model
  // learnt its kernel and channels.color is set; saved beside path
  // (PATH.appearance).
  bool appearance = true;
  int appearance_prototypes = 64;     // prototypes held at most
  double appearance_max_count = 200;  // states a prototype remembers (older ones fade)
};

// What the rover must not exceed at a pose: the limits a verdict checks
// the bounds against (core/verdict.hpp), as flight planners check tilt,
// suspension travel and belly clearance (Otsu et al., "Fast approximate
// clearance evaluation for rovers with articulated suspension systems",
// JFR 37(5), 2020). The section and its keys are optional; the defaults are
// assumed, not measured on any rover: set them from the vehicle.
struct LimitsConfig {
  double max_tilt = 0.5236;        // rad, body z from vertical (30 deg)
  double max_bogie = 0.6;          // rad, |bogie angle| either way
  double max_rocker = 0.35;        // rad, |rocker angle| (the differential: rocker_diff = 2x)
  double min_clearance = 0.03;     // m, belly over the terrain under it
  double min_tip_margin = 0.1745;  // rad, static tip-over margin (10 deg)
};

struct Config {
  std::string source;  // file it was read from
  RoverGeometry rover;
  CameraConfig camera;
  MapConfig map;
  int heading_bins;
  Channels channels;
  OnboardConfig onboard;
  TraversabilityConfig traversability;
  std::string model_path;
  // The inputs a model trained for this configuration takes: "paper" (the
  // paper's) or "extended" (plus the terrain descriptors); a model with
  // others is refused onboard.
  std::string model_inputs;
  ExperienceConfig experience;
  LimitsConfig limits;

  // Largest raw depth payload the onboard process accepts, in bytes.
  int64_t max_depth_bytes() const {
    return int64_t{2} * onboard.max_depth_width * onboard.max_depth_height;
  }
  // ... and colour payload (RGB8, the depth frame's size).
  int64_t max_color_bytes() const {
    return int64_t{3} * onboard.max_depth_width * onboard.max_depth_height;
  }
  // The largest input message payload of either.
  int64_t max_image_bytes() const { return std::max(max_depth_bytes(), max_color_bytes()); }
  int64_t max_time_jump_us() const { return static_cast<int64_t>(onboard.max_time_jump * 1e6); }
};

// Thrown for any unreadable, missing or out-of-range field. what() names the
// file and the dotted field path, e.g. "r2d.yaml: rover.wheel_radius: ...".
class ConfigError : public std::runtime_error {
 public:
  ConfigError(const std::string& file, const std::string& field, const std::string& problem);
  const std::string& file() const { return file_; }
  const std::string& field() const { return field_; }
  const std::string& problem() const { return problem_; }

 private:
  std::string file_, field_, problem_;
};

Config load_config(const std::string& path);

// Every key of a configuration file by dotted path, mappings included
// ("map.registration", "map.registration.stride"), in file order; read and
// checked as load_config reads it (ConfigError if it cannot be).
std::vector<std::string> config_file_keys(const std::string& path);

// 64-bit FNV-1a over the validated values that a trained model depends on
// (rover geometry, camera, map, heading bins); comments, channel names and
// onboard limits do not change it.
uint64_t model_relevant_hash(const Config& c);

}  // namespace r2d
