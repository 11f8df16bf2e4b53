// r2d-sim as a user runs it: deterministic logs, truth that agrees with
// physics on a flat rigid plane, and logs that r2d-onboard accepts whole,
// in-process and live through the real lcm-logplayer.
#include <assimp/scene.h>
#include <gtest/gtest.h>
#include <lcm/lcm.h>
#include <octomap/octomap.h>
#include <unistd.h>

#include <algorithm>
#include <assimp/Importer.hpp>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <functional>
#include <opencv2/imgcodecs.hpp>
#include <r2d/chassis_t.hpp>
#include <r2d/color_frame_t.hpp>
#include <r2d/depth_frame_t.hpp>
#include <r2d/elevation_map_t.hpp>
#include <r2d/pose_query_t.hpp>
#include <r2d/pose_reply_t.hpp>
#include <r2d/pose_t.hpp>
#include <r2d/sim_truth_t.hpp>
#include <r2d/traversability_map_t.hpp>
#include <set>
#include <sstream>
#include <thread>

#include "color_separability.hpp"
#include "core/camera_model.hpp"
#include "core/config.hpp"
#include "core/experience/experience_residual.hpp"
#include "core/model/kin_gp_ve_file.hpp"
#include "core/r2d_tte.hpp"
#include "core/rocker_bogie.hpp"
#include "data/log_states.hpp"
#include "data/state_table.hpp"
#include "eval/r2d_eval.hpp"
#include "eval/rigid_eval.hpp"
#include "io/log_reader.hpp"
#include "io/onboard_process.hpp"
#include "learn/kernel_learning.hpp"
#include "map_accuracy.hpp"
#include "map_export.hpp"
#include "sim/scenario.hpp"
#include "sim/terrain_io.hpp"
#include "support/alloc_counter.hpp"
#include "support/log_reader.hpp"
#include "support/pose_query.hpp"
#include "support/small_model.hpp"
#include "support/status_log.hpp"
#include "support/subprocess.hpp"

using r2d::test::run_command;

namespace {

const std::string kConfig = R2D_SOURCE_DIR "/config/r2d-default.yaml";

// The tiny log shared by these tests: ctest makes it once (fixture
// sim_tiny_log); a test run on its own makes it if it is missing.
struct TinyRun {
  std::string dir, log;
  int rc = -1;
  TinyRun() {
    dir = r2d::test::make_temp_dir("sim");
    log = R2D_TEST_DATA_DIR "/tiny.log";
    // Made once per build tree; again when the configuration it was made
    // with no longer loads (a field added since).
    bool reusable = !r2d::test::read_file(log).empty();
    try {
      if (reusable) r2d::load_config(log + ".config.yaml");
    } catch (const std::exception&) {
      reusable = false;
    }
    if (reusable) {
      rc = 0;
      return;
    }
    rc = run_command({R2D_SIM_BIN, "--scenario", "tiny", "--seed", "3", "--out", log, "--config",
                      kConfig, "--threads", "2", "--quiet", "--force"},
                     600, dir + "/sim.txt");
  }
};

// The final report counts every input message of `log` received and
// accepted, and none missed.
void expect_every_input_accepted(const r2d::status_t& last, const std::string& log,
                                 const r2d::Config& cfg) {
  const size_t expect[3] = {
      r2d::test::read_messages<r2d::depth_frame_t>(log, cfg.channels.depth).size(),
      r2d::test::read_messages<r2d::pose_t>(log, cfg.channels.pose).size(),
      r2d::test::read_messages<r2d::chassis_t>(log, cfg.channels.chassis).size()};
  ASSERT_EQ(last.nchannels, 5);  // depth, pose, chassis, query, color
  for (int c = 0; c < 3; ++c) {
    SCOPED_TRACE(last.channels[c].channel);
    EXPECT_GT(expect[c], 0u);
    EXPECT_EQ(last.channels[c].received, static_cast<int64_t>(expect[c]));
    EXPECT_EQ(last.channels[c].accepted, static_cast<int64_t>(expect[c]));
    EXPECT_EQ(last.channels[c].missed, 0);
  }
}

// Predictions published before the rover got there, scored against the
// configuration it then had: for each truth sample, the latest
// traversability map resting on an earlier pose, at the node nearest the
// true pose. RMSE per angle (rad) in rmse[0..1] (roll, pitch); returns the
// number of samples scored.
int score_traversability(const std::vector<r2d::traversability_map_t>& maps,
                         const std::vector<r2d::sim_truth_t>& truth, double rmse[2]) {
  double s2[2] = {0, 0};
  int n = 0;
  for (const auto& t : truth) {
    const r2d::traversability_map_t* m = nullptr;
    for (const auto& c : maps) {
      if (c.utime < t.utime) m = &c;
    }
    if (m == nullptr) continue;
    const long c = std::lround((t.position[0] - m->origin_x) / m->resolution);
    const long r = std::lround((t.position[1] - m->origin_y) / m->resolution);
    if (r < 0 || c < 0 || r >= m->rows || c >= m->cols) continue;
    const double bin = 2 * M_PI / m->nheadings;
    const long h = ((std::lround(t.heading / bin) % m->nheadings) + m->nheadings) % m->nheadings;
    const size_t k = (static_cast<size_t>(h) * m->rows + r) * m->cols + c;
    if (m->roll[k] == -32768) continue;
    s2[0] += std::pow(m->roll[k] * m->angle_scale - t.roll, 2);
    s2[1] += std::pow(m->pitch[k] * m->angle_scale - t.pitch, 2);
    ++n;
  }
  for (int a = 0; a < 2; ++a) rmse[a] = n > 0 ? std::sqrt(s2[a] / n) : 0;
  return n;
}

// Publishes one pose query on url, from this process, as a planner would.
void send_query(const std::string& url, const std::string& channel, int64_t id,
                const std::vector<r2d::query_pose_t>& poses) {
  const std::vector<uint8_t> b = r2d::test::encode_pose_query(id, poses);
  lcm_t* lcm = lcm_create(url.c_str());
  ASSERT_NE(lcm, nullptr);
  EXPECT_EQ(lcm_publish(lcm, channel.c_str(), b.data(), static_cast<unsigned>(b.size())), 0);
  lcm_destroy(lcm);
}

const TinyRun& tiny() {
  static const TinyRun run;
  return run;
}

// 'tiny' (seed 3) with its camera's colour stream on; empty if r2d-sim failed.
const std::string& tiny_color() {
  static const std::string log = [] {
    const std::string out = r2d::test::make_temp_dir("color") + "/color.log";
    const int rc = run_command({R2D_SIM_BIN, "--scenario", "tiny", "--seed", "3", "--color", "on",
                                "--out", out, "--config", kConfig, "--threads", "2", "--quiet"},
                               600);
    return rc == 0 ? out : std::string();
  }();
  return log;
}

// A log replayed into an onboard process at its own timestamps (started at
// the first), then one map refreshed at the last; returns the map's size.
size_t replay_log_into(const std::string& log, r2d::OnboardProcess* p) {
  r2d::LogReader in(log);
  r2d::LogEvent ev;
  int64_t now = 0;
  bool started = false;
  while (in.next(&ev)) {
    now = ev.timestamp;
    if (!started) p->start(now);
    started = true;
    p->handle(ev.channel, ev.data, ev.size, now);
  }
  return p->encode_traversability(now).size;
}

}  // namespace

TEST(SimLogs, SameSeedGivesByteIdenticalOutputWhateverTheThreads) {
  ASSERT_EQ(tiny().rc, 0) << r2d::test::read_file(tiny().dir + "/sim.txt");
  const std::string again = tiny().dir + "/again.log";
  ASSERT_EQ(run_command({R2D_SIM_BIN, "--scenario", "tiny", "--seed", "3", "--out", again,
                         "--config", kConfig, "--threads", "1", "--quiet"},
                        600),
            0);
  const std::string a = r2d::test::read_file(tiny().log);
  EXPECT_GT(a.size(), 1000000u);
  EXPECT_TRUE(a == r2d::test::read_file(again)) << "logs differ";
  EXPECT_TRUE(r2d::test::read_file(tiny().log + ".after.r2dterrain") ==
              r2d::test::read_file(again + ".after.r2dterrain"));
  // Existing outputs are not replaced without --force.
  EXPECT_EQ(run_command({R2D_SIM_BIN, "--scenario", "tiny", "--seed", "3", "--out", again,
                         "--config", kConfig, "--quiet"},
                        600),
            2);
}

TEST(SimLogs, ColourBesideEveryDepthFrameLeavesTheOtherStreamsAsTheyWere) {
  // 'tiny' (depth only) again with its camera's colour stream on: a colour
  // frame of the camera's size and intrinsics at every depth frame's utime,
  // every other message byte for byte the depth-only log's (colour draws
  // from its own generators), and the onboard mapper fuses every one.
  ASSERT_EQ(tiny().rc, 0);
  const std::string& log = tiny_color();
  ASSERT_FALSE(log.empty());
  const r2d::Config cfg = r2d::load_config(kConfig);
  const auto depth = r2d::test::read_messages<r2d::depth_frame_t>(log, cfg.channels.depth);
  const auto color = r2d::test::read_messages<r2d::color_frame_t>(log, cfg.channels.color);
  ASSERT_GT(depth.size(), 40u);
  ASSERT_EQ(color.size(), depth.size());
  for (size_t k = 0; k < color.size(); ++k) {
    SCOPED_TRACE(k);
    EXPECT_EQ(color[k].utime, depth[k].utime);
    EXPECT_EQ(color[k].width, cfg.camera.width);
    EXPECT_EQ(color[k].height, cfg.camera.height);
    EXPECT_EQ(color[k].fx, depth[k].fx);
    EXPECT_EQ(color[k].cy, depth[k].cy);
    EXPECT_EQ(color[k].encoding, r2d::color_frame_t::ENCODING_PNG_RGB8);
  }
  EXPECT_TRUE(r2d::test::read_messages<r2d::color_frame_t>(tiny().log, cfg.channels.color).empty());
  auto others = [&](const std::string& path) {
    std::vector<std::string> out;
    r2d::LogReader in(path);
    r2d::LogEvent ev;
    while (in.next(&ev)) {
      if (cfg.channels.color == ev.channel) continue;
      out.push_back(std::string(ev.channel) + '\0' + std::to_string(ev.timestamp) + '\0' +
                    std::string(reinterpret_cast<const char*>(ev.data), ev.size));
    }
    return out;
  };
  const std::vector<std::string> with = others(log), without = others(tiny().log);
  EXPECT_EQ(with.size(), without.size());
  EXPECT_TRUE(with == without) << "a depth, pose, chassis or truth message changed";
  // The onboard process pairs and fuses each one with its depth frame.
  r2d::OnboardProcess proc(cfg, r2d::status_t::MODE_REPLAY, nullptr);
  r2d::LogReader in(log);
  r2d::LogEvent ev;
  while (in.next(&ev)) proc.handle(ev.channel, ev.data, ev.size);
  EXPECT_EQ(proc.color_frames_fused(), proc.frames_fused());
  EXPECT_EQ(proc.color_frames_unregistered(), 0);
  EXPECT_EQ(proc.color_frames_bad_image(), 0);
  EXPECT_GT(proc.mapper().color()->cells_known(), 1000u);
  // The separability measure runs on it: every labelled cell is tested once
  // in the fold it was not fitted on (or not at all, when its class is
  // missing from the other fold), and the figures are shares.
  const r2d::ColorSeparability sep = r2d::evaluate_color_separability(cfg, log);
  long long labelled = 0;
  for (int t = 0; t < r2d::ColorSeparability::kClasses; ++t) {
    long long row = 0;
    for (long long v : sep.confusion[static_cast<size_t>(t)]) row += v;
    EXPECT_LE(row, sep.cells[static_cast<size_t>(t)]);
    labelled += sep.cells[static_cast<size_t>(t)];
  }
  EXPECT_GT(labelled, 1000);
  EXPECT_GT(sep.balanced_accuracy, 0.25);  // better than chance over four classes
  EXPECT_LE(sep.balanced_accuracy, 1.0);
  EXPECT_THROW(r2d::evaluate_color_separability(cfg, tiny().log), std::runtime_error);  // no colour
}

