// Every r2d message type survives encode -> decode unchanged, and a
// truncated or mislabelled payload is refused by the generated decoder.
#include <gtest/gtest.h>

#include <cmath>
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
#include <random>
#include <vector>

#include "io/message_decoder.hpp"

namespace {

std::mt19937_64 rng(42);
double rnd() { return std::uniform_real_distribution<double>(-10, 10)(rng); }
template <typename I>
I rndi(I lo, I hi) {
  return static_cast<I>(std::uniform_int_distribution<int64_t>(lo, hi)(rng));
}

template <typename T>
std::vector<uint8_t> encode(const T& m) {
  std::vector<uint8_t> b(static_cast<size_t>(m.getEncodedSize()));
  EXPECT_EQ(m.encode(b.data(), 0, static_cast<int>(b.size())), static_cast<int>(b.size()));
  return b;
}

// Round trip: decode(encode(m)) re-encodes to the very same bytes, every
// strict prefix is refused, and so is a payload with another type's hash.
template <typename T>
T round_trip(const T& m) {
  const std::vector<uint8_t> b = encode(m);
  T d;
  EXPECT_EQ(d.decode(b.data(), 0, static_cast<int>(b.size())), static_cast<int>(b.size()));
  EXPECT_EQ(encode(d), b) << T::getTypeName();
  for (size_t cut = 0; cut < b.size(); cut += 1 + b.size() / 97) {
    T t;
    EXPECT_LT(t.decode(b.data(), 0, static_cast<int>(cut)), 0)
        << T::getTypeName() << " cut " << cut;
  }
  std::vector<uint8_t> wrong = b;
  wrong[3] ^= 0x40;  // inside the 8-byte type hash
  T w;
  EXPECT_LT(w.decode(wrong.data(), 0, static_cast<int>(wrong.size())), 0);
  return d;
}

r2d::config_estimate_t estimate() {
  r2d::config_estimate_t e;
  e.roll = rnd();
  e.pitch = rnd();
  e.bogie_left = rnd();
  e.bogie_right = rnd();
  e.roll_std = rnd();
  e.pitch_std = rnd();
  e.bogie_left_std = rnd();
  e.bogie_right_std = rnd();
  return e;
}

r2d::query_pose_t qpose() {
  r2d::query_pose_t q;
  q.x = rnd();
  q.y = rnd();
  q.heading = rnd();
  return q;
}

}  // namespace

TEST(LcmTypes, DepthFrame) {
  r2d::depth_frame_t f;
  f.utime = rndi<int64_t>(1, INT64_MAX);
  f.width = 7;
  f.height = 5;
  f.fx = rnd();
  f.fy = rnd();
  f.cx = rnd();
  f.cy = rnd();
  f.metres_per_unit = 0.001;
  f.encoding = r2d::depth_frame_t::ENCODING_PNG_U16;
  for (int i = 0; i < 70; ++i) f.data.push_back(rndi<uint8_t>(0, 255));
  f.nbytes = 70;
  const auto d = round_trip(f);
  EXPECT_EQ(d.utime, f.utime);
  EXPECT_EQ(d.data, f.data);
  EXPECT_EQ(d.fy, f.fy);
  // The decoder's fixed header layout agrees with the generated encoder.
  const std::vector<uint8_t> b = encode(f);
  EXPECT_EQ(b.size(), r2d::kDepthHeaderBytes + 70);
  const size_t o = r2d::kDepthNbytesOffset;
  EXPECT_EQ((b[o] << 24) | (b[o + 1] << 16) | (b[o + 2] << 8) | b[o + 3], 70);
}

TEST(LcmTypes, Pose) {
  r2d::pose_t p;
  p.utime = 123;
  for (double& v : p.position) v = rnd();
  for (double& v : p.orientation) v = rnd();
  for (double& v : p.position_std) v = rnd();
  for (double& v : p.attitude_std) v = rnd();
  const auto d = round_trip(p);
  EXPECT_EQ(d.orientation[3], p.orientation[3]);
  EXPECT_EQ(d.attitude_std[1], p.attitude_std[1]);
}

