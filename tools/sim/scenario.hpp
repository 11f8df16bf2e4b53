// What r2d-sim simulates: areas of terrain, the route the rover drives,
// and the sensors' rates and errors. Built-in presets, or a YAML/JSON file
// with the same fields (see README "Simulator").
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "appearance.hpp"

namespace r2d::sim {

struct AreaSpec {
  std::string name = "area";
  double x0 = 0, y0 = 0, size_x = 6, size_y = 6;  // m, world rectangle
  // Base shape.
  double undulation_amp = 0.05;        // m
  double undulation_wavelength = 2.0;  // m
  double slope_x = 0, slope_y = 0;     // rise per metre
  // The cross slope (rise per metre along y) at the area's far x edge: the
  // slope goes linearly from slope_y at x0 to this at x0 + size_x, a flank
  // that steepens along the route (NaN: slope_y throughout, a plane).
  double slope_y_end = std::numeric_limits<double>::quiet_NaN();
  std::string base_mesh;  // OBJ/PLY/STL replacing the procedural base where it covers
  // Materials.
  double bedrock_fraction = 0.2;
  double sand_fraction = 0.2;
  double bedrock_roughness = 0.01;  // m
  // Size of the sand and bedrock patches: multiplies their pattern's
  // wavelengths (1.5 m for sand, 1.2 m for bedrock).
  double patch_scale = 1.0;
  double soil_softness_min = 0.7, soil_softness_max = 1.5;
  double sand_softness_min = 0.8, sand_softness_max = 2.0;
  double ripple_amp = 0.012;        // m
  double ripple_wavelength = 0.15;  // m
  double ripple_direction = 0.4;    // rad
  // Rocks.
  double rock_density = 0.4;                // single rocks per m^2
  double rock_min = 0.03, rock_max = 0.14;  // m, footprint radius
  double loose_single_fraction = 0.15;
  int piles = 2;
  int pile_rocks = 9;
  double pile_radius = 0.3;  // m
  double pile_loose_probability = 0.7;
  double pile_rock_min = 0.04, pile_rock_max = 0.08;  // m
  // Centres (relative to x0, y0) of the first piles, e.g. on the route so the
  // rover meets them; the rest are placed at random.
  std::vector<std::array<double, 2>> pile_sites;
};

// One leg of the route. kGoto: turn in place to face (a, b), then drive
// there. kArc: drive an arc of radius a (m) through angle b (rad, > 0 left).
// kTurn: turn in place by a (rad).
struct RouteLeg {
  enum Kind { kGoto, kArc, kTurn } kind = kGoto;
  double a = 0, b = 0;
};

struct SensorSpec {
  double camera_rate = 30;         // Hz (overrides camera.rate in the log's config)
  double pose_rate = 50;           // Hz
  double chassis_rate = 50;        // Hz
  double depth_noise_k = 1.5e-3;   // sigma = k * Z^2 (Khoshelham & Elberink 2012)
  double disparity_fb = 39.4;      // px*m: focal length x baseline of the structured light
  double disparity_step = 0.125;   // px: disparity quantisation
  double dropout = 0.005;          // random missing pixels
  double pose_pos_sigma = 0.02;    // m, slowly varying (Gauss-Markov, 2 s)
  double pose_att_sigma = 0.0175;  // rad
  double encoder_sigma = 0.005;    // rad
  double encoder_step = 0.0017;    // rad, quantisation
  bool png = true;                 // PNG-compress depth and colour on the wire
  bool color = true;               // a colour frame beside every depth frame (channels.color)
};

// Detail of the real wheel that DEM-Kin's smooth cylinder leaves out. A
// grousered wheel stands on its grouser tips on rigid ground: its axle rides
// h above a smooth wheel's when a tip is straight below, and sags by
// (r + h)(1 - cos(pi / N)) between two tips, while on a rock edge a tip, not
// the rim, meets the edge. Proportions of a flight wheel (MSL Curiosity:
// 0.50 m diameter, grousers protruding 7.5 mm, spaced 15 degrees; NASA/JPL,
// "Diagram of a Curiosity wheel", The Planetary Society image library):
// `--wheel grousered` scales them to the configured radius (h = 0.03 r, 24).
struct WheelSpec {
  int grousers = 0;           // across the rim, evenly spaced; 0 = a smooth wheel
  double grouser_height = 0;  // m, protrusion beyond the rim
};

struct ScenarioSpec {
  std::string name = "custom";
  uint64_t seed = 1;
  double resolution = 0.01;          // m, fine terrain grid
  double speed = 0.12;               // m/s
  double turn_rate = 0.3;            // rad/s
  double gravity = 9.81;             // m/s^2 (the Marsyard is on Earth)
  double soil_softness_scale = 1.0;  // multiplies every area's softness (harsh > 1)
  double start_x = 0, start_y = 0, start_heading = 0;
  std::vector<AreaSpec> areas;
  std::vector<RouteLeg> route;
  SensorSpec sensors;
  WheelSpec wheel;
  AppearanceSpec appearance;
};

// The grousered wheel of WheelSpec's source, scaled to a wheel of radius r.
WheelSpec grousered_wheel(double wheel_radius);

// "train", "validate", "harsh", "slope", "revisit", "newsite", "tiny"; throws
// std::invalid_argument otherwise.
ScenarioSpec preset_scenario(const std::string& name, uint64_t seed);
const std::vector<std::string>& preset_names();
// Reads a scenario file; errors name the file and the field.
ScenarioSpec load_scenario(const std::string& path, uint64_t seed);
// Writes a scenario in the file format (e.g. to start from a preset).
void save_scenario(const ScenarioSpec& s, const std::string& path);

}  // namespace r2d::sim