// An appearance model onboard: with the colour stream, the region's nodes
// carry R2D-TTE estimates; the same model on the depth-only log has none
// (rigid only, flagged), and the process keeps going.
TEST(SimLogs, AnAppearanceModelPredictsOnboardFromTheColourStream) {
  ASSERT_EQ(tiny().rc, 0);
  ASSERT_FALSE(tiny_color().empty());
  r2d::Config cfg = r2d::load_config(kConfig);
  cfg.model_inputs = "appearance";
  const r2d::R2dModel model = r2d::test::small_model(6, cfg, 12, r2d::R2dInputSet::kAppearance);
  auto nodes = [&](const std::string& log, long long* rigid_only) {
    std::FILE* quiet = std::fopen("/dev/null", "w");
    r2d::OnboardProcess p(cfg, r2d::status_t::MODE_REPLAY, quiet, &model);
    EXPECT_GT(replay_log_into(log, &p), 0u);
    const r2d::TraversabilityRegion& reg = p.traversability().region();
    long long ok = 0;
    *rigid_only = 0;
    for (int h = 0; h < reg.pub_headings(); ++h)
      for (int r = 0; r < reg.pub_rows(); ++r)
        for (int c = 0; c < reg.pub_cols(); ++c) {
          ok += reg.at(h, r, c).status == r2d::kNodeOk;
          *rigid_only += reg.at(h, r, c).status == r2d::kNodeRigidOnly;
        }
    std::fclose(quiet);
    return ok;
  };
  long long rigid_colour = 0, rigid_depth = 0;
  const long long with = nodes(tiny_color(), &rigid_colour);
  const long long without = nodes(tiny().log, &rigid_depth);
  std::printf(
      "appearance model: %lld R2D-TTE nodes with colour (%lld rigid only), %lld without "
      "(%lld rigid only)\n",
      with, rigid_colour, without, rigid_depth);
  EXPECT_GT(with, 1000);
  EXPECT_EQ(without, 0);
  EXPECT_GT(rigid_depth, 1000);
}

// The rover's experience by appearance, end to end on the colour stream: a
// paper model that learnt its kernel (the descriptors' units as the
// training spreads), replayed through r2d-onboard's process with colour,
// takes driven states into the appearance store and conditions nodes by
// their look; saved beside the positional file and restored by the next
// run exactly; without colour none of it exists.
TEST(SimLogs, TheRoversAppearanceExperienceLearnsFromTheColourStreamAndSurvivesARestart) {
  ASSERT_EQ(tiny().rc, 0);
  ASSERT_FALSE(tiny_color().empty());
  r2d::Config cfg = r2d::load_config(kConfig);
  const std::string dir = r2d::test::make_temp_dir("appearance-experience");
  cfg.experience.path = dir + "/experience.bin";
  r2d::R2dModel model =
      r2d::test::small_model(6, cfg, 12, r2d::R2dInputSet::kPaper, /*experience=*/true);
  model.has_appearance_experience = true;
  const double spread[r2d::kAppearancePerArea] = {0.0025, 0.0012, 0.027, 0.25};
  for (int k = 0; k < r2d::kAppearanceDescriptors; ++k)
    model.appearance_experience.scale[k] = spread[k % r2d::kAppearancePerArea];
  auto run = [&](const std::string& log, r2d::OnboardProcess* p) {
    EXPECT_GT(replay_log_into(log, p), 0u);
  };
  std::FILE* quiet = std::fopen("/dev/null", "w");
  r2d::AppearanceMemoryStats kept;
  {
    r2d::OnboardProcess p(cfg, r2d::status_t::MODE_REPLAY, quiet, &model);
    ASSERT_NE(p.experience(), nullptr);
    ASSERT_NE(p.experience()->appearance(), nullptr);
    run(tiny_color(), &p);
    const r2d::ExperienceRecorderStats& rs = p.experience()->recorder().stats();
    kept = p.experience()->appearance()->stats();
    const r2d::RegionStats& st = p.traversability().region().last_stats();
    std::printf(
        "appearance experience: %lld of %lld states taken in, %d prototypes; last map: %lld of "
        "%lld R2D-TTE nodes conditioned, %lld by their look\n",
        rs.appearance_taken_in, rs.taken_in, kept.prototypes, st.conditioned, st.r2d_nodes,
        st.conditioned_appearance);
    EXPECT_GT(rs.appearance_taken_in, 20);  // the tiny log drives a few metres
    EXPECT_LE(rs.appearance_taken_in, rs.taken_in);
    EXPECT_GT(kept.prototypes, 1);
    EXPECT_GT(st.conditioned_appearance, 1000);
    std::string error;
    ASSERT_TRUE(p.experience()->save(&error)) << error;
  }
  {
    r2d::OnboardProcess p(cfg, r2d::status_t::MODE_REPLAY, quiet, &model);
    std::string note;
    ASSERT_TRUE(p.experience()->restore(&note)) << note;
    EXPECT_NE(note.find("appearance prototypes loaded"), std::string::npos) << note;
    const r2d::AppearanceMemoryStats back = p.experience()->appearance()->stats();
    EXPECT_EQ(back.prototypes, kept.prototypes);
    EXPECT_EQ(back.states, kept.states);
    EXPECT_EQ(back.newest_utime, kept.newest_utime);
  }
  {
    // Depth only: the same model keeps no appearance store.
    r2d::Config depth = cfg;
    depth.channels.color = "";
    r2d::OnboardProcess p(depth, r2d::status_t::MODE_REPLAY, quiet, &model);
    EXPECT_EQ(p.experience()->appearance(), nullptr);
    run(tiny().log, &p);
    EXPECT_EQ(p.traversability().region().last_stats().conditioned_appearance, 0);
  }
  std::fclose(quiet);
}

// The trainer's states see the ground's colour (the appearance descriptors,
// appearance_descriptors.hpp) only where the log has colour; colour changes
// nothing else a state holds.
TEST(SimLogs, TheTrainersStatesSeeColourOnlyWhereTheLogHasIt) {
  ASSERT_EQ(tiny().rc, 0);
  const std::string& log = tiny_color();
  ASSERT_FALSE(log.empty());
  const r2d::Config cfg = r2d::load_config(kConfig);
  const auto with =
      r2d::collect_experience(cfg, std::nullopt, log, 0, r2d::ExperienceOptions{}, nullptr, {});
  const auto without = r2d::collect_experience(cfg, std::nullopt, tiny().log, 0,
                                               r2d::ExperienceOptions{}, nullptr, {});
  ASSERT_EQ(with.size(), without.size());
  ASSERT_GT(with.size(), 200u);
  size_t seen = 0;
  for (size_t i = 0; i < with.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_FALSE(without[i].rigid.appearance_valid);
    ASSERT_EQ(with[i].utime, without[i].utime);
    EXPECT_EQ(with[i].rigid.dem.valid, without[i].rigid.dem.valid);
    EXPECT_EQ(with[i].rigid.dem.pitch, without[i].rigid.dem.pitch);
    EXPECT_EQ(with[i].rigid.terrain_valid, without[i].rigid.terrain_valid);
    if (!with[i].rigid.appearance_valid) continue;
    ++seen;
    for (int a = 0; a < r2d::kAppearanceAreas; ++a) {
      const double* d = with[i].rigid.appearance.data() + a * r2d::kAppearancePerArea;
      // Chromaticities within a few hundredths of the map's (the materials'
      // red/blue ratios differ by tens of per cent), the intensity about its
      // frame's mean, a grain within a few times the map's.
      EXPECT_LT(std::fabs(d[0]), 0.05);
      EXPECT_LT(std::fabs(d[1]), 0.05);
      EXPECT_GT(d[2], 0.2);
      EXPECT_LT(d[2], 3.0);
      EXPECT_GE(d[3], 0.0);
      EXPECT_LT(d[3], 6.0);
    }
  }
  // The camera looks ahead, so the ground under most states was seen first.
  EXPECT_GT(seen, with.size() / 2);
}

TEST(SimLogs, StreamsHaveTheirRatesAndTruthIsConsistent) {
  ASSERT_EQ(tiny().rc, 0);
  const r2d::Config cfg = r2d::load_config(kConfig);
  int bad = -1;
  const auto truth =
      r2d::test::read_messages<r2d::sim_truth_t>(tiny().log, cfg.channels.truth, &bad);
  EXPECT_EQ(bad, 0);
  const auto poses = r2d::test::read_messages<r2d::pose_t>(tiny().log, cfg.channels.pose);
  const auto chassis = r2d::test::read_messages<r2d::chassis_t>(tiny().log, cfg.channels.chassis);
  const auto depth = r2d::test::read_messages<r2d::depth_frame_t>(tiny().log, cfg.channels.depth);
  ASSERT_GT(truth.size(), 100u);
  const double span = static_cast<double>(truth.back().utime - truth.front().utime) * 1e-6;
  EXPECT_NEAR(static_cast<double>(poses.size()) / span, 50.0, 1.0);
  EXPECT_NEAR(static_cast<double>(chassis.size()) / span, 50.0, 1.0);
  EXPECT_NEAR(static_cast<double>(depth.size()) / span, 5.0, 0.5);  // the tiny preset's rate
  double pos_err2 = 0, enc_err2 = 0;
  for (size_t k = 0; k < truth.size() && k < poses.size() && k < chassis.size(); ++k) {
    const auto& t = truth[k];
    EXPECT_EQ(t.utime, poses[k].utime);
    pos_err2 += std::pow(poses[k].position[0] - t.position[0], 2) +
                std::pow(poses[k].position[1] - t.position[1], 2);
    enc_err2 += std::pow(chassis[k].bogie_left - t.bogie_left, 2);
    // Configuration stays within what the chassis can do.
    EXPECT_LT(std::fabs(t.bogie_left), 1.0);
    EXPECT_LT(std::fabs(t.roll), 0.6);
    for (const auto& w : t.wheels) {
      EXPECT_GE(w.sinkage, 0.0);
      EXPECT_LT(w.sinkage, 0.2);
      EXPECT_GE(w.material, 0);
      EXPECT_LE(w.material, 4);
    }
  }
  // Localisation error of the configured order (2 cm per axis), encoders
  // near their 0.3 degree noise.
  const double pos_rms = std::sqrt(pos_err2 / (2.0 * static_cast<double>(truth.size())));
  EXPECT_GT(pos_rms, 0.003);
  EXPECT_LT(pos_rms, 0.06);
  EXPECT_LT(std::sqrt(enc_err2 / static_cast<double>(truth.size())), 0.01);
  // The camera sees the ground ahead of the front wheels: frames hold data.
  int valid = 0;
  for (const auto& f : depth) valid += f.nbytes > 1000;
  EXPECT_EQ(valid, static_cast<int>(depth.size()));
}

