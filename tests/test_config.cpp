// The configuration loader accepts the shipped default and refuses, naming
// file and field, anything missing, malformed or out of range.
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "core/camera_model.hpp"
#include "core/config.hpp"
#include "core/config_keys.hpp"
#include "core/model/r2d_bounds.hpp"
#include "support/subprocess.hpp"

namespace {

const std::string kDefault = R2D_SOURCE_DIR "/config/r2d-default.yaml";

std::string default_text() { return r2d::test::read_file(kDefault); }

// Writes `text` to a temp file and returns the ConfigError message ("" if
// the file loads).
std::string load_error(const std::string& text, std::string* path_out = nullptr) {
  static const std::string dir = r2d::test::make_temp_dir("config");
  static int n = 0;
  const std::string path = dir + "/c" + std::to_string(n++) + ".yaml";
  r2d::test::write_file(path, text);
  if (path_out) *path_out = path;
  try {
    r2d::load_config(path);
  } catch (const r2d::ConfigError& e) {
    return e.what();
  }
  return "";
}

std::string replace(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

// text without the line that holds `line` (an optional key left out).
std::string without_line(const std::string& text, const std::string& line) {
  const size_t from = text.find(line);
  EXPECT_NE(from, std::string::npos) << line;
  if (from == std::string::npos) return text;
  std::string out = text;
  out.erase(from, text.find('\n', from) + 1 - from);
  return out;
}

// The default by hand as JSON, without the optional keys (a configuration
// written before any of them).
std::string minimal_json() {
  const r2d::Config yaml = r2d::load_config(kDefault);
  std::string json = "{\n";
  auto num = [](double v) {
    char b[64];
    std::snprintf(b, sizeof b, "%.17g", v);
    return std::string(b);
  };
  const auto& g = yaml.rover;
  json += "\"rover\": {\"wheel_radius\": " + num(g.wheel_radius) +
          ", \"wheel_width\": " + num(g.wheel_width) + ", \"half_track\": " + num(g.half_track) +
          ", \"front_wheel_x\": " + num(g.front_wheel_x) +
          ", \"bogie_pivot_x\": " + num(g.bogie_pivot_x) +
          ", \"bogie_pivot_z\": " + num(g.bogie_pivot_z) +
          ", \"middle_wheel_x\": " + num(g.middle_wheel_x) +
          ", \"rear_wheel_x\": " + num(g.rear_wheel_x) + ", \"axle_z\": " + num(g.axle_z) +
          ", \"body_length\": " + num(g.body_length) + ", \"body_width\": " + num(g.body_width) +
          ", \"belly_z\": " + num(g.belly_z) + ", \"mass\": " + num(g.mass) + "},\n";
  json +=
      "\"camera\": {\"width\": 640, \"height\": 480, \"fx\": 525.0, \"fy\": 525.0, \"cx\": 319.5, "
      "\"cy\": 239.5, \"metres_per_unit\": 0.001, \"min_range\": 0.5, \"max_range\": 4.5, "
      "\"rate\": 30.0, \"mount_xyz\": [0.2, 0.0, 0.7], \"mount_rpy\": [0.0, 0.4363, 0.0]},\n"
      "\"map\": {\"resolution\": 0.05, \"size_cells\": 256, \"pose_max_gap\": 0.1, "
      "\"depth_noise_k\": 0.0015, \"publish_rate\": 2.0, \"publish_cells\": 160},\n"
      "\"headings\": {\"bins\": 32},\n"
      "\"channels\": {\"depth\": \"R2D_DEPTH\", \"pose\": \"R2D_POSE\", \"chassis\": "
      "\"R2D_CHASSIS\", \"elevation\": \"R2D_ELEVATION\", \"traversability\": "
      "\"R2D_TRAVERSABILITY\", \"query\": \"R2D_POSE_QUERY\", \"reply\": \"R2D_POSE_REPLY\", "
      "\"status\": \"R2D_STATUS\", \"truth\": \"R2D_SIM_TRUTH\"},\n"
      "\"onboard\": {\"lcm_url\": \"udpm://239.255.76.67:7667?ttl=0\", \"status_period\": 1.0, "
      "\"pose_rate\": 50.0, \"chassis_rate\": 50.0, \"max_time_jump\": 5.0, "
      "\"max_depth_width\": 1280, \"max_depth_height\": 1024, \"max_query_poses\": 1000, "
      "\"memory_budget_mb\": 256, \"refresh_nice\": 10},\n"
      "\"traversability\": {\"region_cells\": 120, \"ahead\": 2.5, \"refresh_rate\": 1.0, "
      "\"publish_stride\": 2, \"publish_heading_stride\": 2, \"max_pose_age\": 0.5, "
      "\"reuse_tolerance\": 0.02, \"height_tolerance\": 0.002},\n"
      "\"model\": {\"path\": \"\", \"inputs\": \"paper\"},\n"
      "\"experience\": {\"enabled\": 1, \"site\": 0.1, \"sectors\": 8, \"neighbours\": 16, "
      "\"spacing\": 0.02, \"world_frame\": \"local\", \"path\": \"\"}\n}\n";
  return json;
}

}  // namespace

TEST(Config, DefaultLoadsWithDocumentedValues) {
  const r2d::Config c = r2d::load_config(kDefault);
  EXPECT_DOUBLE_EQ(c.rover.wheel_radius, 0.06);
  EXPECT_EQ(c.camera.width, 640);
  EXPECT_EQ(c.camera.height, 480);
  EXPECT_NEAR(c.camera.mount_rpy[1], 25.0 * M_PI / 180.0, 1e-3);
  EXPECT_DOUBLE_EQ(c.map.resolution, 0.05);
  EXPECT_EQ(c.map.size_cells, 256);
  EXPECT_EQ(c.heading_bins, 32);
  EXPECT_EQ(c.channels.depth, "R2D_DEPTH");
  EXPECT_EQ(c.channels.status, "R2D_STATUS");
  EXPECT_EQ(c.onboard.lcm_url, "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304");
  EXPECT_EQ(c.model_path, "");
  EXPECT_EQ(c.model_inputs, "paper");
  EXPECT_EQ(c.max_depth_bytes(), 2 * 1280 * 1024);
}

TEST(Config, MissingFieldNamesFileAndField) {
  std::string path;
  const std::string err =
      load_error(replace(default_text(), "  wheel_radius: 0.06          # m\n", ""), &path);
  EXPECT_NE(err.find(path), std::string::npos) << err;
  EXPECT_NE(err.find("rover.wheel_radius"), std::string::npos) << err;
  EXPECT_NE(err.find("missing"), std::string::npos) << err;
}

TEST(Config, MissingSectionNamesField) {
  std::string t = default_text();
  const size_t at = t.find("model:");
  t = t.substr(0, at);
  EXPECT_NE(load_error(t).find("model.path"), std::string::npos);
}

TEST(Config, OutOfRangeNamesFieldAndValue) {
  const std::string err = load_error(replace(default_text(), "fx: 525.0", "fx: -3.0"));
  EXPECT_NE(err.find("camera.fx"), std::string::npos) << err;
  EXPECT_NE(err.find("outside"), std::string::npos) << err;
  const std::string inputs =
      load_error(replace(default_text(), "inputs: \"paper\"", "inputs: \"sonar\""));
  EXPECT_NE(inputs.find("model.inputs: must be paper, extended or appearance"), std::string::npos)
      << inputs;
  // The oracle is the trainer's: refused with the reason.
  const std::string orc =
      load_error(replace(default_text(), "inputs: \"paper\"", "inputs: \"oracle\""));
  EXPECT_NE(orc.find("simulator's truth"), std::string::npos) << orc;
  // Appearance inputs: with the colour stream, and only with it.
  const std::string app = replace(default_text(), "inputs: \"paper\"", "inputs: \"appearance\"");
  EXPECT_EQ(load_error(app), "");
  const std::string blind = load_error(replace(app, "color: \"R2D_COLOR\"", "color: \"\""));
  EXPECT_NE(blind.find("model.inputs: appearance needs the colour stream"), std::string::npos)
      << blind;
}

TEST(Config, WrongTypeIsRefused) {
  EXPECT_NE(load_error(replace(default_text(), "width: 640", "width: 640.5")).find("camera.width"),
            std::string::npos);
  EXPECT_NE(load_error(replace(default_text(), "size_cells: 256", "size_cells: many"))
                .find("map.size_cells"),
            std::string::npos);
  EXPECT_NE(
      load_error(replace(default_text(), "mount_xyz: [ 0.20, 0.0, 0.70 ]", "mount_xyz: [ 0.2 ]"))
          .find("camera.mount_xyz"),
      std::string::npos);
}

TEST(Config, InconsistentValuesAreRefused) {
  EXPECT_NE(load_error(replace(default_text(), "max_range: 4.5", "max_range: 0.4"))
                .find("camera.max_range"),
            std::string::npos);
  EXPECT_NE(load_error(replace(default_text(), "middle_wheel_x: 0.02", "middle_wheel_x: 0.5"))
                .find("rover"),
            std::string::npos);
  EXPECT_NE(load_error(replace(default_text(), "status: R2D_STATUS", "status: R2D_DEPTH"))
                .find("channels"),
            std::string::npos);
  EXPECT_NE(load_error(replace(default_text(), "max_depth_width: 1280", "max_depth_width: 320"))
                .find("onboard.max_depth_width"),
            std::string::npos);
}

TEST(Config, UnreadableFileIsAnError) {
  try {
    r2d::load_config("/nonexistent/r2d.yaml");
    FAIL() << "no error";
  } catch (const r2d::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/r2d.yaml"), std::string::npos);
  }
  EXPECT_NE(load_error("%YAML:1.0\n---\nrover: [unclosed\n"), "");
}

TEST(Config, JsonIsAcceptedToo) {
  // The same loader reads JSON: a minimal variant converted by hand.
  const r2d::Config yaml = r2d::load_config(kDefault);
  const std::string json = minimal_json();
  const std::string dir = r2d::test::make_temp_dir("json");
  r2d::test::write_file(dir + "/c.json", json);
  const r2d::Config j = r2d::load_config(dir + "/c.json");
  EXPECT_EQ(r2d::model_relevant_hash(j), r2d::model_relevant_hash(yaml));
}

TEST(Config, ModelHashFollowsGeometryNotChannels) {
  const r2d::Config a = r2d::load_config(kDefault);
  r2d::Config b = a;
  b.channels.status = "OTHER";
  b.onboard.status_period = 5;
  EXPECT_EQ(r2d::model_relevant_hash(a), r2d::model_relevant_hash(b));
  b.rover.wheel_radius += 1e-6;
  EXPECT_NE(r2d::model_relevant_hash(a), r2d::model_relevant_hash(b));
}

TEST(CameraModel, OpticalAxisPointsForwardAndDownByTheTilt) {
  const r2d::Config c = r2d::load_config(kDefault);
  const Eigen::Isometry3d t = r2d::optical_to_body(c.camera);
  const Eigen::Vector3d axis = t.linear() * Eigen::Vector3d::UnitZ();
  const double tilt = c.camera.mount_rpy[1];
  EXPECT_NEAR(axis.x(), std::cos(tilt), 1e-12);
  EXPECT_NEAR(axis.y(), 0.0, 1e-12);
  EXPECT_NEAR(axis.z(), -std::sin(tilt), 1e-12);
  // Image right (optical +x) is the body's right (-y); image down (optical +y)
  // points down and forward.
  const Eigen::Vector3d right = t.linear() * Eigen::Vector3d::UnitX();
  EXPECT_NEAR(right.y(), -1.0, 1e-12);
  const Eigen::Vector3d down = t.linear() * Eigen::Vector3d::UnitY();
  EXPECT_LT(down.z(), -0.8);
  EXPECT_NEAR((t.translation() - Eigen::Vector3d(0.2, 0.0, 0.7)).norm(), 0.0, 1e-12);
}

TEST(Config, TraversabilityRegionMustFitAndDivide) {
  const std::string t = default_text();
  EXPECT_NE(load_error(replace(t, "publish_heading_stride: 2", "publish_heading_stride: 3"))
                .find("traversability.publish_heading_stride"),
            std::string::npos);
  EXPECT_NE(load_error(replace(t, "publish_stride: 2 ", "publish_stride: 7 "))
                .find("traversability.publish_stride"),
            std::string::npos);
  EXPECT_NE(load_error(replace(t, "ahead: 2.5 ", "ahead: 5.0 ")).find("does not fit in the map"),
            std::string::npos);
}

// OpenCV 4.6's YAML parser never returns on these (each found by fuzzing,
// tests/fuzz/regressions/config/); the loader must refuse them before it
// parses. A regression here hangs until ctest's timeout fails the test.
TEST(Config, DocumentsOpenCvCannotParseAreRefusedBeforeParsing) {
  const char* hangs[] = {"%YAML:1.0\n h: \"\"\n-\r\n-", "%YAML:1.0\n - 0\n- \n-\n",
                         "%YAML:1.0\n h: 1\n- \n-\n", "%YAML:1.\n m:5\nc-Y-\n",
                         "%YAML:1.0\nx: 1\n...\n- 0"};
  for (const char* text : hangs) {
    const std::string e = load_error(text);
    EXPECT_NE(e.find("not in the YAML/JSON form r2d reads"), std::string::npos) << e;
  }
  // Binary bytes and oversized files are refused the same way.
  EXPECT_NE(load_error(default_text() + std::string("\0#", 2)).find("not text"), std::string::npos);
  EXPECT_NE(load_error(std::string(2 << 20, '#')).find("larger than"), std::string::npos);
}

TEST(Config, ShapeErrorsNameTheLine) {
  const std::string base = default_text();
  EXPECT_NE(load_error(replace(base, "rover:", "rover: &anchor")).find("line "), std::string::npos);
  const std::string e = load_error(replace(base, "  wheel_radius: 0.06", "  wheel_radius:0.06"));
  EXPECT_NE(e.find("line 9:"), std::string::npos) << e;  // the line of wheel_radius
  EXPECT_NE(load_error("{\"rover\": [1, 2}").find("line 1:"), std::string::npos);
  EXPECT_NE(load_error(std::string(40, '[')).find("not in the YAML/JSON form"), std::string::npos);
  EXPECT_NE(load_error("{" + std::string(40, '[')).find("line 1:"), std::string::npos);
}

// The registration block is the one optional part: without it a file gets
// the documented defaults; with it every field is checked like any other.
TEST(Config, RegistrationBlockIsOptionalButCheckedWhenPresent) {
  const std::string text = default_text();
  const size_t from = text.find("  registration:");
  const size_t to = text.find("headings:");
  ASSERT_NE(from, std::string::npos);
  ASSERT_NE(to, std::string::npos);
  std::string without = text;
  without.erase(from, to - from);
  std::string path;
  ASSERT_EQ(load_error(without, &path), "");
  const r2d::RegistrationConfig got = r2d::load_config(path).map.registration;
  const r2d::RegistrationConfig shipped = r2d::load_config(kDefault).map.registration;
  const r2d::RegistrationConfig built_in;
  for (const r2d::RegistrationConfig* c : {&got, &shipped}) {
    EXPECT_EQ(c->enabled, built_in.enabled);
    EXPECT_EQ(c->stride, built_in.stride);
    EXPECT_EQ(c->iterations, built_in.iterations);
    EXPECT_EQ(c->min_points, built_in.min_points);
    EXPECT_EQ(c->min_cell_count, built_in.min_cell_count);
    EXPECT_DOUBLE_EQ(c->max_cell_std, built_in.max_cell_std);
    EXPECT_DOUBLE_EQ(c->max_posterior_ratio, built_in.max_posterior_ratio);
    EXPECT_DOUBLE_EQ(c->max_offset_sigma, built_in.max_offset_sigma);
    EXPECT_DOUBLE_EQ(c->max_range, built_in.max_range);
    EXPECT_DOUBLE_EQ(c->tilt_gain, built_in.tilt_gain);
    EXPECT_DOUBLE_EQ(c->height_gain, built_in.height_gain);
  }
  EXPECT_NE(load_error(replace(text, "    enabled: 1", "    enabled: yes"))
                .find("map.registration.enabled"),
            std::string::npos);
  EXPECT_NE(load_error(replace(text, "    tilt_gain: 0.9", "    tilt_gain: 1.5"))
                .find("map.registration.tilt_gain"),
            std::string::npos);
  EXPECT_NE(load_error(replace(text, "    stride: 4 ", "    ")).find("map.registration.stride"),
            std::string::npos);
  EXPECT_EQ(load_error(replace(text, "    enabled: 1", "    enabled: 0")), "");
}

// map.max_fusion_rate is optional (configs written before it fuse at the
// built-in rate) and range-checked when given.
TEST(Config, FusionRateIsOptionalButCheckedWhenPresent) {
  const std::string text = default_text();
  const std::string line = "  max_fusion_rate: 10.0 ";
  const std::string without = without_line(text, line);
  std::string path;
  ASSERT_EQ(load_error(without, &path), "");
  EXPECT_DOUBLE_EQ(r2d::load_config(path).map.max_fusion_rate, r2d::MapConfig{}.max_fusion_rate);
  EXPECT_DOUBLE_EQ(r2d::load_config(kDefault).map.max_fusion_rate, 10.0);
  EXPECT_NE(load_error(replace(text, line, "  max_fusion_rate: -1 ")).find("map.max_fusion_rate"),
            std::string::npos);
  EXPECT_NE(load_error(replace(text, line, "  max_fusion_rate: fast ")).find("map.max_fusion_rate"),
            std::string::npos);
  std::string every;
  ASSERT_EQ(load_error(replace(text, line, "  max_fusion_rate: 0 "), &every), "");
  EXPECT_EQ(r2d::load_config(every).map.max_fusion_rate, 0.0);
}

// onboard.reanchor_after is optional (a file written before it takes the
// default's value, which --check-config reports as the value used), not
// part of the model hash, and range-checked when given.
// The centre of mass (the tip-over margin's): optional, checked when
// present, and no part of the model hash (nothing learnt depends on it).
TEST(Config, CentreOfMassIsOptionalCheckedAndNotHashed) {
  const std::string text = default_text();
  const std::string line = "  com_xyz: [ 0.02, 0.0, 0.06 ]  # m";
  std::string path;
  ASSERT_EQ(load_error(without_line(text, line), &path), "");
  const r2d::Config c = r2d::load_config(path), d = r2d::load_config(kDefault);
  EXPECT_EQ(c.rover.com_xyz, d.rover.com_xyz);
  EXPECT_EQ(d.rover.com_xyz[2], 0.06);
  std::string moved;
  ASSERT_EQ(load_error(replace(text, line, "  com_xyz: [ 0.05, -0.01, 0.2 ] "), &moved), "");
  const r2d::Config m = r2d::load_config(moved);
  EXPECT_EQ(m.rover.com_xyz[0], 0.05);
  EXPECT_EQ(m.rover.com_xyz[1], -0.01);
  EXPECT_EQ(r2d::model_relevant_hash(m), r2d::model_relevant_hash(d));
  for (const char* bad :
       {"  com_xyz: [ 0.0, 0.0 ] ", "  com_xyz: [ 0.0, 0.0, 9.0 ] ", "  com_xyz: 0.1 "})
    EXPECT_NE(load_error(replace(text, line, bad)).find("rover.com_xyz"), std::string::npos) << bad;
}

// The bounds' confidence: optional (0.95 without it), one of the levels a
// model calibrates (0.95, 0.99), refused otherwise naming the key.
TEST(Config, BoundConfidenceIsOptionalAndOneOfTheCalibratedLevels) {
  const std::string text = default_text();
  const std::string line = "  bound_confidence: 0.95 ";
  std::string path;
  ASSERT_EQ(load_error(without_line(text, line), &path), "");
  EXPECT_EQ(r2d::load_config(path).traversability.bound_confidence, 0.95);
  std::string high;
  ASSERT_EQ(load_error(replace(text, line, "  bound_confidence: 0.99 "), &high), "");
  EXPECT_EQ(r2d::bound_level(r2d::load_config(high).traversability.bound_confidence), 1);
  for (const char* bad :
       {"  bound_confidence: 0.9 ", "  bound_confidence: 1.5 ", "  bound_confidence: x "})
    EXPECT_NE(load_error(replace(text, line, bad)).find("traversability.bound_confidence"),
              std::string::npos)
        << bad;
  // The kind: optional (worst_ground without it), marginal or worst_ground.
  const std::string kind = "  bound_kind: \"worst_ground\" ";
  ASSERT_EQ(load_error(without_line(text, kind), &path), "");
  EXPECT_EQ(r2d::load_config(path).traversability.bound_kind, r2d::BoundKind::kWorstGround);
  ASSERT_EQ(load_error(replace(text, kind, "  bound_kind: \"marginal\" "), &path), "");
  EXPECT_EQ(r2d::load_config(path).traversability.bound_kind, r2d::BoundKind::kMarginal);
  EXPECT_NE(load_error(replace(text, kind, "  bound_kind: \"widest\" "))
                .find("traversability.bound_kind"),
            std::string::npos);
}

TEST(Config, ReanchorAfterIsOptionalButCheckedWhenPresent) {
  const std::string text = default_text();
  const std::string line = "  reanchor_after: 10 ";
  const std::string without = without_line(text, line);
  std::string path;
  ASSERT_EQ(load_error(without, &path), "");
  const r2d::Config c = r2d::load_config(path), d = r2d::load_config(kDefault);
  EXPECT_EQ(c.onboard.reanchor_after, 10);
  EXPECT_EQ(d.onboard.reanchor_after, 10);
  EXPECT_EQ(r2d::model_relevant_hash(c), r2d::model_relevant_hash(d));
  for (const char* bad :
       {"  reanchor_after: -1 ", "  reanchor_after: 1e9 ", "  reanchor_after: x "})
    EXPECT_NE(load_error(replace(text, line, bad)).find("onboard.reanchor_after"),
              std::string::npos)
        << bad;
  std::string never;
  ASSERT_EQ(load_error(replace(text, line, "  reanchor_after: 0 "), &never), "");
  EXPECT_EQ(r2d::load_config(never).onboard.reanchor_after, 0);
}

// DEM-Kin's wheel contact: optional (a file without it gets the rim),
// checked when present, and part of the model hash - a model fitted on the
// flat patch keeps the hash it was written with only under `patch`
// (0x88b5a05c4f8a1570: every model written for the default configuration
// before the rim carries it).
TEST(Config, WheelContactIsOptionalCheckedAndHashed) {
  const std::string text = default_text();
  const std::string line = "  wheel_contact: \"rim\" ";
  const std::string without = without_line(text, line);
  std::string path, patch;
  ASSERT_EQ(load_error(without, &path), "");
  const r2d::Config rim = r2d::load_config(kDefault);
  EXPECT_EQ(rim.rover.contact, r2d::WheelContact::kRim);
  EXPECT_EQ(r2d::load_config(path).rover.contact, r2d::WheelContact::kRim);
  ASSERT_EQ(load_error(replace(text, line, "  wheel_contact: \"patch\" "), &patch), "");
  const r2d::Config flat = r2d::load_config(patch);
  EXPECT_EQ(flat.rover.contact, r2d::WheelContact::kPatch);
  EXPECT_NE(r2d::model_relevant_hash(flat), r2d::model_relevant_hash(rim));
  EXPECT_EQ(r2d::model_relevant_hash(flat), 0x88b5a05c4f8a1570ull);
  for (const char* bad : {"  wheel_contact: \"round\" ", "  wheel_contact: 1 "}) {
    EXPECT_NE(load_error(replace(text, line, bad)).find("rover.wheel_contact"), std::string::npos)
        << bad;
  }
}

TEST(Config, ColourChannelIsOptionalAndChecked) {
  const std::string text = default_text();
  const std::string line = "  color: \"R2D_COLOR\" ";
  EXPECT_EQ(r2d::load_config(kDefault).channels.color, "R2D_COLOR");
  // Without the key (a configuration from before colour): a depth-only rover.
  const std::string without = without_line(text, line);
  std::string path;
  ASSERT_EQ(load_error(without, &path), "");
  EXPECT_EQ(r2d::load_config(path).channels.color, "");
  ASSERT_EQ(load_error(replace(text, line, "  color: \"\" "), &path), "");
  EXPECT_EQ(r2d::load_config(path).channels.color, "");
  // Colour does not change what a model was fitted for.
  EXPECT_EQ(r2d::model_relevant_hash(r2d::load_config(path)),
            r2d::model_relevant_hash(r2d::load_config(kDefault)));
  EXPECT_NE(load_error(replace(text, line, "  color: \"R2D_DEPTH\" ")).find("used twice"),
            std::string::npos);
  // The trap an unquoted value with a comment sets: refused, not subscribed to.
  EXPECT_NE(load_error(replace(text, line, "  color: R2D_COLOR  # colour ")).find("holds a space"),
            std::string::npos);
}

// The key report (r2d-onboard --check-config): the built-in default is the
// shipped file and complete against itself; every key of it, left out in
// turn, is listed with the default's value and comment, and is reported
// required exactly when the loader refuses the file without it (naming that
// key), optional exactly when the loader accepts it.
TEST(ConfigKeys, EveryKeyLeftOutIsListedAndRequiredExactlyWhenTheLoaderNeedsIt) {
  const std::string text = default_text();
  EXPECT_EQ(r2d::default_config_text(), text);
  std::string path;
  ASSERT_EQ(load_error(text, &path), "");
  const r2d::ConfigKeyReport all = r2d::compare_config_keys(path);
  EXPECT_TRUE(all.missing.empty());
  EXPECT_TRUE(all.unknown.empty());
  EXPECT_TRUE(all.complete());
  // The line scan finds the keys OpenCV's parser finds, in the same order.
  const std::vector<r2d::ConfigKey> keys = r2d::config_keys_of_text(text, "default");
  const std::vector<std::string> parsed = r2d::config_file_keys(path);
  ASSERT_EQ(keys.size(), parsed.size());
  for (size_t i = 0; i < keys.size(); ++i) EXPECT_EQ(keys[i].path, parsed[i]);
  EXPECT_GT(keys.size(), 90u);
  std::vector<std::string> lines;
  {
    std::istringstream in(text);
    for (std::string l; std::getline(in, l);) lines.push_back(l);
  }
  int required = 0, optional = 0;
  for (const r2d::ConfigKey& k : keys) {
    // The key's line, and for a mapping every line indented below it.
    const auto indent = [](const std::string& l) { return l.find_first_not_of(' '); };
    size_t end = static_cast<size_t>(k.line);
    while (k.mapping && end < lines.size() && indent(lines[end]) > indent(lines[k.line - 1])) ++end;
    std::string without;
    for (size_t i = 0; i < lines.size(); ++i)
      if (i + 1 < static_cast<size_t>(k.line) || i >= end) without += lines[i] + "\n";
    std::string p;
    const std::string err = load_error(without, &p);
    if (err.find("a 'key:' without a value and nothing under it") != std::string::npos) {
      // The only key of its mapping (headings.bins): left out with it.
      EXPECT_THROW(r2d::compare_config_keys(p), r2d::ConfigError);
      continue;
    }
    const r2d::ConfigKeyReport r = r2d::compare_config_keys(p);
    EXPECT_TRUE(r.unknown.empty()) << k.path;
    ASSERT_FALSE(r.missing.empty()) << k.path;
    if (!k.mapping) {
      ASSERT_EQ(r.missing.size(), 1u) << k.path;
      EXPECT_EQ(r.missing[0].path, k.path);
      EXPECT_EQ(r.missing[0].line, k.line);
      EXPECT_NE(lines[k.line - 1].find(r.missing[0].value), std::string::npos) << k.path;
      EXPECT_NE(lines[k.line - 1].find(r.missing[0].comment), std::string::npos) << k.path;
    }
    const bool req = !r.complete();
    EXPECT_EQ(req, !err.empty()) << k.path << ": " << err;
    if (req) {
      EXPECT_EQ(err, p + ": " + r.missing[0].path + ": missing") << k.path;
    }
    (req ? required : optional) += 1;
  }
  // Every key the loader may go without, and not one more.
  for (const std::string& o : r2d::optional_config_keys())
    EXPECT_TRUE(std::any_of(keys.begin(), keys.end(), [&](const auto& k) { return k.path == o; }))
        << o;
  EXPECT_GE(optional, static_cast<int>(r2d::optional_config_keys().size()));
  EXPECT_GT(required, 80);
}

// A configuration written for an earlier release (two keys added since, a
// typo in an optional key) lists every one of them at once; a JSON file
// from before every optional key is complete, listing what it leaves out.
TEST(ConfigKeys, AnOlderFileListsEveryMissingAndUnknownKeyAtOnce) {
  std::string text = default_text();
  text = replace(text, "  refresh_nice: 10", "#");
  text = replace(text, "  height_tolerance: 0.002", "#");
  text = replace(text, "  max_fusion_rate: 10.0", "  max_fusion_rat: 10.0");
  std::string path;
  // The loader names the first it meets.
  EXPECT_NE(load_error(text, &path).find("onboard.refresh_nice: missing"), std::string::npos);
  const r2d::ConfigKeyReport r = r2d::compare_config_keys(path);
  EXPECT_FALSE(r.complete());
  ASSERT_EQ(r.missing.size(), 3u);
  EXPECT_EQ(r.missing[0].path, "map.max_fusion_rate");
  EXPECT_TRUE(r.missing[0].optional);
  EXPECT_EQ(r.missing[1].path, "onboard.refresh_nice");
  EXPECT_EQ(r.missing[1].value, "10");
  EXPECT_FALSE(r.missing[1].optional);
  EXPECT_EQ(r.missing[2].path, "traversability.height_tolerance");
  EXPECT_EQ(r.unknown, std::vector<std::string>{"map.max_fusion_rat"});
  const std::string said = r2d::format_config_key_report(r);
  EXPECT_NE(said.find("missing  onboard.refresh_nice: 10  # nice of the live refresh thread"),
            std::string::npos)
      << said;
  EXPECT_NE(said.find("optional map.max_fusion_rate: 10.0  # Hz"), std::string::npos) << said;
  EXPECT_NE(said.find("unknown  map.max_fusion_rat"), std::string::npos) << said;
  EXPECT_NE(said.find("2 required keys missing, 1 optional left out, 1 unknown"), std::string::npos)
      << said;

  const std::string dir = r2d::test::make_temp_dir("json-keys");
  r2d::test::write_file(dir + "/c.json", minimal_json());
  const r2d::ConfigKeyReport j = r2d::compare_config_keys(dir + "/c.json");
  EXPECT_TRUE(j.complete());
  EXPECT_TRUE(j.unknown.empty());
  std::vector<std::string> left;
  for (const r2d::ConfigKey& k : j.missing) {
    EXPECT_TRUE(k.optional) << k.path;
    left.push_back(k.path);
  }
  // Each optional key, and inside the registration block every key.
  for (const std::string& o : r2d::optional_config_keys())
    EXPECT_NE(std::find(left.begin(), left.end(), o), left.end()) << o;
  EXPECT_NE(std::find(left.begin(), left.end(), "map.registration.stride"), left.end());
  EXPECT_THROW(r2d::compare_config_keys(dir + "/none.yaml"), r2d::ConfigError);
}

// The command a rover team runs: r2d-onboard --check-config lists the keys
// and exits 2 on a file that lacks one (0 on the default), and a refused
// start-up for a missing key points at it.
TEST(ConfigKeys, TheOnboardCommandListsTheKeysAndExitsByTheVerdict) {
  const std::string dir = r2d::test::make_temp_dir("check-config");
  const std::string old = dir + "/old.yaml";
  r2d::test::write_file(old, replace(default_text(), "  refresh_nice: 10", "#"));
  EXPECT_EQ(r2d::test::run_command({R2D_ONBOARD_BIN, "--check-config", kDefault}, 30,
                                   dir + "/default.txt"),
            0)
      << r2d::test::read_file(dir + "/default.txt");
  EXPECT_NE(r2d::test::read_file(dir + "/default.txt").find("0 required keys missing"),
            std::string::npos);
  EXPECT_EQ(r2d::test::run_command({R2D_ONBOARD_BIN, "--check-config", old}, 30, dir + "/old.txt"),
            2);
  const std::string said = r2d::test::read_file(dir + "/old.txt");
  EXPECT_NE(said.find("missing  onboard.refresh_nice: 10"), std::string::npos) << said;
  EXPECT_NE(said.find("config error: " + old + ": onboard.refresh_nice: missing"),
            std::string::npos)
      << said;
  EXPECT_EQ(r2d::test::run_command(
                {R2D_ONBOARD_BIN, "--config", old, "--replay", old, "--out", dir + "/x.log"}, 30,
                dir + "/start.txt"),
            2);
  EXPECT_NE(r2d::test::read_file(dir + "/start.txt").find("--check-config " + old),
            std::string::npos)
      << r2d::test::read_file(dir + "/start.txt");
  EXPECT_EQ(r2d::test::run_command({R2D_ONBOARD_BIN, "--default-config"}, 30, dir + "/d.yaml"), 0);
  EXPECT_EQ(r2d::test::read_file(dir + "/d.yaml"), default_text());
}