TEST(LcmTypes, Chassis) {
  r2d::chassis_t c;
  c.utime = 99;
  c.bogie_left = rnd();
  c.bogie_right = rnd();
  c.rocker_diff = rnd();
  c.valid = 5;
  const auto d = round_trip(c);
  EXPECT_EQ(d.rocker_diff, c.rocker_diff);
  EXPECT_EQ(d.valid, 5);
}

TEST(LcmTypes, ElevationMap) {
  r2d::elevation_map_t m;
  m.utime = 5;
  m.origin_x = rnd();
  m.origin_y = rnd();
  m.resolution = 0.05;
  m.rows = 3;
  m.cols = 4;
  m.ncells = 12;
  for (int i = 0; i < 12; ++i) {
    m.height.push_back(i == 4 ? NAN : static_cast<float>(rnd()));
    m.height_std.push_back(static_cast<float>(rnd()));
    m.count.push_back(rndi<int16_t>(0, 1000));
  }
  // Without colour (every field set: the generated type initialises none).
  m.ncolor = 0;
  const auto d = round_trip(m);
  EXPECT_TRUE(std::isnan(d.height[4]));
  EXPECT_EQ(d.count, m.count);
  // With colour, one byte per cell and field.
  m.ncolor = 12;
  for (std::vector<uint8_t>* v :
       {&m.chroma_r, &m.chroma_g, &m.intensity, &m.intensity_norm, &m.texture}) {
    for (int i = 0; i < 12; ++i) v->push_back(rndi<uint8_t>(0, 255));
  }
  for (int i = 0; i < 12; ++i) m.color_count.push_back(rndi<int16_t>(0, 1024));
  const auto c = round_trip(m);
  EXPECT_EQ(c.chroma_g, m.chroma_g);
  EXPECT_EQ(c.texture, m.texture);
  EXPECT_EQ(c.color_count, m.color_count);
}

TEST(LcmTypes, ColorFrame) {
  r2d::color_frame_t f;
  f.utime = 9;
  f.width = 4;
  f.height = 2;
  f.fx = f.fy = 3.5;
  f.cx = 1.5;
  f.cy = 0.5;
  f.encoding = r2d::color_frame_t::ENCODING_RAW_RGB8;
  for (int i = 0; i < 24; ++i) f.data.push_back(rndi<uint8_t>(0, 255));
  f.nbytes = 24;
  const auto d = round_trip(f);
  EXPECT_EQ(d.data, f.data);
  EXPECT_EQ(d.cy, f.cy);
}