TEST(SimLogs, FlatBedrockGivesLevelRoverAndNoSinkage) {
  const std::string dir = r2d::test::make_temp_dir("flat");
  r2d::test::write_file(
      dir + "/flat.yaml",
      "%YAML:1.0\n---\nname: flat\nspeed: 0.3\n"
      "sensors: { camera_rate: 1.0 }\n"
      "areas:\n  - { size_x: 4, size_y: 3, undulation_amp: 0, bedrock_fraction: 1.0,"
      " sand_fraction: 0, bedrock_roughness: 0, rock_density: 0, piles: 0 }\n"
      "start_x: 1.0\nstart_y: 1.5\n"
      "route:\n  - { goto: [ 3.0, 1.5 ] }\n");
  ASSERT_EQ(run_command({R2D_SIM_BIN, "--scenario", dir + "/flat.yaml", "--out", dir + "/flat.log",
                         "--config", kConfig, "--quiet"},
                        600, dir + "/sim.txt"),
            0)
      << r2d::test::read_file(dir + "/sim.txt");
  const r2d::Config cfg = r2d::load_config(kConfig);
  const auto truth =
      r2d::test::read_messages<r2d::sim_truth_t>(dir + "/flat.log", cfg.channels.truth);
  ASSERT_GT(truth.size(), 200u);
  const r2d::RoverGeometry& g = cfg.rover;
  for (const auto& t : truth) {
    // Body at wheel radius above the axles over bedrock standing 3 cm proud.
    EXPECT_NEAR(t.position[2], 0.03 + g.wheel_radius - g.axle_z, 1e-3);
    // Clear of the area's blended rim, the bedrock is one flat plane.
    EXPECT_NEAR(t.roll, 0, 1e-3);
    EXPECT_NEAR(t.pitch, 0, 1e-3);
    EXPECT_NEAR(t.bogie_left, 0, 1e-3);
    EXPECT_NEAR(t.bogie_right, 0, 1e-3);
    EXPECT_NEAR(t.rocker_diff, 0, 1e-3);
    for (const auto& w : t.wheels) {
      EXPECT_EQ(w.sinkage, 0.0);
      EXPECT_EQ(w.material, 0);  // bedrock
      EXPECT_EQ(w.in_contact, 1);
    }
  }
}

TEST(SimLogs, OnboardReplayAcceptsEveryMessage) {
  ASSERT_EQ(tiny().rc, 0);
  const std::string cfg_path = tiny().log + ".config.yaml";
  const r2d::Config cfg = r2d::load_config(cfg_path);
  const std::string out = tiny().dir + "/replay.log";
  ASSERT_EQ(run_command({R2D_ONBOARD_BIN, "--config", cfg_path, "--replay", tiny().log, "--out",
                         out, "--quiet"},
                        120),
            0);
  const auto reports = r2d::test::read_status_log(out, cfg.channels.status);
  ASSERT_FALSE(reports.empty());
  const auto& last = reports.back();
  expect_every_input_accepted(last, tiny().log, cfg);
  // Every frame found its pose (the simulator logs the pose first) and went
  // into the map.
  EXPECT_EQ(last.frames_fused, last.channels[0].accepted);
  EXPECT_EQ(last.frames_no_pose, 0);
  EXPECT_GT(last.map_cells_known, 1000);
  // The published maps agree with the true terrain the camera saw.
  const auto maps = r2d::test::read_messages<r2d::elevation_map_t>(out, cfg.channels.elevation);
  ASSERT_GE(maps.size(), 10u);  // 2 Hz over 10 s
  const r2d::sim::TerrainSnapshot before =
      r2d::sim::load_terrain(tiny().log + ".before.r2dterrain");
  const r2d::sim::TerrainSnapshot after = r2d::sim::load_terrain(tiny().log + ".after.r2dterrain");
  const auto& m = maps.back();
  double s2 = 0;
  int known = 0;
  for (int r = 0; r < m.rows; ++r) {
    for (int c = 0; c < m.cols; ++c) {
      const float h = m.height[static_cast<size_t>(r) * m.cols + c];
      if (std::isnan(h)) continue;
      // True height: mean of the 1 cm surface over the 5 cm cell.
      double sum = 0;
      int n = 0;
      bool changed = false;
      for (double y = 0.005; y < m.resolution; y += 0.01) {
        for (double x = 0.005; x < m.resolution; x += 0.01) {
          const int i = before.spec.i_of(m.origin_x + c * m.resolution + x);
          const int j = before.spec.j_of(m.origin_y + r * m.resolution + y);
          if (!before.spec.inside(i, j)) continue;
          const size_t q = before.spec.index(i, j);
          sum += before.height[q];
          changed |= std::fabs(after.height[q] - before.height[q]) > 0.002f;
          ++n;
        }
      }
      if (n == 0 || changed) continue;  // driven over: the truth moved
      s2 += std::pow(h - sum / n, 2);
      ++known;
    }
  }
  ASSERT_GT(known, 1000);
  // A sanity bound over everything mapped out to 4.5 m, rocks included and
  // with this seed's localisation error (a 10 s run sees only a few
  // realisations of the 1 degree attitude error); the strict figure is
  // MapAccuracy's test below.
  EXPECT_LT(std::sqrt(s2 / known), 0.08);
}

