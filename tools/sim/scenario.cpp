#include "scenario.hpp"

#include <cmath>
#include <fstream>
#include <opencv2/core.hpp>
#include <stdexcept>

#include "core/file_output.hpp"

namespace r2d::sim {

namespace {

RouteLeg go(double x, double y) { return RouteLeg{RouteLeg::kGoto, x, y}; }

// A drive over one area: two lanes in opposite directions, a crossing with
// an arc, and a second pass over the first lane the other way round, so that
// the same ground is driven at several headings and over its own ruts.
// Validation drives one lane only.
void cover_area(const AreaSpec& a, std::vector<RouteLeg>& r, bool full) {
  const double x0 = a.x0 + 0.6, x1 = a.x0 + a.size_x - 0.6;
  const double y0 = a.y0 + 0.6, y1 = a.y0 + a.size_y - 0.6;
  const double ya = a.y0 + 0.33 * a.size_y, yb = a.y0 + 0.67 * a.size_y;
  const double xm = a.x0 + 0.5 * a.size_x;
  r.push_back(go(x0, ya));
  r.push_back(go(x1, ya));
  if (!full) return;
  r.push_back(go(x1, yb));
  r.push_back(go(x0, yb));
  r.push_back(go(xm, y1));
  r.push_back(go(xm, y0 + 0.8));
  r.push_back(RouteLeg{RouteLeg::kArc, 0.8, M_PI / 2});
  r.push_back(go(x1, ya));
  r.push_back(go(x0, ya));
}

AreaSpec rocky(double x0, double) {
  AreaSpec a;
  a.name = "rocky";
  a.x0 = x0;
  a.bedrock_fraction = 0.45;
  a.sand_fraction = 0.08;
  a.undulation_amp = 0.06;
  a.rock_density = 0.7;
  a.loose_single_fraction = 0.1;
  a.piles = 1;
  a.pile_loose_probability = 0.3;
  return a;
}

AreaSpec sandy(double x0, double) {
  AreaSpec a;
  a.name = "sandy";
  a.x0 = x0;
  a.bedrock_fraction = 0.05;
  a.sand_fraction = 0.6;
  a.undulation_amp = 0.04;
  a.ripple_amp = 0.015;
  a.sand_softness_min = 1.0;
  a.sand_softness_max = 2.5;
  a.rock_density = 0.15;
  a.loose_single_fraction = 0.4;
  a.piles = 1;
  return a;
}

AreaSpec piles(double x0, double size) {
  AreaSpec a;
  a.name = "piles";
  a.x0 = x0;
  // Two piles on the first lane, one on the second: the rover meets them.
  a.pile_sites = {
      {{0.45 * size, 0.33 * size}}, {{0.75 * size, 0.33 * size}}, {{0.3 * size, 0.67 * size}}};
  a.bedrock_fraction = 0.15;
  a.sand_fraction = 0.2;
  a.rock_density = 0.3;
  a.piles = 5;
  a.pile_rocks = 10;
  a.pile_loose_probability = 0.6;
  return a;
}

}  // namespace

const std::vector<std::string>& preset_names() {
  static const std::vector<std::string> names = {"train",   "validate", "harsh", "slope",
                                                 "revisit", "newsite",  "tiny"};
  return names;
}

ScenarioSpec preset_scenario(const std::string& name, uint64_t seed) {
  ScenarioSpec s;
  s.name = name;
  s.seed = seed;
  if (name == "train" || name == "validate") {
    const bool train = name == "train";
    // Held-out terrain of the same kinds: validation draws other seeds.
    if (!train) s.seed = seed + 1000;
    const double size = train ? 5.0 : 4.0;
    s.areas = {rocky(0, size), sandy(size + 2, size), piles(2 * (size + 2), size)};
    for (AreaSpec& a : s.areas) a.size_x = a.size_y = size;
    s.start_x = 0.6;
    s.start_y = 0.33 * size;
    for (const AreaSpec& a : s.areas) cover_area(a, s.route, train);
    s.sensors.camera_rate = train ? 3 : 6;
    s.appearance.sun_elevation = train ? 55 : 40;
    s.appearance.sun_azimuth = train ? 120 : 215;
  } else if (name == "newsite") {
    // Held out: the three kinds of terrain of train and validate on other
    // seeds, at a site whose sand is the darker, less red soil of the same
    // table (Smith et al. 1997, "dark soil"), under another sun: ground that
    // looks unlike the training site's where it matters most.
    s.seed = seed + 4000;
    const double size = 4.0;
    s.areas = {rocky(0, size), sandy(size + 2, size), piles(2 * (size + 2), size)};
    for (AreaSpec& a : s.areas) a.size_x = a.size_y = size;
    s.start_x = 0.6;
    s.start_y = 0.33 * size;
    for (const AreaSpec& a : s.areas) cover_area(a, s.route, false);
    s.sensors.camera_rate = 6;
    s.appearance.sand = "dark_soil";
    s.appearance.sun_elevation = 45;
    s.appearance.sun_azimuth = 250;
  } else if (name == "harsh") {
    AreaSpec a;
    a.name = "harsh";
    a.size_x = 5;
    a.size_y = 4;
    a.bedrock_fraction = 0.05;
    a.sand_fraction = 0.7;
    a.sand_softness_min = 3.0;
    a.sand_softness_max = 6.0;
    a.ripple_amp = 0.025;
    a.ripple_wavelength = 0.2;
    a.rock_density = 0.3;
    a.loose_single_fraction = 0.7;
    a.rock_max = 0.12;
    a.piles = 4;
    a.pile_rocks = 12;
    a.pile_loose_probability = 1.0;
    a.pile_rock_min = 0.05;
    a.pile_rock_max = 0.1;
    a.pile_sites = {{{2.0, 1.3}}, {{3.4, 2.7}}};  // on the route
    s.areas = {a};
    s.start_x = 0.6;
    s.start_y = 1.3;
    s.route = {go(4.4, 1.3), go(4.4, 2.7), go(0.6, 2.7)};
    s.sensors.camera_rate = 6;
    s.appearance.sun_elevation = 62;
    s.appearance.sun_azimuth = 300;
  } else if (name == "slope") {
    // A third held-out layout: one area on a slope (about 4 degrees up +x,
    // 2 across), sand patches among embedded and loose rocks, driven up,
    // across and diagonally down, so that the rover meets roll and pitch
    // it rarely saw in training. Other seeds than every other preset.
    s.seed = seed + 2000;
    AreaSpec a;
    a.name = "slope";
    a.size_x = 7;
    a.size_y = 5;
    a.slope_x = 0.07;
    a.slope_y = 0.035;
    a.undulation_amp = 0.05;
    a.bedrock_fraction = 0.15;
    a.sand_fraction = 0.35;
    a.sand_softness_min = 1.0;
    a.sand_softness_max = 3.0;
    a.rock_density = 0.4;
    a.loose_single_fraction = 0.3;
    a.piles = 3;
    a.pile_loose_probability = 0.6;
    a.pile_sites = {{{3.4, 1.1}}, {{5.9, 2.8}}};  // on the route
    s.areas = {a};
    s.start_x = 0.6;
    s.start_y = 1.0;
    s.route = {go(6.2, 1.2), go(5.5, 4.0), go(0.8, 2.6)};
    s.sensors.camera_rate = 6;
    s.appearance.sun_elevation = 35;
    s.appearance.sun_azimuth = 60;
  } else if (name == "revisit") {
    // Held out: a strip of three 3 m areas whose sand and bedrock patches
    // are small, middling and large, with loose and embedded rocks; the
    // route drives a lane, a parallel lane back, the first lane again the
    // same way, and a crossing: ground driven before, at the same heading,
    // the other way and across.
    s.seed = seed + 3000;
    const double scales[3] = {0.4, 1.0, 2.2};
    for (int k = 0; k < 3; ++k) {
      AreaSpec a;
      a.name = "patches" + std::to_string(k + 1);
      a.x0 = 3.0 * k;
      a.size_x = 3.0;
      a.size_y = 3.6;
      a.patch_scale = scales[k];
      a.bedrock_fraction = 0.15;
      a.sand_fraction = 0.4;
      a.sand_softness_min = 1.0;
      a.sand_softness_max = 3.0;
      a.rock_density = 0.5;
      a.loose_single_fraction = 0.5;
      a.piles = 1;
      a.pile_loose_probability = 0.7;
      a.pile_sites = {{{1.5, 1.2}}};  // on the first lane
      s.areas.push_back(a);
    }
    s.start_x = 0.6;
    s.start_y = 1.2;
    s.route = {go(8.4, 1.2), go(8.4, 2.4), go(0.6, 2.4), go(0.6, 1.2),
               go(8.4, 1.2), go(4.5, 3.0), go(0.6, 1.6)};
    s.sensors.camera_rate = 6;
    s.appearance.sun_elevation = 48;
    s.appearance.sun_azimuth = 20;
  } else if (name == "tiny") {
    AreaSpec a;
    a.name = "tiny";
    a.size_x = 3.5;
    a.size_y = 2.5;
    a.sand_fraction = 0.4;
    a.piles = 1;
    a.pile_loose_probability = 1.0;
    s.areas = {a};
    s.start_x = 0.5;
    s.start_y = 1.25;
    s.speed = 0.2;
    s.route = {go(2.3, 1.25), RouteLeg{RouteLeg::kTurn, 0.4, 0}};
    s.sensors.camera_rate = 5;
    // Depth only: the live tests replay it over UDP at twice real time, where
    // half a megabyte of colour per frame would crowd out the small messages.
    // `r2d-sim --color on` adds it.
    s.sensors.color = false;
  } else {
    throw std::invalid_argument("unknown scenario preset '" + name + "'");
  }
  return s;
}

namespace {

struct Reader {
  const cv::FileNode root;
  const std::string file;
  [[noreturn]] void fail(const std::string& field, const std::string& why) const {
    throw std::runtime_error(file + ": " + field + ": " + why);
  }
  // Optional number: keeps `v` when absent.
  void num(const cv::FileNode& n, const std::string& key, const std::string& path, double& v,
           double lo, double hi) const {
    const cv::FileNode f = n[key];
    if (f.empty() || f.isNone()) return;
    if (!f.isReal() && !f.isInt()) fail(path + key, "expected a number");
    v = f.real();
    if (!(v >= lo && v <= hi))
      fail(path + key, "value outside [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  }
  void integer(const cv::FileNode& n, const std::string& key, const std::string& path, int& v,
               int lo, int hi) const {
    double d = v;
    num(n, key, path, d, lo, hi);
    if (d != std::floor(d)) fail(path + key, "expected an integer");
    v = static_cast<int>(d);
  }
  void text(const cv::FileNode& n, const std::string& key, std::string& v) const {
    const cv::FileNode f = n[key];
    if (!f.empty() && f.isString()) v = f.string();
  }
};

}  // namespace

WheelSpec grousered_wheel(double wheel_radius) {
  // 7.5 mm on a 250 mm radius, every 15 degrees.
  return WheelSpec{24, wheel_radius * 7.5 / 250.0};
}

ScenarioSpec load_scenario(const std::string& path, uint64_t seed) {
  cv::FileStorage fs;
  try {
    if (!std::ifstream(path)) throw std::runtime_error(path + ": cannot open file");
    fs.open(path, cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw std::runtime_error(path + ": not valid YAML/JSON: " + e.what());
  }
  if (!fs.isOpened()) throw std::runtime_error(path + ": not valid YAML/JSON");
  const Reader rd{fs.root(), path};
  ScenarioSpec s;
  s.seed = seed;
  const cv::FileNode r = fs.root();
  rd.text(r, "name", s.name);
  rd.num(r, "resolution", "", s.resolution, 0.002, 0.05);
  rd.num(r, "speed", "", s.speed, 0.01, 2.0);
  rd.num(r, "turn_rate", "", s.turn_rate, 0.01, 3.0);
  rd.num(r, "gravity", "", s.gravity, 0.1, 30.0);
  rd.num(r, "soil_softness_scale", "", s.soil_softness_scale, 0.1, 20.0);
  rd.num(r, "start_x", "", s.start_x, -1e4, 1e4);
  rd.num(r, "start_y", "", s.start_y, -1e4, 1e4);
  rd.num(r, "start_heading", "", s.start_heading, -10, 10);
  const cv::FileNode sn = r["sensors"];
  if (sn.isMap()) {
    SensorSpec& q = s.sensors;
    rd.num(sn, "camera_rate", "sensors.", q.camera_rate, 0.1, 100);
    rd.num(sn, "pose_rate", "sensors.", q.pose_rate, 1, 1000);
    rd.num(sn, "chassis_rate", "sensors.", q.chassis_rate, 1, 1000);
    rd.num(sn, "depth_noise_k", "sensors.", q.depth_noise_k, 0, 0.1);
    rd.num(sn, "disparity_fb", "sensors.", q.disparity_fb, 1, 1000);
    rd.num(sn, "disparity_step", "sensors.", q.disparity_step, 0, 2);
    rd.num(sn, "dropout", "sensors.", q.dropout, 0, 1);
    rd.num(sn, "pose_pos_sigma", "sensors.", q.pose_pos_sigma, 0, 1);
    rd.num(sn, "pose_att_sigma", "sensors.", q.pose_att_sigma, 0, 0.5);
    rd.num(sn, "encoder_sigma", "sensors.", q.encoder_sigma, 0, 0.5);
    rd.num(sn, "encoder_step", "sensors.", q.encoder_step, 0, 0.5);
    double png = q.png ? 1 : 0;
    rd.num(sn, "png", "sensors.", png, 0, 1);
    q.png = png != 0;
    double color = q.color ? 1 : 0;
    rd.num(sn, "color", "sensors.", color, 0, 1);
    q.color = color != 0;
  }
  const cv::FileNode ap = r["appearance"];
  if (ap.isMap()) {
    AppearanceSpec& a = s.appearance;
    for (auto [key, field] :
         {std::pair{"sand", &a.sand}, std::pair{"soil", &a.soil}, std::pair{"bedrock", &a.bedrock},
          std::pair{"rock", &a.rock}, std::pair{"dust", &a.dust}}) {
      rd.text(ap, key, *field);
      try {
        spectral_unit(*field);
      } catch (const std::invalid_argument& e) {
        rd.fail(std::string("appearance.") + key, e.what());
      }
    }
    rd.num(ap, "sun_elevation", "appearance.", a.sun_elevation, 5, 90);
    rd.num(ap, "sun_azimuth", "appearance.", a.sun_azimuth, -360, 360);
    rd.num(ap, "sky_fraction", "appearance.", a.sky_fraction, 0, 1);
    double conf = a.confounders ? 1 : 0;
    rd.num(ap, "confounders", "appearance.", conf, 0, 1);
    a.confounders = conf != 0;
  } else if (!ap.empty()) {
    rd.fail("appearance", "expected a map");
  }
  const cv::FileNode wn = r["wheel"];
  if (wn.isMap()) {
    double n = s.wheel.grousers;
    rd.num(wn, "grousers", "wheel.", n, 0, 120);
    if (n != std::floor(n) || (n > 0 && n < 3))
      rd.fail("wheel.grousers", "expected 0 (smooth) or a whole number 3..120");
    s.wheel.grousers = static_cast<int>(n);
    rd.num(wn, "grouser_height", "wheel.", s.wheel.grouser_height, 0, 0.05);
  } else if (!wn.empty()) {
    rd.fail("wheel", "expected a map {grousers, grouser_height}");
  }
  const cv::FileNode an = r["areas"];
  if (!an.isSeq() || an.size() == 0) rd.fail("areas", "expected a non-empty list of areas");
  for (size_t k = 0; k < an.size(); ++k) {
    const cv::FileNode n = an[static_cast<int>(k)];
    const std::string p = "areas[" + std::to_string(k) + "].";
    AreaSpec a;
    rd.text(n, "name", a.name);
    rd.num(n, "x0", p, a.x0, -1e4, 1e4);
    rd.num(n, "y0", p, a.y0, -1e4, 1e4);
    rd.num(n, "size_x", p, a.size_x, 0.5, 200);
    rd.num(n, "size_y", p, a.size_y, 0.5, 200);
    rd.num(n, "undulation_amp", p, a.undulation_amp, 0, 2);
    rd.num(n, "undulation_wavelength", p, a.undulation_wavelength, 0.1, 100);
    rd.num(n, "slope_x", p, a.slope_x, -1, 1);
    rd.num(n, "slope_y", p, a.slope_y, -1, 1);
    rd.num(n, "slope_y_end", p, a.slope_y_end, -1, 1);
    rd.text(n, "base_mesh", a.base_mesh);
    rd.num(n, "bedrock_fraction", p, a.bedrock_fraction, 0, 1);
    rd.num(n, "sand_fraction", p, a.sand_fraction, 0, 1);
    rd.num(n, "bedrock_roughness", p, a.bedrock_roughness, 0, 0.2);
    rd.num(n, "patch_scale", p, a.patch_scale, 0.1, 10);
    rd.num(n, "soil_softness_min", p, a.soil_softness_min, 0.05, 50);
    rd.num(n, "soil_softness_max", p, a.soil_softness_max, a.soil_softness_min, 50);
    rd.num(n, "sand_softness_min", p, a.sand_softness_min, 0.05, 50);
    rd.num(n, "sand_softness_max", p, a.sand_softness_max, a.sand_softness_min, 50);
    rd.num(n, "ripple_amp", p, a.ripple_amp, 0, 0.2);
    rd.num(n, "ripple_wavelength", p, a.ripple_wavelength, 0.02, 5);
    rd.num(n, "ripple_direction", p, a.ripple_direction, -10, 10);
    rd.num(n, "rock_density", p, a.rock_density, 0, 20);
    rd.num(n, "rock_min", p, a.rock_min, 0.005, 1);
    rd.num(n, "rock_max", p, a.rock_max, a.rock_min, 2);
    rd.num(n, "loose_single_fraction", p, a.loose_single_fraction, 0, 1);
    rd.integer(n, "piles", p, a.piles, 0, 1000);
    rd.integer(n, "pile_rocks", p, a.pile_rocks, 1, 200);
    rd.num(n, "pile_radius", p, a.pile_radius, 0.05, 5);
    rd.num(n, "pile_loose_probability", p, a.pile_loose_probability, 0, 1);
    rd.num(n, "pile_rock_min", p, a.pile_rock_min, 0.005, 1);
    rd.num(n, "pile_rock_max", p, a.pile_rock_max, a.pile_rock_min, 2);
    const cv::FileNode sites = n["pile_sites"];
    if (!sites.empty()) {
      if (!sites.isSeq() || sites.size() % 2 != 0)
        rd.fail(p + "pile_sites", "expected [x, y, x, y, ...]");
      for (size_t q = 0; q + 1 < sites.size(); q += 2) {
        a.pile_sites.push_back(
            {sites[static_cast<int>(q)].real(), sites[static_cast<int>(q + 1)].real()});
      }
    }
    s.areas.push_back(a);
  }
  const cv::FileNode rn = r["route"];
  if (!rn.isSeq() || rn.size() == 0) rd.fail("route", "expected a non-empty list of legs");
  for (size_t k = 0; k < rn.size(); ++k) {
    const cv::FileNode n = rn[static_cast<int>(k)];
    const std::string p = "route[" + std::to_string(k) + "]";
    auto pair = [&](const char* key, RouteLeg::Kind kind) {
      const cv::FileNode v = n[key];
      if (v.empty()) return false;
      if (!v.isSeq() || v.size() != 2) rd.fail(p + "." + key, "expected [a, b]");
      s.route.push_back(RouteLeg{kind, v[0].real(), v[1].real()});
      return true;
    };
    if (pair("goto", RouteLeg::kGoto) || pair("arc", RouteLeg::kArc)) continue;
    const cv::FileNode t = n["turn"];
    if (!t.empty() && (t.isReal() || t.isInt())) {
      s.route.push_back(RouteLeg{RouteLeg::kTurn, t.real(), 0});
      continue;
    }
    rd.fail(p, "expected one of goto: [x, y], arc: [radius, angle], turn: angle");
  }
  return s;
}

void save_scenario(const ScenarioSpec& s, const std::string& path) {
  // Built in memory and written atomically like every other output.
  cv::FileStorage fs(".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  if (!fs.isOpened()) throw std::runtime_error("cannot write " + path);
  fs << "name" << s.name << "resolution" << s.resolution << "speed" << s.speed << "turn_rate"
     << s.turn_rate << "gravity" << s.gravity << "soil_softness_scale" << s.soil_softness_scale
     << "start_x" << s.start_x << "start_y" << s.start_y << "start_heading" << s.start_heading;
  const SensorSpec& q = s.sensors;
  fs << "sensors"
     << "{"
     << "camera_rate" << q.camera_rate << "pose_rate" << q.pose_rate << "chassis_rate"
     << q.chassis_rate << "depth_noise_k" << q.depth_noise_k << "disparity_fb" << q.disparity_fb
     << "disparity_step" << q.disparity_step << "dropout" << q.dropout << "pose_pos_sigma"
     << q.pose_pos_sigma << "pose_att_sigma" << q.pose_att_sigma << "encoder_sigma"
     << q.encoder_sigma << "encoder_step" << q.encoder_step << "png" << (q.png ? 1 : 0) << "color"
     << (q.color ? 1 : 0) << "}";
  const AppearanceSpec& ap = s.appearance;
  fs << "appearance"
     << "{"
     << "sand" << ap.sand << "soil" << ap.soil << "bedrock" << ap.bedrock << "rock" << ap.rock
     << "dust" << ap.dust << "sun_elevation" << ap.sun_elevation << "sun_azimuth" << ap.sun_azimuth
     << "sky_fraction" << ap.sky_fraction << "confounders" << (ap.confounders ? 1 : 0) << "}";
  // Written only for a grousered wheel, so that smooth-wheel scenarios read
  // and write as before.
  if (s.wheel.grousers > 0) {
    fs << "wheel"
       << "{"
       << "grousers" << s.wheel.grousers << "grouser_height" << s.wheel.grouser_height << "}";
  }
  fs << "areas"
     << "[";
  for (const AreaSpec& a : s.areas) {
    fs << "{"
       << "name" << a.name << "x0" << a.x0 << "y0" << a.y0 << "size_x" << a.size_x << "size_y"
       << a.size_y << "undulation_amp" << a.undulation_amp << "undulation_wavelength"
       << a.undulation_wavelength << "slope_x" << a.slope_x << "slope_y" << a.slope_y;
    // Only for a flank that steepens, so that plane areas read and write as before.
    if (!std::isnan(a.slope_y_end)) fs << "slope_y_end" << a.slope_y_end;
    if (!a.base_mesh.empty()) fs << "base_mesh" << a.base_mesh;
    fs << "bedrock_fraction" << a.bedrock_fraction << "sand_fraction" << a.sand_fraction
       << "bedrock_roughness" << a.bedrock_roughness << "patch_scale" << a.patch_scale
       << "soil_softness_min" << a.soil_softness_min << "soil_softness_max" << a.soil_softness_max
       << "sand_softness_min" << a.sand_softness_min << "sand_softness_max" << a.sand_softness_max
       << "ripple_amp" << a.ripple_amp << "ripple_wavelength" << a.ripple_wavelength
       << "ripple_direction" << a.ripple_direction << "rock_density" << a.rock_density << "rock_min"
       << a.rock_min << "rock_max" << a.rock_max << "loose_single_fraction"
       << a.loose_single_fraction << "piles" << a.piles << "pile_rocks" << a.pile_rocks
       << "pile_radius" << a.pile_radius << "pile_loose_probability" << a.pile_loose_probability
       << "pile_rock_min" << a.pile_rock_min << "pile_rock_max" << a.pile_rock_max;
    if (!a.pile_sites.empty()) {
      fs << "pile_sites"
         << "[:";
      for (const auto& site : a.pile_sites) fs << site[0] << site[1];
      fs << "]";
    }
    fs << "}";
  }
  fs << "]";
  fs << "route"
     << "[";
  for (const RouteLeg& l : s.route) {
    fs << "{";
    if (l.kind == RouteLeg::kGoto)
      fs << "goto"
         << "[:" << l.a << l.b << "]";
    if (l.kind == RouteLeg::kArc)
      fs << "arc"
         << "[:" << l.a << l.b << "]";
    if (l.kind == RouteLeg::kTurn) fs << "turn" << l.a;
    fs << "}";
  }
  fs << "]";
  write_file_atomically(path, fs.releaseAndGetString(), true);
}

}  // namespace r2d::sim