TEST(LcmTypes, TraversabilityMap) {
  r2d::traversability_map_t t;
  t.utime = 8;
  t.origin_x = rnd();
  t.origin_y = rnd();
  t.resolution = 0.05;
  t.rows = 2;
  t.cols = 3;
  t.nheadings = 4;
  t.source = r2d::traversability_map_t::SOURCE_R2D;
  t.angle_scale = 1e-4f;
  t.std_scale = 1e-4f;
  t.model_id = "model-abc";
  t.color = r2d::traversability_map_t::COLOR_USED;
  t.color_share = 0.625f;
  t.bound_confidence = 0.99f;
  t.bounds = r2d::traversability_map_t::BOUNDS_ANGLES;
  t.nvalues = 24;
  for (auto* v : {&t.roll, &t.pitch, &t.bogie_left, &t.bogie_right, &t.roll_std, &t.pitch_std,
                  &t.bogie_left_std, &t.bogie_right_std, &t.roll_bound, &t.pitch_bound,
                  &t.bogie_left_bound, &t.bogie_right_bound}) {
    for (int i = 0; i < 24; ++i) v->push_back(rndi<int16_t>(-32768, 32767));
  }
  for (int i = 0; i < 24; ++i) t.p_deform.push_back(rndi<uint8_t>(0, 255));
  for (int i = 0; i < 24; ++i) {
    t.tip_margin_lower.push_back(rndi<int16_t>(-32768, 32767));
    t.verdict.push_back(static_cast<int8_t>(i % 3));
    t.binding.push_back(static_cast<int8_t>(i % 7 - 1));
    t.slack.push_back(rndi<int16_t>(-32768, 32767));
  }
  for (int i = 0; i < 6; ++i) t.limits[i] = 0.1f * static_cast<float>(i + 1);
  const auto d = round_trip(t);
  EXPECT_EQ(d.model_id, "model-abc");
  EXPECT_EQ(d.color, r2d::traversability_map_t::COLOR_USED);
  EXPECT_EQ(d.color_share, 0.625f);
  EXPECT_EQ(d.bogie_right_std, t.bogie_right_std);
  EXPECT_EQ(d.p_deform, t.p_deform);
  EXPECT_EQ(d.bound_confidence, 0.99f);
  EXPECT_EQ(d.bounds, r2d::traversability_map_t::BOUNDS_ANGLES);
  EXPECT_EQ(d.pitch_bound, t.pitch_bound);
  EXPECT_EQ(d.bogie_right_bound, t.bogie_right_bound);
  EXPECT_EQ(d.tip_margin_lower, t.tip_margin_lower);
  EXPECT_EQ(d.verdict, t.verdict);
  EXPECT_EQ(d.binding, t.binding);
  EXPECT_EQ(d.slack, t.slack);
  EXPECT_EQ(d.limits[5], 0.6f);
}

TEST(LcmTypes, PoseQueryAndReply) {
  r2d::pose_query_t q;
  q.utime = 1;
  q.request_id = 77;
  q.nposes = 3;
  for (int i = 0; i < 3; ++i) q.poses.push_back(qpose());
  const auto dq = round_trip(q);
  EXPECT_EQ(dq.poses[2].heading, q.poses[2].heading);

  r2d::pose_reply_t r;
  r.utime = 2;
  r.request_id = 77;
  r.status = r2d::pose_reply_t::STATUS_OK;
  r.reason = "";
  r.model_id = "m1";
  r.color = r2d::pose_reply_t::COLOR_MAPPED;
  r.bound_confidence = 0.95f;
  r.bounds = r2d::pose_reply_t::BOUNDS_CALIBRATED;
  r.nposes = 3;
  for (int i = 0; i < 3; ++i) {
    r.poses.push_back(qpose());
    r.rigid.push_back(estimate());
    r.deform.push_back(estimate());
    r.p_deform.push_back(static_cast<float>(i) / 3.f);
    r.pose_status.push_back(static_cast<int8_t>(i));
    r.pose_color.push_back(static_cast<int8_t>(i % 2));
    r.tip_margin.push_back(0.5f - 0.1f * static_cast<float>(i));
    r.tip_margin_std.push_back(0.01f * static_cast<float>(i));
    r.bound.push_back({0.01f, 0.02f, 0.03f * static_cast<float>(i), 0.04f});
    r.tip_margin_lower.push_back(0.4f - 0.1f * static_cast<float>(i));
    r.rocker.push_back(0.02f * static_cast<float>(i));
    r.clearance.push_back(0.1f + 0.01f * static_cast<float>(i));
    r.verdict.push_back(static_cast<int8_t>(i));
    r.binding.push_back(static_cast<int8_t>(i + 2));
    r.slack.push_back(0.5f - 0.4f * static_cast<float>(i));
  }
  const auto dr = round_trip(r);
  EXPECT_EQ(dr.deform[1].pitch_std, r.deform[1].pitch_std);
  EXPECT_EQ(dr.pose_status, r.pose_status);
  EXPECT_EQ(dr.color, r2d::pose_reply_t::COLOR_MAPPED);
  EXPECT_EQ(dr.pose_color, r.pose_color);
  EXPECT_EQ(dr.tip_margin, r.tip_margin);
  EXPECT_EQ(dr.tip_margin_std, r.tip_margin_std);
  EXPECT_EQ(dr.bound, r.bound);
  EXPECT_EQ(dr.tip_margin_lower, r.tip_margin_lower);
  EXPECT_EQ(dr.rocker, r.rocker);
  EXPECT_EQ(dr.clearance, r.clearance);
  EXPECT_EQ(dr.verdict, r.verdict);
  EXPECT_EQ(dr.binding, r.binding);
  EXPECT_EQ(dr.slack, r.slack);
  EXPECT_EQ(dr.bound_confidence, 0.95f);
  EXPECT_EQ(dr.bounds, r2d::pose_reply_t::BOUNDS_CALIBRATED);
}