// The live regression: the real lcm-logplayer into the live process, its
// outputs recorded by the real lcm-logger. Nothing lost or rejected; the
// recorded predictions score against the truth channel like the
// deterministic in-process replay's; a planner's queries are answered (and
// a bad one refused) over LCM.
namespace {

// For each live map, whether the replay made the same map at the same map
// time: the tiny log handled in-process in replay mode, and after every
// message while the latest pose is one a live map rests on, the map made
// from the grid as it then is - the live map must equal one of those (live,
// a frame older than the latest pose may be fused before or after the
// refresh starts). Values compared exactly (quantised counts); the live
// configuration takes every map change and reuses no correction, so a map
// depends on its inputs alone, not on the region's history.
int maps_equal_to_the_replay(const r2d::Config& cfg,
                             const std::vector<r2d::traversability_map_t>& live) {
  std::set<int64_t> want;
  for (const auto& m : live) want.insert(m.utime);
  std::vector<bool> matched(live.size(), false);
  r2d::Config c = cfg;
  c.traversability.refresh_rate = 0;  // maps made only where asked below
  std::FILE* quiet = std::fopen("/dev/null", "w");
  r2d::OnboardProcess replay(c, r2d::status_t::MODE_REPLAY, quiet, nullptr);
  lcm_eventlog_t* log = lcm_eventlog_create(tiny().log.c_str(), "r");
  int64_t pose_utime = -1;
  bool started = false;
  while (lcm_eventlog_event_t* ev = lcm_eventlog_read_next_event(log)) {
    const int64_t now = ev->timestamp;
    if (!started) replay.start(now);
    started = true;
    replay.handle(ev->channel, ev->data, static_cast<size_t>(ev->datalen), now);
    r2d::pose_t p;
    if (cfg.channels.pose == ev->channel && p.decode(ev->data, 0, ev->datalen) > 0)
      pose_utime = p.utime;
    const bool changes = cfg.channels.pose == ev->channel || cfg.channels.depth == ev->channel;
    lcm_eventlog_free_event(ev);
    if (!changes || want.count(pose_utime) == 0 || replay.frames_fused() == 0) continue;
    const r2d::EncodedMessage e = replay.encode_traversability(now);
    r2d::traversability_map_t m;
    if (e.size == 0 || m.decode(e.data, 0, static_cast<int>(e.size)) < 0) continue;
    for (size_t i = 0; i < live.size(); ++i) {
      const auto& l = live[i];
      if (matched[i] || l.utime != m.utime) continue;
      matched[i] = l.origin_x == m.origin_x && l.origin_y == m.origin_y && l.roll == m.roll &&
                   l.pitch == m.pitch && l.bogie_left == m.bogie_left &&
                   l.bogie_right == m.bogie_right && l.roll_std == m.roll_std &&
                   l.pitch_std == m.pitch_std && l.bogie_left_std == m.bogie_left_std &&
                   l.bogie_right_std == m.bogie_right_std && l.p_deform == m.p_deform;
    }
  }
  lcm_eventlog_destroy(log);
  std::fclose(quiet);
  return static_cast<int>(std::count(matched.begin(), matched.end(), true));
}

// lcm-logplayer into the live process (and lcm-logger recording what it
// publishes), optionally with two busy loops competing for the two cores:
// what is guaranteed either way - every input received and accepted, none
// missed; every map and reply saying how old its inputs were; the live maps
// equal to the replay's at equal map time; the final report counting every
// refresh made and skipped.
void live_against_the_replay(bool contended) {
  ASSERT_EQ(tiny().rc, 0);
  const std::string dir = tiny().dir + (contended ? "/contended" : "/alone");
  ASSERT_EQ(run_command({"mkdir", "-p", dir}, 10), 0);
  r2d::Config cfg = r2d::load_config(tiny().log + ".config.yaml");
  const std::string cfg_path = dir + "/config.yaml";
  {
    std::string text = r2d::test::read_file(tiny().log + ".config.yaml");
    auto set = [&](const std::string& key, const std::string& value) {
      const size_t at = text.find("  " + key + ":");
      ASSERT_NE(at, std::string::npos) << key;
      const size_t eol = text.find('\n', at);
      text.replace(at, eol - at, "  " + key + ": " + value);
    };
    set("reuse_tolerance", "0");
    set("height_tolerance", "0");
    r2d::test::write_file(cfg_path, text);
    cfg = r2d::load_config(cfg_path);
  }
  const std::string url =
      "udpm://239.255.76.67:" + std::to_string(40000 + (::getpid() + (contended ? 7 : 0)) % 20000) +
      "?ttl=0&recv_buf_size=4194304";
  const std::string rec = dir + "/live-outputs.log";
  std::atomic<bool> spin{contended};
  std::vector<std::thread> busy;
  for (int i = 0; i < (contended ? 2 : 0); ++i)
    busy.emplace_back([&spin] {
      volatile uint64_t x = 0;
      while (spin.load(std::memory_order_relaxed)) x = x + 1;
    });
  struct StopBusy {
    std::atomic<bool>& spin;
    std::vector<std::thread>& busy;
    ~StopBusy() {
      spin = false;
      for (auto& t : busy) t.join();
    }
  } stop_busy{spin, busy};
  r2d::test::Subprocess logger(
      {"lcm-logger", "--lcm-url=" + url, "-c",
       cfg.channels.status + "|" + cfg.channels.traversability + "|" + cfg.channels.reply, "-q",
       "-f", rec},
      dir + "/logger.txt");
  r2d::test::Subprocess onboard(
      {R2D_ONBOARD_BIN, "--config", cfg_path, "--lcm-url", url, "--quiet"}, dir + "/onboard.txt");
  auto wait_for = [](const std::function<bool()>& done, int seconds) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(seconds);
    while (!done() && std::chrono::steady_clock::now() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    return done();
  };
  ASSERT_TRUE(
      wait_for([&] { return !r2d::test::read_status_log(rec, cfg.channels.status).empty(); }, 20));
  // Twice real time: ~5 s of replay.
  ASSERT_EQ(run_command({"lcm-logplayer", "--lcm-url=" + url, "-s", "2", tiny().log}, 120), 0);
  // Wait for a refresh made after the poses stopped (flagged stale; slow
  // under the sanitizers and under contention), then ask ahead of where
  // the rover stopped.
  EXPECT_TRUE(wait_for(
      [&] {
        const auto m =
            r2d::test::read_messages<r2d::traversability_map_t>(rec, cfg.channels.traversability);
        return !m.empty() && m.back().stale == 1;
      },
      contended ? 240 : 90));
  const auto truth = r2d::test::read_messages<r2d::sim_truth_t>(tiny().log, cfg.channels.truth);
  ASSERT_FALSE(truth.empty());
  const auto& end = truth.back();
  std::vector<r2d::query_pose_t> ahead;
  for (int i = 0; i < 20; ++i) {
    const double d = 1.5 + 0.05 * i;
    ahead.push_back({end.position[0] + d * std::cos(end.heading),
                     end.position[1] + d * std::sin(end.heading), end.heading});
  }
  send_query(url, cfg.channels.query, 41, ahead);
  send_query(url, cfg.channels.query, 42, {{0.0, std::nan(""), 0.0}});
  EXPECT_TRUE(wait_for(
      [&] {
        return r2d::test::read_messages<r2d::pose_reply_t>(rec, cfg.channels.reply).size() >= 2;
      },
      30));
  onboard.signal(SIGTERM);
  ASSERT_EQ(onboard.wait(30), 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  logger.signal(SIGINT);
  logger.wait(10);
  spin = false;
  const auto reports = r2d::test::read_status_log(rec, cfg.channels.status);
  ASSERT_FALSE(reports.empty());
  const auto& last = reports.back();
  ASSERT_EQ(last.shutting_down, 1);
  expect_every_input_accepted(last, tiny().log, cfg);
  EXPECT_EQ(last.channels[r2d::kQueryChannel].received, 2);
  EXPECT_EQ(last.channels[r2d::kQueryChannel].rejected[static_cast<int>(r2d::Reason::kNonFinite)],
            1);

  // The replies: the map they come from, and its age.
  const auto replies = r2d::test::read_messages<r2d::pose_reply_t>(rec, cfg.channels.reply);
  ASSERT_EQ(replies.size(), 2u);
  EXPECT_EQ(replies[0].request_id, 41);
  EXPECT_EQ(replies[0].status, r2d::pose_reply_t::STATUS_OK);
  ASSERT_EQ(replies[0].nposes, 20);
  // The log ended over max_pose_age before the last refresh: the answers
  // say stale (and the earlier maps, made while poses flowed, do not).
  int stale = 0;
  for (int i = 0; i < 20; ++i) stale += replies[0].pose_status[i] == r2d::pose_reply_t::POSE_STALE;
  EXPECT_GT(stale, 10);
  EXPECT_GT(replies[0].map_age, cfg.traversability.max_pose_age);
  EXPECT_EQ(replies[1].request_id, 42);
  EXPECT_EQ(replies[1].status, r2d::pose_reply_t::STATUS_BAD_POSE);

  const auto live =
      r2d::test::read_messages<r2d::traversability_map_t>(rec, cfg.channels.traversability);
  ASSERT_GE(live.size(), 2u);
  EXPECT_EQ(replies[0].map_utime, live.back().utime);
  EXPECT_EQ(live.back().source, r2d::traversability_map_t::SOURCE_RIGID);  // no model loaded
  EXPECT_EQ(live.back().stale, 1);
  EXPECT_EQ(live.front().stale, 0);  // made while poses flowed
  // Status counts every refresh, whichever of the two regions made it,
  // and the last map says how many were skipped before it.
  EXPECT_EQ(last.stage_runs[2], static_cast<int64_t>(live.size()));
  EXPECT_EQ(last.refreshes, static_cast<int64_t>(live.size()));
  EXPECT_GE(last.refreshes_skipped, live.back().refreshes_skipped);
  // At most one per period of the run (it is ~10 s alone, more contended).
  EXPECT_LT(last.refreshes_skipped, 600);
  EXPECT_GE(last.map_age, 0.f);
  float oldest = 0, newest = 1e9f;
  for (size_t i = 0; i < live.size(); ++i) {
    EXPECT_GE(live[i].age, 0.f) << i;
    EXPECT_LT(live[i].age, 600.f) << i;
    if (i > 0) {
      EXPECT_GE(live[i].refreshes_skipped, live[i - 1].refreshes_skipped);
    }
    if (live[i].stale == 0) {
      oldest = std::max(oldest, live[i].age);
      newest = std::min(newest, live[i].age);
    }
  }
  // Predictions made before the rover got there, against what it then had.
  double rmse[2];
  const int scored = score_traversability(live, truth, rmse);
  if (!contended) {
    EXPECT_GT(scored, 100);
    for (double e : rmse) EXPECT_LT(e, 3.0 * M_PI / 180);
  }
  const int same = maps_equal_to_the_replay(cfg, live);
  std::printf(
      "%s: %zu maps (%lld skipped), %d equal to the replay's at equal map time; age of the "
      "maps made while poses flowed %.3f-%.3f s; the replies' map %.2f s old\n",
      contended ? "two busy loops competing" : "alone", live.size(),
      static_cast<long long>(last.refreshes_skipped), same, newest, oldest, replies[0].map_age);
  EXPECT_EQ(same, static_cast<int>(live.size()));
}

}  // namespace

TEST(SimLogs, LogplayerIntoLiveOnboardLosesNothingAndMapsEqualTheReplayAtEqualMapTime) {
  live_against_the_replay(false);
}

// The same with two busy loops on the two cores: maps come later and fewer
// (refreshes skipped, counted), and still lose nothing, say their age and
// equal the replay's at equal map time. Not under the sanitizers: there the
// process is several times slower and the suite runs another test beside
// the two loops, which is not the load this claims to survive (a datagram
// was lost and counted missed once, 2026-12-22); the uncontended live run
// above still runs sanitized.
TEST(SimLogs, UnderCpuContentionTheLiveProcessStillLosesNothingAndSaysHowOldItsMapsAre) {
#ifdef R2D_SANITIZED
  GTEST_SKIP() << "a timing claim about the Release build (see the comment above)";
#endif
  live_against_the_replay(true);
}

TEST(SimLogs, CameraSeesTheGroundBeforeTheFrontWheelsReachIt) {
  // For front-wheel contacts along the drive, some frame taken at least
  // 0.5 s earlier must show that spot (projected with the true pose) with a
  // depth return near the expected range.
  ASSERT_EQ(tiny().rc, 0);
  const r2d::Config cfg = r2d::load_config(kConfig);
  const auto truth = r2d::test::read_messages<r2d::sim_truth_t>(tiny().log, cfg.channels.truth);
  const auto depth = r2d::test::read_messages<r2d::depth_frame_t>(tiny().log, cfg.channels.depth);
  const Eigen::Isometry3d cam_in_body = r2d::optical_to_body(cfg.camera);
  const auto& c = cfg.camera;
  auto truth_at = [&](int64_t utime) -> const r2d::sim_truth_t& {
    for (const auto& t : truth) {
      if (t.utime >= utime) return t;
    }
    return truth.back();
  };
  int asked = 0, seen = 0;
  // The first 0.5 m ahead of the front wheels at the start lie below the
  // camera's view (it looks 0.8 m ahead of the body): start past them.
  for (size_t k = 200; k < truth.size(); k += 10) {
    for (int w : {r2d::kLF, r2d::kRF}) {
      const Eigen::Vector3d spot(truth[k].wheels[w].contact[0], truth[k].wheels[w].contact[1],
                                 truth[k].wheels[w].contact[2]);
      ++asked;
      bool found = false;
      for (const auto& f : depth) {
        if (f.utime > truth[k].utime - 500'000 || found) continue;
        const auto& tf = truth_at(f.utime);
        Eigen::Isometry3d body = Eigen::Isometry3d::Identity();
        body.linear() = Eigen::Quaterniond(tf.orientation[0], tf.orientation[1], tf.orientation[2],
                                           tf.orientation[3])
                            .toRotationMatrix();
        body.translation() = Eigen::Vector3d(tf.position[0], tf.position[1], tf.position[2]);
        const Eigen::Vector3d p = (body * cam_in_body).inverse() * spot;
        if (p.z() <= c.min_range) continue;
        const int u = static_cast<int>(std::lround(c.fx * p.x() / p.z() + c.cx));
        const int v = static_cast<int>(std::lround(c.fy * p.y() / p.z() + c.cy));
        if (u < 0 || v < 0 || u >= c.width || v >= c.height) continue;
        const cv::Mat img = cv::imdecode(f.data, cv::IMREAD_UNCHANGED);
        ASSERT_EQ(img.type(), CV_16UC1);
        const double z = img.at<uint16_t>(v, u) * c.metres_per_unit;
        // The spot may have sunk since: allow for noise and a few cm of sinkage.
        found = z > 0 && std::fabs(z - p.z()) < 0.08;
      }
      seen += found;
    }
  }
  ASSERT_GT(asked, 40);
  EXPECT_GE(seen, asked * 9 / 10) << seen << " of " << asked;
}

namespace {

// 'tiny' (seed 3, the fixture's) with the slowly varying localisation error
// switched off: only the 3 mm white noise on position is left.
const std::string& exact_pose_tiny() {
  static const std::string log = [] {
    r2d::sim::ScenarioSpec s = r2d::sim::preset_scenario("tiny", 3);
    s.sensors.pose_pos_sigma = 0;
    s.sensors.pose_att_sigma = 0;
    const std::string dir = r2d::test::make_temp_dir("acc");
    r2d::sim::save_scenario(s, dir + "/exact-pose.yaml");
    const std::string out = dir + "/exact.log";
    const int rc = run_command({R2D_SIM_BIN, "--scenario", dir + "/exact-pose.yaml", "--seed", "3",
                                "--out", out, "--config", kConfig, "--quiet"},
                               600);
    return rc == 0 ? out : std::string();
  }();
  return log;
}

}  // namespace

TEST(SimLogs, MapAccuracyOnRigidGroundAhead) {
  // The mapper's own error: height RMSE over rigid cells 0.5-3 m ahead, seen
  // before the wheels got there, <= 1.5 cm with the view covered. Measured
  // on 'tiny' with exact localisation, so that the figure is the mapper's
  // and not one 10 s draw of the pose error (r2d-logtool map-accuracy on
  // 'validate' gives it with the full sensor model).
  const std::string& log = exact_pose_tiny();
  ASSERT_FALSE(log.empty());
  const r2d::MapAccuracy a =
      r2d::evaluate_map_accuracy(r2d::load_config(log + ".config.yaml"), log);
  EXPECT_GT(a.snapshots, 5);
  EXPECT_LE(a.rms_rigid_05_3, 0.015);
  EXPECT_GT(a.coverage_05_3, 0.95);
  EXPECT_GT(a.cells_rigid[1], 1000);
}

TEST(SimLogs, ExportsOpenInTheirOwnTools) {
  ASSERT_EQ(tiny().rc, 0);
  const r2d::Config cfg = r2d::load_config(tiny().log + ".config.yaml");
  const std::string dir = r2d::test::make_temp_dir("export");
  r2d::ExportOptions opt;
  opt.octomap = dir + "/traverse.bt";
  opt.png = dir + "/elevation.png";
  opt.mesh = dir + "/elevation.ply";
  const r2d::ExportReport rep = r2d::export_map(cfg, tiny().log, opt);
  EXPECT_GT(rep.frames, 40);
  // OctoMap reads its own file back.
  octomap::OcTree tree(0.1);
  ASSERT_TRUE(tree.readBinary(opt.octomap));
  EXPECT_DOUBLE_EQ(tree.getResolution(), cfg.map.resolution);
  EXPECT_EQ(tree.size(), rep.octomap_nodes);
  EXPECT_GT(tree.size(), 1000u);
  // The PNG decodes at the reported size.
  const cv::Mat img = cv::imread(opt.png);
  EXPECT_EQ(img.cols, rep.png_width);
  EXPECT_EQ(img.rows, rep.png_height);
  // assimp reads the mesh: one vertex per mapped cell, the triangles between.
  Assimp::Importer imp;
  const aiScene* s = imp.ReadFile(opt.mesh, 0);
  ASSERT_NE(s, nullptr) << imp.GetErrorString();
  ASSERT_EQ(s->mNumMeshes, 1u);
  EXPECT_EQ(s->mMeshes[0]->mNumVertices, rep.mesh_vertices);
  EXPECT_EQ(s->mMeshes[0]->mNumFaces, rep.mesh_faces);
  EXPECT_EQ(rep.mesh_vertices, rep.mosaic_cells);
  // Existing files are kept unless forced.
  EXPECT_THROW(r2d::export_map(cfg, tiny().log, opt), std::runtime_error);
}

namespace {

const std::string& tiny_config() {
  static const std::string c = tiny().log + ".config.yaml";
  return c;
}

double rmse_deg(const std::vector<double>& e) {
  double s = 0;
  for (double v : e) s += v * v;
  return e.empty() ? NAN : std::sqrt(s / static_cast<double>(e.size())) * 180 / M_PI;
}

}  // namespace

// The split of DEM-Kin's rigid error into the kinematic model's part, the
// map's and the pose's: the same terrain and route mapped with and without
// the localisation's slowly varying error. Without it the pose part
// shrinks; with it the map built from the erring poses carries most of the
// error unless the frames are registered to the map; the model's part is
// the same in all.
TEST(SimLogs, RigidErrorSplitsIntoTheModelTheMapAndThePose) {
  ASSERT_EQ(tiny().rc, 0);
  ASSERT_FALSE(exact_pose_tiny().empty());
  const r2d::Config cfg = r2d::load_config(tiny_config());
  r2d::Config unregistered = cfg;
  unregistered.map.registration.enabled = false;
  struct Split {
    std::array<double, 4> total{}, model{}, map{}, pose{};
    long long n = 0;
  };
  auto split = [&](const std::string& log, const r2d::Config& c) {
    const auto recs =
        r2d::collect_experience(c, std::nullopt, log, 0, r2d::ExperienceOptions{}, nullptr, {});
    Split s;
    for (const auto& r : recs) {
      if (!r.has_truth || !r.rigid.dem.valid || !r.dem_true_pose_valid) continue;
      if (!r.dem_true_terrain_valid) continue;
      if (r2d::deformation_observed(r.truth_rigid, r.truth_deformed, 0.1)) continue;
      const auto dem = r2d::angles_of(r.rigid.dem);
      for (int a = 0; a < 4; ++a) {
        s.total[a] += std::pow(dem[a] - r.truth_rigid[a], 2);
        s.model[a] += std::pow(r.dem_true_terrain[a] - r.truth_rigid[a], 2);
        s.map[a] += std::pow(r.dem_true_pose[a] - r.dem_true_terrain[a], 2);
        s.pose[a] += std::pow(dem[a] - r.dem_true_pose[a], 2);
      }
      ++s.n;
    }
    for (int a = 0; a < 4; ++a) {
      s.total[a] = std::sqrt(s.total[a] / static_cast<double>(s.n)) * 180 / M_PI;
      s.map[a] = std::sqrt(s.map[a] / static_cast<double>(s.n)) * 180 / M_PI;
      s.model[a] = std::sqrt(s.model[a] / static_cast<double>(s.n)) * 180 / M_PI;
      s.pose[a] = std::sqrt(s.pose[a] / static_cast<double>(s.n)) * 180 / M_PI;
    }
    return s;
  };
  const Split noisy = split(tiny().log, unregistered), exact = split(exact_pose_tiny(), cfg),
              registered = split(tiny().log, cfg);
  ASSERT_GT(noisy.n, 150);
  ASSERT_GT(registered.n, 150);
  ASSERT_GT(exact.n, 150);
  for (int a = 0; a < 4; ++a) {
    // The pose's part follows the pose's error (what is left without it is
    // the 3 mm white noise moving wheels across 5 cm cells)...
    EXPECT_GT(noisy.pose[a], 0.25) << a;
    EXPECT_LT(exact.pose[a], 0.8 * noisy.pose[a]) << a;
    // ...the model's part (the same true terrain at the same true poses)
    // does not see the localisation at all...
    EXPECT_NEAR(noisy.model[a], exact.model[a], 0.15) << a;
    // ...and no part exceeds what the three together could give.
    EXPECT_LE(noisy.total[a], noisy.model[a] + noisy.map[a] + noisy.pose[a] + 1e-9) << a;
  }
  // Frames fused at wrong poses make a wrong map: pitch and the right bogie
  // (1.6 and 1.7 degrees in all here) are mostly that.
  EXPECT_GT(noisy.map[1], 2 * exact.map[1]);
  EXPECT_GT(noisy.map[3], 2 * exact.map[3]);
  EXPECT_GT(noisy.map[1], 2 * noisy.pose[1]);
  // Registered to the map, the same frames leave pitch's and the right
  // bogie's map part near what exact poses give.
  std::printf("map part [deg] unregistered / registered / exact poses:");
  for (int a = 0; a < 4; ++a)
    std::printf(" %.2f / %.2f / %.2f", noisy.map[a], registered.map[a], exact.map[a]);
  std::printf("\n");
  EXPECT_LT(registered.map[1], 0.6 * noisy.map[1]);
  EXPECT_LT(registered.map[3], 0.6 * noisy.map[3]);
  EXPECT_LT(registered.map[1], 1.5 * exact.map[1]);
  for (int a = 0; a < 4; ++a) EXPECT_NEAR(registered.model[a], exact.model[a], 0.15) << a;
  // A smooth wheel on 5 cm cell means against the contact solver on the
  // 1 cm surface: the left bogie's rocks (2.3 degrees) are the model's.
  EXPECT_GT(exact.model[2], 0.5 * exact.total[2]);
}

// The rigid predictors on the tiny log, through the real mapper and only
// depth seen before the wheels: DEM-Kin against the simulator's own rigid
// configuration at the true pose, and both predictors against experience.
TEST(SimLogs, RigidPredictionsAgainstSimulatorTruth) {
  ASSERT_EQ(tiny().rc, 0);
  const r2d::Config cfg = r2d::load_config(tiny_config());
  r2d::ExperienceStats st;
  const auto first =
      r2d::collect_experience(cfg, std::nullopt, tiny().log, 0, r2d::ExperienceOptions{}, &st, {});
  EXPECT_EQ(st.no_encoders, 0);
  EXPECT_EQ(st.states, st.poses);
  ASSERT_GT(first.size(), 400u);
  r2d::KinGpVeLearnReport rep;
  const r2d::KinGpVeParams p = r2d::learn_kin_gp_ve(first, r2d::KinGpVeLearnOptions{}, &rep);
  ASSERT_EQ(r2d::check_params(p, cfg.heading_bins), "");
  const auto recs =
      r2d::collect_experience(cfg, p, tiny().log, 0, r2d::ExperienceOptions{}, &st, {});
  std::array<std::vector<double>, 4> vs_truth;
  for (const auto& r : recs) {
    if (!r.rigid.dem.valid || !r.has_truth) continue;
    const auto d = r2d::angles_of(r.rigid.dem);
    for (int a = 0; a < 4; ++a) vs_truth[a].push_back(d[a] - r.truth_rigid[a]);
  }
  ASSERT_GT(vs_truth[0].size(), 150u);
  // The map, the 2 cm / 1 degree pose error the rover maps with, and DEM-Kin's
  // own approximations, all in one number per angle.
  for (int a = 0; a < 4; ++a) {
    std::printf("DEM-Kin vs simulator rigid truth, %s: %.2f deg RMSE over %zu states\n",
                r2d::kAngleNames[a], rmse_deg(vs_truth[a]), vs_truth[a].size());
    EXPECT_LT(rmse_deg(vs_truth[a]), 4.0) << r2d::kAngleNames[a];
  }
  const r2d::RigidEval e = r2d::evaluate_rigid(recs, p, 0.1);
  EXPECT_TRUE(e.split_by_truth);
  EXPECT_GT(e.states[r2d::kRigidGround], 150);
  for (int a = 0; a < 4; ++a) {
    SCOPED_TRACE(r2d::kAngleNames[a]);
    const double dem = e.rmse[r2d::kDemKin][r2d::kRigidGround][a];
    const double gp = e.rmse[r2d::kKinGpVe][r2d::kRigidGround][a];
    EXPECT_LT(dem, 6.0);
    EXPECT_LT(gp, 6.0);
    // Kin-GP-VE smooths DEM-Kin's lattice; it must not wander off it.
    EXPECT_LT(gp, 1.5 * dem + 0.5);
  }
}

// The trainer's CLI end to end: a kernel file that loads, never silently
// replaced, and the accuracy table.
TEST(SimLogs, TrainerCliLearnsAKernelAndPrintsTheRigidTable) {
  ASSERT_EQ(tiny().rc, 0);
  const std::string dir = r2d::test::make_temp_dir("train");
  const std::string kernel = dir + "/kin_gp_ve.yaml";
  ASSERT_EQ(run_command({R2D_TRAIN_BIN, "kernel", "--log", tiny().log, "--config", tiny_config(),
                         "--out", kernel, "--quiet"},
                        300, dir + "/kernel.txt"),
            0)
      << r2d::test::read_file(dir + "/kernel.txt");
  const r2d::Config cfg = r2d::load_config(tiny_config());
  const r2d::KinGpVeFile f = r2d::load_kin_gp_ve(kernel, cfg);
  EXPECT_EQ(f.logs, std::vector<std::string>{tiny().log});
  EXPECT_GT(f.states, 400);
  const std::string before = r2d::test::read_file(kernel);
  EXPECT_NE(run_command({R2D_TRAIN_BIN, "kernel", "--log", tiny().log, "--config", tiny_config(),
                         "--out", kernel, "--quiet"},
                        300, dir + "/again.txt"),
            0);
  EXPECT_NE(r2d::test::read_file(dir + "/again.txt").find("--force"), std::string::npos);
  EXPECT_EQ(r2d::test::read_file(kernel), before);
  ASSERT_EQ(run_command({R2D_TRAIN_BIN, "rigid-eval", "--kernel", kernel, "--log", tiny().log,
                         "--config", tiny_config(), "--quiet"},
                        300, dir + "/eval.txt"),
            0);
  const std::string table = r2d::test::read_file(dir + "/eval.txt");
  EXPECT_NE(table.find("RMSE [deg]"), std::string::npos) << table;
  for (const char* a : r2d::kAngleNames) EXPECT_NE(table.find(a), std::string::npos) << table;
  // The same kernel against another rover's configuration is refused.
  std::string other = r2d::test::read_file(tiny_config());
  const size_t at = other.find("half_track: 0.28");
  ASSERT_NE(at, std::string::npos);
  other.replace(at, 16, "half_track: 0.31");
  r2d::test::write_file(dir + "/other-rover.yaml", other);
  EXPECT_EQ(run_command({R2D_TRAIN_BIN, "rigid-eval", "--kernel", kernel, "--log", tiny().log,
                         "--config", dir + "/other-rover.yaml", "--quiet"},
                        300, dir + "/foreign.txt"),
            1);
  EXPECT_NE(r2d::test::read_file(dir + "/foreign.txt").find("config_hash"), std::string::npos)
      << r2d::test::read_file(dir + "/foreign.txt");
}

// CI trains a small R2D-TTE model on tiny end to end, loads it, and scores
// it on the same log. Uncalibrated, the GP must beat the rigid predictors
// on the data it was fitted to (it learnt something); calibrated on
// held-out folds, it may shrink what did not hold up, but never does worse
// than Kin-GP-VE by more than noise, even in sample.
TEST(SimLogs, TrainerFitsAModelAndEvaluatesIt) {
  ASSERT_EQ(tiny().rc, 0);
  const std::string dir = r2d::test::make_temp_dir("fit");
  const std::string model = dir + "/model", raw = dir + "/raw";
  const std::vector<std::string> small = {"--inducing", "24", "--opt-points", "200",
                                          "--restarts", "2",  "--max-evals",  "40",
                                          "--threads",  "2"};
  auto fit = [&](const std::string& out, const std::vector<std::string>& extra,
                 const std::string& txt) {
    std::vector<std::string> cmd = {R2D_TRAIN_BIN, "fit",         "--log", tiny().log,
                                    "--config",    tiny_config(), "--out", out};
    cmd.insert(cmd.end(), small.begin(), small.end());
    cmd.insert(cmd.end(), extra.begin(), extra.end());
    return run_command(cmd, 600, txt);
  };
  ASSERT_EQ(fit(model, {}, dir + "/fit.txt"), 0) << r2d::test::read_file(dir + "/fit.txt");
  ASSERT_EQ(fit(raw, {"--no-calibration", "--quiet"}, dir + "/raw.txt"), 0)
      << r2d::test::read_file(dir + "/raw.txt");
  const std::string fit_out = r2d::test::read_file(dir + "/fit.txt");
  EXPECT_NE(fit_out.find("[stage 4/4]"), std::string::npos);  // progress shown
  EXPECT_NE(fit_out.find("-lml/point"), std::string::npos);
  EXPECT_NE(fit_out.find("held-out fold 3"), std::string::npos) << fit_out;
  EXPECT_NE(fit_out.find("hyperparameters at a bound"), std::string::npos) << fit_out;
  const r2d::Config cfg = r2d::load_config(tiny_config());
  const r2d::R2dModel m = r2d::load_r2d_model(model, cfg);
  EXPECT_EQ(m.posterior.Z.rows(), 24);
  EXPECT_GT(m.training.states, 150);
  EXPECT_EQ(m.training.folds, 3);
  for (const auto& c : m.calibration) {
    EXPECT_GE(c.bins, 1);
    for (int b = 0; b < c.bins; ++b) {
      EXPECT_GE(c.shrink[b], 0.0);
      EXPECT_LE(c.shrink[b], 1.0);
    }
  }
  // Refit into the same directory: refused, and the model is untouched.
  EXPECT_NE(run_command({R2D_TRAIN_BIN, "fit", "--log", tiny().log, "--config", tiny_config(),
                         "--out", model, "--quiet"},
                        600, dir + "/again.txt"),
            0);
  EXPECT_EQ(r2d::load_r2d_model(model, cfg).id, m.id);
  // The evaluation, in-process, through the onboard predictor.
  const auto recs = r2d::collect_experience(cfg, m.rigid.params, tiny().log, 0,
                                            r2d::ExperienceOptions{}, nullptr, {});
  {
    const r2d::R2dModel u = r2d::load_r2d_model(raw, cfg);
    EXPECT_EQ(u.training.folds, 0);
    r2d::R2dTte tte(u);
    const r2d::R2dEval e = r2d::evaluate_r2d(recs, tte, 0.1);
    EXPECT_GT(e.states[r2d::kRigidGround], 150);
    for (int a = 0; a < 4; ++a) {
      SCOPED_TRACE(r2d::kAngleNames[a]);
      EXPECT_LT(e.rmse[r2d::kEvR2dTte][r2d::kRigidGround][a],
                e.rmse[r2d::kEvKinGpVe][r2d::kRigidGround][a]);
      EXPECT_GT(e.cover2[r2d::kRigidGround][a], 0.5);
    }
    EXPECT_GT(e.auc, 0.6);
  }
  r2d::R2dTte tte(m);
  const r2d::R2dEval e = r2d::evaluate_r2d(recs, tte, 0.1);
  for (int a = 0; a < 4; ++a) {
    SCOPED_TRACE(r2d::kAngleNames[a]);
    EXPECT_LE(e.rmse[r2d::kEvR2dTte][r2d::kRigidGround][a],
              1.05 * e.rmse[r2d::kEvKinGpVe][r2d::kRigidGround][a]);
    EXPECT_GT(e.cover2[r2d::kRigidGround][a], 0.5);
  }
  // And the CLI's table.
  ASSERT_EQ(run_command({R2D_TRAIN_BIN, "eval", "--model", model, "--log", tiny().log, "--config",
                         tiny_config(), "--quiet"},
                        300, dir + "/eval.txt"),
            0);
  const std::string table = r2d::test::read_file(dir + "/eval.txt");
  EXPECT_NE(table.find("R2D-TTE"), std::string::npos) << table;
  EXPECT_NE(table.find("AUC"), std::string::npos) << table;

  // An oracle model (trained with the simulator's truth as inputs) is a
  // study's ceiling: r2d-onboard refuses it at start-up, naming why.
  const std::string oracle = dir + "/oracle";
  ASSERT_EQ(fit(oracle, {"--inputs", "oracle", "--quiet"}, dir + "/oracle.txt"), 0)
      << r2d::test::read_file(dir + "/oracle.txt");
  EXPECT_EQ(run_command({R2D_ONBOARD_BIN, "--config", tiny_config(), "--model", oracle, "--replay",
                         tiny().log, "--out", dir + "/oracle.log"},
                        60, dir + "/oracle-refused.txt"),
            2);
  EXPECT_NE(r2d::test::read_file(dir + "/oracle-refused.txt").find("simulator's truth"),
            std::string::npos)
      << r2d::test::read_file(dir + "/oracle-refused.txt");
  // The onboard process loads it and publishes R2D-TTE predictions...
  const std::string out = dir + "/replay.log";
  ASSERT_EQ(run_command({R2D_ONBOARD_BIN, "--config", tiny_config(), "--model", model, "--replay",
                         tiny().log, "--out", out},
                        300, dir + "/onboard.txt"),
            0)
      << r2d::test::read_file(dir + "/onboard.txt");
  const auto maps =
      r2d::test::read_messages<r2d::traversability_map_t>(out, cfg.channels.traversability);
  ASSERT_FALSE(maps.empty());
  EXPECT_EQ(maps.back().source, r2d::traversability_map_t::SOURCE_R2D);
  EXPECT_EQ(maps.back().model_id, m.id);
  EXPECT_NE(r2d::test::read_file(dir + "/onboard.txt").find(m.id), std::string::npos);
  // Deterministic with the model too: the same log, config and model give
  // byte-identical outputs.
  ASSERT_EQ(run_command({R2D_ONBOARD_BIN, "--config", tiny_config(), "--model", model, "--replay",
                         tiny().log, "--out", dir + "/again.log", "--quiet"},
                        300),
            0);
  EXPECT_TRUE(r2d::test::read_file(out) == r2d::test::read_file(dir + "/again.log"))
      << "replays differ";
  // ...and refuses it for a rover with other wheels, naming the problem.
  std::string other = r2d::test::read_file(tiny_config());
  const size_t at = other.find("wheel_radius: 0.06");
  ASSERT_NE(at, std::string::npos);
  other.replace(at, 18, "wheel_radius: 0.07");
  const std::string other_path = dir + "/other-rover.yaml";
  r2d::test::write_file(other_path, other);
  EXPECT_EQ(run_command({R2D_ONBOARD_BIN, "--config", other_path, "--model", model, "--replay",
                         tiny().log, "--out", dir + "/refused.log"},
                        60, dir + "/refused.txt"),
            2);
  const std::string why = r2d::test::read_file(dir + "/refused.txt");
  EXPECT_NE(why.find("model refused"), std::string::npos) << why;
  EXPECT_NE(why.find("config"), std::string::npos) << why;
}

// The README's first command, reduced: tools/demo.sh --tiny on the built
// programs. Every step must succeed, and the report must hold its tables
// and figures, made by r2d-onboard with the model it was given.
TEST(SimLogs, ReducedDemoRunsEndToEndAndWritesTheReport) {
  const std::string out = r2d::test::make_temp_dir("demo");
  ASSERT_EQ(run_command({"bash", R2D_SOURCE_DIR "/tools/demo.sh", "--tiny", "--bin", R2D_BINARY_DIR,
                         "--out", out},
                        900, out + "/demo.txt"),
            0)
      << r2d::test::read_file(out + "/demo.txt");
  const std::string said = r2d::test::read_file(out + "/demo.txt");
  EXPECT_NE(said.find("demo done"), std::string::npos);
  const std::string md = r2d::test::read_file(out + "/report/report.md");
  for (const char* s : {"## validate", "## harsh", "| rigid", "| deformable", "AUC",
                        "From r2d-onboard's replay", "The hazard layer", "Planned paths: "})
    EXPECT_NE(md.find(s), std::string::npos) << s;
  for (const char* log : {"validate", "harsh"}) {
    for (const char* f : {"-prediction.png", "-rmse.png", "-pdeform.png", "-map-roll.png",
                          "-map-pitch.png", "-map-pdeform.png", "-map-hazard.png"}) {
      const std::string png = out + "/report/" + log + f;
      const cv::Mat img = cv::imread(png);
      EXPECT_FALSE(img.empty()) << png;
      EXPECT_GT(img.cols, 200) << png;
      EXPECT_NE(md.find(std::string(log) + f), std::string::npos) << "report.md links " << log << f;
    }
  }
  // The quick study, with its checks and the oracle.
  const std::string study = r2d::test::read_file(out + "/study/study.md");
  for (const char* s : {"## Criteria", "**Do no harm**", "| oracle |", "## Diagnosis"})
    EXPECT_NE(study.find(s), std::string::npos) << s;
  EXPECT_NE(said.find("## Criteria"), std::string::npos);
  // The in-process replays used the model; the live run lost nothing.
  const r2d::Config cfg = r2d::load_config(out + "/harsh.log.config.yaml");
  const r2d::R2dModel m = r2d::load_r2d_model(out + "/model", cfg);
  const auto maps = r2d::test::read_messages<r2d::traversability_map_t>(
      out + "/onboard-harsh.log", cfg.channels.traversability);
  ASSERT_FALSE(maps.empty());
  EXPECT_EQ(maps.back().source, r2d::traversability_map_t::SOURCE_R2D);
  EXPECT_EQ(maps.back().model_id, m.id);
  const auto reports = r2d::test::read_status_log(out + "/live-outputs.log", cfg.channels.status);
  ASSERT_FALSE(reports.empty());
  EXPECT_EQ(reports.back().model_id, m.id);
  expect_every_input_accepted(reports.back(), out + "/harsh.log", cfg);
}

// The per-state export: the header is the documented column list, one row
// per experienced state, and the values read back equal the in-process
// predictions and the log's own messages.
TEST(SimLogs, ExportWritesOneDocumentedRowPerState) {
  ASSERT_EQ(tiny().rc, 0);
  const std::string dir = r2d::test::make_temp_dir("export");
  const r2d::Config cfg = r2d::load_config(tiny_config());
  r2d::R2dModel m = r2d::test::small_model(9, cfg);
  {
    r2d::ExperienceStats st;
    const auto first = r2d::collect_experience(cfg, std::nullopt, tiny().log, 0,
                                               r2d::ExperienceOptions{}, &st, {});
    r2d::KinGpVeLearnReport rep;
    m.rigid.params = r2d::learn_kin_gp_ve(first, r2d::KinGpVeLearnOptions{}, &rep);
  }
  r2d::write_r2d_model(dir + "/model", &m, cfg, false);
  const std::string csv = dir + "/states.csv";
  ASSERT_EQ(run_command({R2D_TRAIN_BIN, "export", "--model", dir + "/model", "--log", tiny().log,
                         "--config", tiny_config(), "--out", csv, "--quiet"},
                        300, dir + "/export.txt"),
            0)
      << r2d::test::read_file(dir + "/export.txt");
  std::istringstream in(r2d::test::read_file(csv));
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  const auto cols = r2d::state_csv_columns();
  std::string header;
  for (size_t i = 0; i < cols.size(); ++i) header += (i ? "," : "") + cols[i];
  EXPECT_EQ(line, header);
  auto col = [&](const std::string& name) {
    return static_cast<size_t>(std::find(cols.begin(), cols.end(), name) - cols.begin());
  };
  std::vector<std::vector<std::string>> rows;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::string cell;
    std::istringstream ls(line);
    while (std::getline(ls, cell, ',')) f.push_back(cell);
    if (!line.empty() && line.back() == ',') f.push_back("");
    ASSERT_EQ(f.size(), cols.size()) << line;
    rows.push_back(f);
  }
  const auto recs = r2d::collect_experience(cfg, m.rigid.params, tiny().log, 0,
                                            r2d::ExperienceOptions{}, nullptr, {});
  ASSERT_EQ(rows.size(), recs.size());
  r2d::R2dTte tte(m);
  const auto pred = r2d::predict_states(recs, &tte, m.rigid.params);
  const auto poses = r2d::test::read_messages<r2d::pose_t>(tiny().log, cfg.channels.pose);
  int with_r2d = 0, with_seen = 0, with_terrain = 0;
  for (size_t i = 0; i < rows.size(); ++i) {
    const auto& f = rows[i];
    ASSERT_EQ(std::stoll(f[col("utime")]), recs[i].utime);
    EXPECT_NEAR(std::stod(f[col("x")]), poses[i].position[0], 1e-6);
    EXPECT_NEAR(std::stod(f[col("exp_roll")]), recs[i].experienced[0], 1e-8);
    EXPECT_NEAR(std::stod(f[col("truth_bogie_left")]), recs[i].truth_deformed[2], 1e-8);
    EXPECT_EQ(std::stoi(f[col("has_truth")]), 1);
    const int mat = std::stoi(f[col("material_lf")]);
    EXPECT_TRUE(mat >= 0 && mat <= 4);
    EXPECT_GE(std::stod(f[col("sinkage_rr")]), 0.0);
    if (std::stoi(f[col("r2d_valid")])) {
      ++with_r2d;
      EXPECT_NEAR(std::stod(f[col("r2d_pitch")]), pred[i].r2d[1], 1e-8);
      EXPECT_NEAR(std::stod(f[col("r2d_sd_pitch")]), pred[i].r2d_sd[1], 1e-8);
      EXPECT_NEAR(std::stod(f[col("p_deform")]), pred[i].p_deform, 1e-8);
      EXPECT_FALSE(f[col("in_bogie_right_curv")].empty());
    } else {
      EXPECT_TRUE(f[col("r2d_pitch")].empty());
    }
    // DEM-Kin at the true pose, read back: present wherever it found ground.
    ASSERT_EQ(std::stoi(f[col("dem_true_pose_valid")]), recs[i].dem_true_pose_valid ? 1 : 0);
    if (recs[i].dem_true_pose_valid) {
      EXPECT_NEAR(std::stod(f[col("dem_true_pose_bogie_left")]), recs[i].dem_true_pose[2], 1e-8);
    } else {
      EXPECT_TRUE(f[col("dem_true_pose_bogie_left")].empty());
    }
    // And on the true terrain beside the simulated log.
    ASSERT_EQ(std::stoi(f[col("dem_true_terrain_valid")]), recs[i].dem_true_terrain_valid ? 1 : 0);
    with_terrain += recs[i].dem_true_terrain_valid;
    if (recs[i].dem_true_terrain_valid) {
      EXPECT_NEAR(std::stod(f[col("dem_true_terrain_pitch")]), recs[i].dem_true_terrain[1], 1e-8);
    }
    if (!f[col("seen_distance")].empty()) {
      ++with_seen;
      // Ground under the wheels is last seen from the camera's footprint:
      // never behind the rover, never beyond the camera's range.
      EXPECT_GE(std::stod(f[col("seen_distance")]), 0.0);
      EXPECT_LE(std::stod(f[col("seen_distance")]), 5.0);
    }
  }
  EXPECT_GT(with_r2d, 150);
  EXPECT_GT(with_seen, 150);
  EXPECT_GT(with_terrain, 400);
}

// The study, as CI runs it: the quick version on tiny logs. Every output is
// there, the tables hold the rows asked for and the oracle, the figures
// decode, and the same command gives the same numbers.
TEST(SimLogs, QuickStudyWritesItsTablesAndIsReproducible) {
  ASSERT_EQ(tiny().rc, 0);
  const std::string dir = r2d::test::make_temp_dir("study");
  const std::string other = dir + "/tiny4.log";
  ASSERT_EQ(run_command({R2D_SIM_BIN, "--scenario", "tiny", "--seed", "4", "--out", other,
                         "--config", kConfig, "--threads", "2", "--quiet"},
                        300),
            0);
  auto study = [&](const std::string& out) {
    return run_command({R2D_TRAIN_BIN, "study", "--train", tiny().log, "--eval", other, "--config",
                        tiny_config(), "--out", out, "--quick", "--row", "N1:latent=1", "--row",
                        "uncalibrated:calibration=off", "--threads", "2"},
                       600, out + ".txt");
  };
  ASSERT_EQ(study(dir + "/a"), 0) << r2d::test::read_file(dir + "/a.txt");
  const std::string md = r2d::test::read_file(dir + "/a/study.md");
  for (const char* s :
       {"## Criteria", "**Do no harm**", "## Held out", "| paper |", "| oracle |", "| N1 |",
        "| uncalibrated |", "Against the noise-free truth", "## Diagnosis",
        "PITC against the exact GP", "tiny4-rmse.png",
        "Where DEM-Kin's error on rigid ground comes from", "| states | truth | colour |"})
    EXPECT_NE(md.find(s), std::string::npos) << s;
  // Both logs are depth-only: the log table says they had no colour.
  {
    const std::string logs =
        md.substr(md.find("## Logs"), md.find("Kin-GP-VE kernel") - md.find("## Logs"));
    size_t none = 0;
    for (size_t at = logs.find(" | yes | none |"); at != std::string::npos;
         at = logs.find(" | yes | none |", at + 1))
      ++none;
    EXPECT_EQ(none, 2u) << logs;
  }
  // The split's row for all of the held-out log's rigid ground: four parts
  // per angle, the model's among them (the simulated log has its terrain).
  {
    const size_t at = md.find("| tiny4 | all | ", md.find("Where DEM-Kin's error on rigid ground"));
    ASSERT_NE(at, std::string::npos);
    std::istringstream row(md.substr(at, md.find('\n', at) - at));
    std::vector<std::string> cells;
    for (std::string c; std::getline(row, c, '|');) cells.push_back(c);
    ASSERT_EQ(cells.size(), 8u) << row.str();  // "", log, ground, states, 4 angles
    EXPECT_GT(std::stoi(cells[3]), 50);
    for (int a = 4; a < 8; ++a) {
      std::istringstream parts(cells[a]);
      int numbers = 0;
      for (std::string p; parts >> p;) numbers += p != "·" && std::isfinite(std::stod(p));
      EXPECT_EQ(numbers, 4) << cells[a];
    }
  }
  for (const char* f :
       {"-rmse.png", "-ratio.png", "-coverage.png", "-reliability.png", "-prediction.png"}) {
    const cv::Mat img = cv::imread(dir + "/a/tiny4" + f);
    EXPECT_FALSE(img.empty()) << f;
  }
  const std::string cells = r2d::test::read_file(dir + "/a/study.csv");
  EXPECT_EQ(
      cells.substr(0, cells.find('\n')),
      "log,method,family,split,angle,target,n,blocks,rmse_deg,rmse_lo,rmse_hi,p95_deg,"
      "ratio_kin,ratio_kin_lo,ratio_kin_hi,ratio_dem,ratio_dem_lo,ratio_dem_hi,cover1,cover2,"
      "outside95,outside95_lo,outside95_hi,half_width95_deg,outside99,outside99_lo,outside99_hi,"
      "half_width99_deg,worst_outside95,worst_outside95_lo,worst_outside95_hi,worst_half_width95_"
      "deg,worst_outside99,worst_outside99_lo,worst_outside99_hi,worst_half_width99_deg,two_sd_"
      "deg");
  EXPECT_NE(r2d::test::read_file(dir + "/a/study.yaml").find("--quick"), std::string::npos);
  // Not replaced without --force; the same command elsewhere, the same numbers.
  EXPECT_NE(study(dir + "/a"), 0);
  ASSERT_EQ(study(dir + "/b"), 0) << r2d::test::read_file(dir + "/b.txt");
  EXPECT_TRUE(cells == r2d::test::read_file(dir + "/b/study.csv")) << "study.csv differs";
  EXPECT_TRUE(r2d::test::read_file(dir + "/a/deform.csv") ==
              r2d::test::read_file(dir + "/b/deform.csv"));
}

// The quick study on a log with colour: the appearance rows and the
// rover's appearance experience (its row and its gain by metres driven)
// appear by themselves, the experience learnt from the training log's
// colour.
TEST(SimLogs, QuickStudyWithColourScoresTheAppearanceExperience) {
  ASSERT_FALSE(tiny_color().empty());
  const std::string dir = r2d::test::make_temp_dir("study-colour");
  ASSERT_EQ(
      run_command({R2D_TRAIN_BIN, "study", "--train", tiny_color(), "--eval", tiny_color(),
                   "--config", tiny_config(), "--out", dir + "/s", "--quick", "--threads", "2"},
                  600, dir + "/s.txt"),
      0)
      << r2d::test::read_file(dir + "/s.txt");
  const std::string md = r2d::test::read_file(dir + "/s/study.md");
  const std::string said = r2d::test::read_file(dir + "/s.txt");
  for (const char* s : {"| appearance |", "| paper+appearance-experience@1.0m |",
                        "## Appearance experience by metres driven", "| 0–5 | deformable ("})
    EXPECT_NE(md.find(s), std::string::npos) << s;
  // The log table says how much of each log had colour under the rover.
  {
    const std::string logs =
        md.substr(md.find("## Logs"), md.find("Kin-GP-VE kernel") - md.find("## Logs"));
    // The last cell of each log's row: "NN %".
    int rows = 0;
    std::istringstream lines(logs);
    for (std::string line; std::getline(lines, line);) {
      const size_t at = line.find(" | yes | ");
      if (at == std::string::npos) continue;
      ++rows;
      const std::string cell = line.substr(at + 9);
      EXPECT_NE(cell.find(" % |"), std::string::npos) << line;
      EXPECT_GT(std::atoi(cell.c_str()), 50) << line;
    }
    EXPECT_EQ(rows, 2) << logs;
    EXPECT_EQ(logs.find("| none |"), std::string::npos) << logs;
  }
  EXPECT_NE(said.find("[appearance experience] replayed on the training logs from an empty store"),
            std::string::npos)
      << said;
}

namespace {

int64_t resident_bytes() {
  long pages = 0, resident = 0;
  std::FILE* f = std::fopen("/proc/self/statm", "r");
  if (f == nullptr) return -1;
  const int n = std::fscanf(f, "%ld %ld", &pages, &resident);
  std::fclose(f);
  return n == 2 ? static_cast<int64_t>(resident) * ::sysconf(_SC_PAGESIZE) : -1;
}

struct LoggedEvent {
  std::string channel;
  int64_t timestamp;
  std::vector<uint8_t> bytes;
};

}  // namespace

// Fixed memory, proven over a long replay: the tiny log with its colour
// stream played back to back (utimes shifted, so the streams run on) through
// the whole onboard pipeline with a model, a 1 000-pose query every second.
// After the first lap: zero heap allocations, resident memory flat. (Region
// refresh at 0.2 Hz to keep the run short.) In the suite, 5 minutes of
// simulated time (1, six laps, under the sanitizers); R2D_SOAK_MINUTES sets
// it, and tools/soak.sh runs the long one.
TEST(SimLogs, LongReplayAllocatesNothingAndKeepsResidentMemoryFlat) {
  ASSERT_EQ(tiny().rc, 0);
  const std::string& tiny_log = tiny_color();
  ASSERT_FALSE(tiny_log.empty());
#ifdef R2D_SANITIZED
  double minutes = 1;
#else
  double minutes = 5;
#endif
  if (const char* env = std::getenv("R2D_SOAK_MINUTES")) {
    char* end = nullptr;
    minutes = std::strtod(env, &end);
    ASSERT_TRUE(end != env && *end == '\0' && minutes >= 1 && minutes <= 24 * 60)
        << "R2D_SOAK_MINUTES=" << env << ": want minutes of simulated time, 1 to 1440";
  }
  r2d::Config cfg = r2d::load_config(tiny_config());
  cfg.traversability.refresh_rate = 0.2;
  // With an experience kernel: the rover's own experience is taken in and
  // conditions every map, in the same fixed memory.
  const r2d::R2dModel model =
      r2d::test::small_model(4, cfg, 12, r2d::R2dInputSet::kPaper, /*experience=*/true);
  std::vector<LoggedEvent> events;
  {
    lcm_eventlog_t* log = lcm_eventlog_create(tiny_log.c_str(), "r");
    ASSERT_NE(log, nullptr);
    while (lcm_eventlog_event_t* ev = lcm_eventlog_read_next_event(log)) {
      const auto* d = static_cast<const uint8_t*>(ev->data);
      events.push_back({ev->channel, ev->timestamp, std::vector<uint8_t>(d, d + ev->datalen)});
      lcm_eventlog_free_event(ev);
    }
    lcm_eventlog_destroy(log);
  }
  ASSERT_GT(events.size(), 1000u);
  const auto truth = r2d::test::read_messages<r2d::sim_truth_t>(tiny_log, cfg.channels.truth);
  std::vector<r2d::query_pose_t> ahead;
  for (int i = 0; i < cfg.onboard.max_query_poses; ++i)
    ahead.push_back(
        {truth.back().position[0] + 0.002 * i, truth.back().position[1] - 0.5 + 0.001 * i, 0.0});
  const std::vector<uint8_t> query = r2d::test::encode_pose_query(1, ahead);

  std::FILE* quiet = std::fopen("/dev/null", "w");
  r2d::OnboardProcess p(cfg, r2d::status_t::MODE_REPLAY, quiet, &model);
  const int64_t lap = events.back().timestamp - events.front().timestamp + 20'000;
  const int laps = static_cast<int>(std::ceil(minutes * 60e6 / static_cast<double>(lap)));
  int64_t now = 0, next_query = 0, replies = 0, refreshes = 0, warm_rss = 0, max_rss = 0;
  p.start(events.front().timestamp);
  for (int k = 0; k < laps; ++k) {
    if (k == 1) {
      warm_rss = resident_bytes();
      r2d::test::arm_alloc_counter();
    }
    for (LoggedEvent& e : events) {
      if (k > 0 && e.channel != cfg.channels.truth) r2d::test::shift_message_utime(&e.bytes, lap);
      now = e.timestamp + k * lap;
      if (p.status_due(now)) p.encode_status(now, false);
      if (p.map_due(now)) p.encode_map(now);
      if (p.traversability_due(now)) refreshes += p.encode_traversability(now).size > 0;
      p.handle(e.channel.c_str(), e.bytes.data(), e.bytes.size(), now);
      if (now >= next_query) {
        p.handle(cfg.channels.query.c_str(), query.data(), query.size(), now);
        next_query = now + 1'000'000;
      }
      if (p.reply_pending()) replies += p.take_reply().size > 0;
    }
    if (k > 0) max_rss = std::max(max_rss, resident_bytes());
  }
  const int64_t allocations = r2d::test::disarm_alloc_counter();
  const r2d::EncodedMessage s = p.encode_status(now, true);
  r2d::status_t st;
  ASSERT_GT(st.decode(s.data, 0, static_cast<int>(s.size)), 0);
  std::fclose(quiet);
  std::printf(
      "%d laps, %.1f min simulated: %lld refreshes, %lld replies, %lld allocations after lap 1; "
      "resident %.1f MB after lap 1, max %.1f MB later\n",
      laps, static_cast<double>(laps * lap) / 60e6, static_cast<long long>(refreshes),
      static_cast<long long>(replies), static_cast<long long>(allocations),
      static_cast<double>(warm_rss) / 1048576.0, static_cast<double>(max_rss) / 1048576.0);
  EXPECT_GE(static_cast<double>(laps * lap), minutes * 60e6);
  EXPECT_EQ(allocations, 0);
  EXPECT_LE(max_rss - warm_rss, 1 << 20);  // flat: within 1 MB
  EXPECT_GT(refreshes, static_cast<int64_t>(minutes * 60 * 0.2 * 0.9));
  EXPECT_GT(replies, static_cast<int64_t>(minutes * 60 * 0.9));
  // Every input of every lap accepted: the stream never broke.
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(st.channels[c].rejected[static_cast<int>(r2d::Reason::kTimeBackwards)], 0);
    EXPECT_EQ(st.channels[c].accepted, st.channels[c].received) << st.channels[c].channel;
  }
  EXPECT_EQ(st.frames_fused, st.channels[0].accepted);
  // Colour too: every frame of every lap accepted and fused with its depth.
  EXPECT_EQ(st.channels[r2d::kColorChannel].accepted, st.channels[r2d::kColorChannel].received);
  EXPECT_GT(st.channels[r2d::kColorChannel].accepted, 0);
  EXPECT_EQ(st.color_frames_fused, st.frames_fused);
  EXPECT_GT(st.map_cells_colored, 1000);
  EXPECT_GT(st.experience_states, 100);
  EXPECT_GT(st.experience_sites, 3);  // the same 0.7 m lap, 0.1 m sites
}

