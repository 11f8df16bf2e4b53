// The Java jar that lcm-spy uses decodes what the C++ side encodes: one
// message of every r2d type, written by C++, read back by the Java classes.
#include <gtest/gtest.h>

#include <r2d/channel_stats_t.hpp>
#include <r2d/chassis_t.hpp>
#include <r2d/color_frame_t.hpp>
#include <r2d/config_estimate_t.hpp>
#include <r2d/depth_frame_t.hpp>
#include <r2d/elevation_map_t.hpp>
#include <r2d/pose_query_t.hpp>
#include <r2d/pose_reply_t.hpp>
#include <r2d/pose_t.hpp>
#include <r2d/query_pose_t.hpp>
#include <r2d/sim_truth_t.hpp>
#include <r2d/status_t.hpp>
#include <r2d/traversability_map_t.hpp>
#include <r2d/wheel_truth_t.hpp>

#include "io/log_writer.hpp"
#include "support/subprocess.hpp"

TEST(JavaTypes, EveryTypeDecodesInJava) {
  const std::string dir = r2d::test::make_temp_dir("java");
  const std::string log = dir + "/all.log";
  {
    r2d::LogWriter w(log, false);
    auto put = [&](const auto& m) { w.write(std::decay_t<decltype(m)>::getTypeName(), 1, m); };
    r2d::depth_frame_t d{};
    d.nbytes = 3;
    d.data = {1, 2, 3};
    put(d);
    put(r2d::pose_t{});
    put(r2d::chassis_t{});
    r2d::color_frame_t c{};
    c.nbytes = 3;
    c.data = {4, 5, 6};
    put(c);
    r2d::elevation_map_t e{};
    e.ncells = 2;
    e.height = {1.f, 2.f};
    e.height_std = {0.1f, 0.2f};
    e.count = {1, 2};
    put(e);
    r2d::traversability_map_t t{};
    t.model_id = "m";
    t.nvalues = 1;
    for (auto* v : {&t.roll, &t.pitch, &t.bogie_left, &t.bogie_right, &t.roll_std, &t.pitch_std,
                    &t.bogie_left_std, &t.bogie_right_std, &t.roll_bound, &t.pitch_bound,
                    &t.bogie_left_bound, &t.bogie_right_bound}) {
      v->push_back(7);
    }
    t.p_deform = {9};
    t.tip_margin_lower = {5};
    t.verdict = {0};
    t.binding = {2};
    t.slack = {250};
    put(t);
    r2d::pose_query_t q{};
    q.nposes = 1;
    q.poses.resize(1);
    put(q);
    r2d::pose_reply_t r{};
    r.nposes = 1;
    r.poses.resize(1);
    r.rigid.resize(1);
    r.deform.resize(1);
    r.p_deform = {0.5f};
    r.pose_status = {0};
    r.pose_color = {0};
    r.tip_margin = {0.6f};
    r.tip_margin_std = {0.02f};
    r.bound = {{0.01f, 0.02f, 0.03f, 0.04f}};
    r.tip_margin_lower = {0.5f};
    r.rocker = {0.01f};
    r.clearance = {0.12f};
    r.verdict = {1};
    r.binding = {5};
    r.slack = {-0.25f};
    put(r);
    r2d::status_t s{};
    s.nchannels = 1;
    s.channels.resize(1);
    s.channels[0].channel = "X";
    s.nstages = 1;
    s.stage_name = {"ingest"};
    s.stage_last_ms = {1.f};
    s.stage_max_ms = {2.f};
    s.stage_runs = {3};
    s.stage_interval_runs = {1};
    s.stage_worst_ms = {4.f};
    put(s);
    put(r2d::sim_truth_t{});
    put(r2d::channel_stats_t{});
    put(r2d::config_estimate_t{});
    put(r2d::query_pose_t{});
    put(r2d::wheel_truth_t{});
    w.commit();
  }
  const std::string cp =
      std::string(R2D_LCM_JAR_PATH) + ":" + R2D_LCM_TYPES_JAR + ":" + R2D_JAVA_TEST_CLASSES;
  const int rc =
      r2d::test::run_command({"java", "-cp", cp, "DecodeLog", log}, 120, dir + "/java.txt");
  const std::string out = r2d::test::read_file(dir + "/java.txt");
  EXPECT_EQ(rc, 0) << out;
  for (const char* type :
       {"depth_frame_t", "pose_t", "chassis_t", "color_frame_t", "elevation_map_t",
        "traversability_map_t", "pose_query_t", "pose_reply_t", "status_t", "sim_truth_t",
        "channel_stats_t", "config_estimate_t", "query_pose_t", "wheel_truth_t"}) {
    EXPECT_NE(out.find(std::string("decoded ") + type + " 1"), std::string::npos) << type << "\n"
                                                                                  << out;
  }
}