TEST(LcmTypes, Status) {
  r2d::status_t s;
  s.utime = 10;
  s.start_utime = 1;
  s.mode = r2d::status_t::MODE_REPLAY;
  s.model_id = "";
  s.nchannels = 2;
  for (int c = 0; c < 2; ++c) {
    r2d::channel_stats_t cs;
    cs.channel = c ? "B" : "A";
    cs.received = rndi<int64_t>(0, 1 << 30);
    cs.accepted = rndi<int64_t>(0, 1 << 30);
    for (int64_t& v : cs.rejected) v = rndi<int64_t>(0, 1000);
    cs.last_utime = 4;
    cs.missed = 2;
    cs.reanchored = c;
    s.channels.push_back(cs);
  }
  s.queue_dropped = 3;
  s.nstages = 2;
  s.stage_name = {"ingest", "map"};
  s.stage_last_ms = {0.5f, 1.5f};
  s.stage_max_ms = {0.7f, 2.5f};
  s.stage_runs = {10, 20};
  s.stage_interval_runs = {1, 0};
  s.stage_worst_ms = {1.5f, 3.0f};
  s.heap_bytes = 1 << 20;
  s.shutting_down = 1;
  const auto d = round_trip(s);
  EXPECT_EQ(d.channels[1].channel, "B");
  EXPECT_EQ(d.channels[1].rejected[7], s.channels[1].rejected[7]);
  EXPECT_EQ(d.channels[1].reanchored, 1);
  EXPECT_EQ(d.stage_name[1], "map");
  EXPECT_EQ(d.stage_interval_runs, s.stage_interval_runs);
  EXPECT_EQ(d.stage_worst_ms, s.stage_worst_ms);
}

TEST(LcmTypes, SimTruth) {
  r2d::sim_truth_t t;
  t.utime = 3;
  for (double& v : t.position) v = rnd();
  for (double& v : t.orientation) v = rnd();
  t.heading = rnd();
  t.roll = rnd();
  t.pitch = rnd();
  t.bogie_left = rnd();
  t.bogie_right = rnd();
  t.rocker_diff = rnd();
  t.rigid_roll = rnd();
  t.rigid_pitch = rnd();
  t.rigid_bogie_left = rnd();
  t.rigid_bogie_right = rnd();
  for (r2d::wheel_truth_t& w : t.wheels) {
    for (double& v : w.contact) v = rnd();
    w.sinkage = rnd();
    w.load = rnd();
    w.material = r2d::wheel_truth_t::MATERIAL_UNSTABLE_ROCK;
    w.in_contact = 1;
  }
  const auto d = round_trip(t);
  EXPECT_EQ(d.wheels[5].sinkage, t.wheels[5].sinkage);
  EXPECT_EQ(d.rigid_bogie_right, t.rigid_bogie_right);
}

TEST(LcmTypes, StandaloneStructs) {
  round_trip(estimate());
  round_trip(qpose());
  r2d::wheel_truth_t w{};
  w.load = 12.5;
  EXPECT_EQ(round_trip(w).load, 12.5);
}