// The rover's own experience across runs: taken in while driving, saved at
// shutdown, loaded at the next start-up and used from the first map on; the
// replay stays deterministic; a file another model learnt is refused, set
// aside (not overwritten) and the run goes on with an empty memory.
TEST(SimLogs, ExperienceIsSavedLoadedAndUsedAcrossRuns) {
  ASSERT_EQ(tiny().rc, 0);
  const std::string dir = r2d::test::make_temp_dir("experience");
  r2d::Config cfg = r2d::load_config(tiny_config());
  r2d::R2dModel a = r2d::test::small_model(4, cfg, 12, r2d::R2dInputSet::kPaper, true);
  r2d::R2dModel b = r2d::test::small_model(5, cfg, 12, r2d::R2dInputSet::kPaper, true);
  r2d::write_r2d_model(dir + "/a", &a, cfg, false);
  r2d::write_r2d_model(dir + "/b", &b, cfg, false);
  ASSERT_NE(a.id, b.id);
  const std::string exp_path = dir + "/rover.experience";
  std::string text = r2d::test::read_file(tiny_config());
  const std::string key = "path: \"\"";
  const size_t at = text.find(key, text.find("\nexperience:"));
  ASSERT_NE(at, std::string::npos);
  text.replace(at, key.size(), "path: \"" + exp_path + "\"");
  const std::string cfg_path = dir + "/with-experience.yaml";
  r2d::test::write_file(cfg_path, text);
  ASSERT_EQ(r2d::load_config(cfg_path).experience.path, exp_path);

  auto replay = [&](const std::string& model, const std::string& name) {
    const std::string out = dir + "/" + name + ".log";
    EXPECT_EQ(run_command({R2D_ONBOARD_BIN, "--config", cfg_path, "--model", model, "--replay",
                           tiny().log, "--out", out},
                          300, dir + "/" + name + ".txt"),
              0)
        << r2d::test::read_file(dir + "/" + name + ".txt");
    return out;
  };
  auto reports = [&](const std::string& out) {
    return r2d::test::read_status_log(out, cfg.channels.status);
  };
  // First run: nothing saved yet; the memory fills as the rover drives.
  const std::string first = replay(dir + "/a", "first");
  EXPECT_NE(r2d::test::read_file(dir + "/first.txt").find("no experience saved yet"),
            std::string::npos);
  ASSERT_FALSE(r2d::test::read_file(exp_path).empty());
  const auto r1 = reports(first);
  ASSERT_GE(r1.size(), 3u);
  EXPECT_EQ(r1.front().experience_states, 0);
  EXPECT_GT(r1.back().experience_states, 20);  // 2 cm apart over the drive
  EXPECT_GT(r1.back().experience_conditioned, 0.f);
  const int64_t saved_states = r1.back().experience_states;
  const std::string saved_bytes = r2d::test::read_file(exp_path);

  // Second run: starts with what the first took in and conditions its
  // first maps on it, so its predictions differ from the first run's.
  const std::string second = replay(dir + "/a", "second");
  EXPECT_NE(r2d::test::read_file(dir + "/second.txt").find("experience sites loaded"),
            std::string::npos)
      << r2d::test::read_file(dir + "/second.txt");
  const auto r2 = reports(second);
  ASSERT_GE(r2.size(), 3u);
  EXPECT_EQ(r2.front().experience_states, saved_states);
  const auto m1 =
      r2d::test::read_messages<r2d::traversability_map_t>(first, cfg.channels.traversability);
  const auto m2 =
      r2d::test::read_messages<r2d::traversability_map_t>(second, cfg.channels.traversability);
  ASSERT_FALSE(m1.empty());
  ASSERT_EQ(m1.size(), m2.size());
  EXPECT_NE(m1.front().roll, m2.front().roll);

  // Deterministic: the same saved experience gives the same replay.
  r2d::test::write_file(exp_path, saved_bytes);
  const std::string again = replay(dir + "/a", "again");
  EXPECT_TRUE(r2d::test::read_file(second) == r2d::test::read_file(again)) << "replays differ";

  // Another model: the file is refused and set aside under another name,
  // byte for byte; the run starts empty, like the first run did.
  r2d::test::write_file(exp_path, saved_bytes);
  const std::string other = replay(dir + "/b", "other");
  const std::string why = r2d::test::read_file(dir + "/other.txt");
  EXPECT_NE(why.find("learnt with model " + a.id), std::string::npos) << why;
  const size_t moved = why.find("moved to ");
  ASSERT_NE(moved, std::string::npos) << why;
  const std::string aside = why.substr(moved + 9, why.find(')', moved) - moved - 9);
  EXPECT_NE(aside.find(".refused."), std::string::npos) << aside;
  EXPECT_TRUE(r2d::test::read_file(aside) == saved_bytes);
  const auto r3 = reports(other);
  ASSERT_FALSE(r3.empty());
  EXPECT_EQ(r3.front().experience_states, 0);
  EXPECT_GT(r3.back().experience_states, 20);
  // What it saved is its own, and loads for it.
  r2d::ExperienceMemory mem(b.experience, r2d::experience_spec(cfg),
                            cfg.map.size_cells * cfg.map.resolution);
  EXPECT_NO_THROW(
      mem.load(exp_path, b.id, r2d::model_relevant_hash(cfg), cfg.experience.world_frame));
  EXPECT_EQ(mem.stats().states, r3.back().experience_states);
}

// Live, the worker conditions on a copy of the experience taken when the
// refresh starts, while the input path goes on taking experience in: fed
// the same inputs at the same times, and waited for, the live process
// publishes byte for byte the maps the in-line replay does.
TEST(SimLogs, LiveWorkerConditionsOnTheExperienceTheReplayDoes) {
  ASSERT_EQ(tiny().rc, 0);
  r2d::Config cfg = r2d::load_config(tiny_config());
  // Live, two services take turns, so a node's reuse and the map cells a
  // region took rest on another history than in replay: compare without
  // reuse, taking every change.
  cfg.traversability.reuse_tolerance = 0;
  cfg.traversability.height_tolerance = 0;
  const r2d::R2dModel model =
      r2d::test::small_model(4, cfg, 12, r2d::R2dInputSet::kPaper, /*experience=*/true);
  std::FILE* quiet = std::fopen("/dev/null", "w");
  r2d::OnboardProcess replay(cfg, r2d::status_t::MODE_REPLAY, quiet, &model);
  r2d::OnboardProcess live(cfg, r2d::status_t::MODE_LIVE, quiet, &model);
  lcm_eventlog_t* log = lcm_eventlog_create(tiny().log.c_str(), "r");
  ASSERT_NE(log, nullptr);
  bool started = false;
  int maps = 0, conditioned = 0;
  while (lcm_eventlog_event_t* ev = lcm_eventlog_read_next_event(log)) {
    const int64_t now = ev->timestamp;
    if (!started) {
      replay.start(now);
      live.start(now);
      started = true;
    }
    ASSERT_EQ(replay.traversability_due(now), live.traversability_due(now)) << now;
    if (replay.traversability_due(now)) {
      const r2d::EncodedMessage a = replay.encode_traversability(now);
      const std::vector<uint8_t> want(a.data, a.data + a.size);
      live.start_traversability(now);
      r2d::EncodedMessage b{nullptr, 0};
      while (!live.traversability_ready(now, &b))
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      EXPECT_TRUE(want == std::vector<uint8_t>(b.data, b.data + b.size))
          << "map " << maps << " at " << now;
      ++maps;
      conditioned += live.traversability().region().last_stats().conditioned > 0;
    }
    replay.handle(ev->channel, ev->data, static_cast<size_t>(ev->datalen), now);
    live.handle(ev->channel, ev->data, static_cast<size_t>(ev->datalen), now);
    lcm_eventlog_free_event(ev);
  }
  lcm_eventlog_destroy(log);
  std::fclose(quiet);
  EXPECT_GE(maps, 5);
  EXPECT_GE(conditioned, 2);  // experience was in use, not only present
  ASSERT_NE(live.experience(), nullptr);
  EXPECT_EQ(live.experience()->memory().stats().states,
            replay.experience()->memory().stats().states);
}
