// The onboard process in-process: exact counts by reason for the scenario,
// survival of fuzzed payloads, and no heap allocation once warmed up.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <r2d/color_frame_t.hpp>
#include <r2d/pose_t.hpp>
#include <r2d/status_t.hpp>
#include <r2d/traversability_map_t.hpp>
#include <random>

#include "core/config.hpp"
#include "io/depth_frame_codec.hpp"
#include "io/onboard_process.hpp"
#include "io/status_report.hpp"
#include "support/alloc_counter.hpp"
#include "support/default_config.hpp"
#include "support/scenario.hpp"
#include "support/subprocess.hpp"

namespace {

constexpr auto& cfg = r2d::test::default_config;

std::FILE* devnull() {
  static std::FILE* f = std::fopen("/dev/null", "w");
  return f;
}

void expect_counts(const r2d::OnboardProcess& p,
                   const std::array<r2d::test::ExpectedCounts, r2d::test::kScenarioChannels>& e) {
  for (int c = 0; c < r2d::kNumInputChannels; ++c) {
    if (c == r2d::kQueryChannel) continue;
    const r2d::ChannelCounters& k = p.counters(static_cast<r2d::InputChannel>(c));
    EXPECT_EQ(k.received, e[c].received) << "channel " << c;
    EXPECT_EQ(k.accepted, e[c].accepted) << "channel " << c;
    for (int r = 0; r < r2d::kNumReasons; ++r) {
      EXPECT_EQ(k.rejected[r], e[c].rejected[r])
          << "channel " << c << " reason " << r2d::reason_name(static_cast<r2d::Reason>(r));
    }
  }
}

// An encoded pose_t: level, at (x, y, 0.22), heading +x.
std::vector<uint8_t> pose_message(int64_t t, double x = 0, double y = 0) {
  r2d::pose_t m{};
  m.utime = t;
  m.orientation[0] = 1;
  m.position[0] = x;
  m.position[1] = y;
  m.position[2] = 0.22;
  std::vector<uint8_t> b(static_cast<size_t>(m.getEncodedSize()));
  m.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}

// An encoded raw depth frame seeing 2 m everywhere.
std::vector<uint8_t> depth_message(int64_t t) {
  r2d::depth_frame_t f{};
  const auto& c = cfg().camera;
  std::vector<uint16_t> px(static_cast<size_t>(c.width) * c.height, 2000);
  r2d::encode_depth_frame(c, t, px, false, &f);
  std::vector<uint8_t> b(static_cast<size_t>(f.getEncodedSize()));
  f.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}

}  // namespace

TEST(OnboardProcess, ScenarioCountsEachVerdictExactly) {
  const auto msgs = r2d::test::make_scenario(cfg());
  r2d::OnboardProcess p(cfg(), r2d::status_t::MODE_REPLAY, devnull());
  p.start(msgs.front().log_utime);
  for (const auto& m : msgs) {
    const bool ours = p.handle(m.channel.c_str(), m.bytes.data(), m.bytes.size());
    EXPECT_EQ(ours, m.channel != cfg().channels.truth) << m.what;
  }
  expect_counts(p, r2d::test::expected_counts(cfg(), msgs));
}

TEST(OnboardProcess, EachMessageGetsItsOwnVerdict) {
  // Fed one at a time to a fresh process after the same history, each
  // message is judged as declared (catches two errors cancelling out).
  const auto msgs = r2d::test::make_scenario(cfg());
  r2d::OnboardProcess p(cfg(), r2d::status_t::MODE_REPLAY, devnull());
  for (const auto& m : msgs) {
    if (m.channel == cfg().channels.truth) continue;
    const int ch = m.channel == cfg().channels.depth   ? r2d::kDepthChannel
                   : m.channel == cfg().channels.pose  ? r2d::kPoseChannel
                   : m.channel == cfg().channels.color ? r2d::kColorChannel
                                                       : r2d::kChassisChannel;
    const auto& k = p.counters(static_cast<r2d::InputChannel>(ch));
    const int64_t acc = k.accepted;
    const auto rej = k.rejected;
    p.handle(m.channel.c_str(), m.bytes.data(), m.bytes.size());
    if (m.expected == r2d::Reason::kAccepted) {
      EXPECT_EQ(k.accepted, acc + 1) << m.what;
    } else {
      EXPECT_EQ(k.rejected[static_cast<int>(m.expected)], rej[static_cast<int>(m.expected)] + 1)
          << m.what;
    }
  }
}

TEST(OnboardProcess, StatusReportCarriesTheCounters) {
  const auto msgs = r2d::test::make_scenario(cfg());
  r2d::OnboardProcess p(cfg(), r2d::status_t::MODE_LIVE, devnull());
  p.start(1000);
  EXPECT_TRUE(p.status_due(1000));
  for (const auto& m : msgs) p.handle(m.channel.c_str(), m.bytes.data(), m.bytes.size());
  const r2d::EncodedMessage e = p.encode_status(2000, true);
  r2d::status_t s;
  ASSERT_EQ(s.decode(e.data, 0, static_cast<int>(e.size)), static_cast<int>(e.size));
  EXPECT_FALSE(p.status_due(2000));
  EXPECT_TRUE(p.status_due(1000 + 1'000'000));
  EXPECT_EQ(s.shutting_down, 1);
  EXPECT_EQ(s.utime, 2000);
  EXPECT_EQ(s.start_utime, 1000);
  ASSERT_EQ(s.nchannels, 5);  // depth, pose, chassis, query, color
  EXPECT_EQ(s.channels[r2d::kColorChannel].channel, cfg().channels.color);
  EXPECT_GT(s.channels[r2d::kColorChannel].received, 10);
  const auto e3 = r2d::test::expected_counts(cfg(), msgs);
  for (int c : {r2d::kDepthChannel, r2d::kPoseChannel, r2d::kChassisChannel, r2d::kColorChannel}) {
    EXPECT_EQ(s.channels[c].received, e3[c].received);
    for (int r = 0; r < r2d::kNumReasons; ++r)
      EXPECT_EQ(s.channels[c].rejected[r], e3[c].rejected[r]);
  }
  EXPECT_EQ(s.channels[0].channel, cfg().channels.depth);
  EXPECT_EQ(s.stage_runs[0], static_cast<int64_t>(msgs.size() - 1));
  EXPECT_GT(s.heap_bytes, cfg().max_depth_bytes());
}

// What each stage figure is taken over: the interval's runs and worst
// since the last report, the run's since start; a report after an interval
// with no run says so (its interval max is 0, the run's worst stays), and
// the printed table names the span of every figure.
TEST(OnboardProcess, StageFiguresSayWhatTheyAreTakenOver) {
  const auto msgs = r2d::test::make_scenario(cfg());
  r2d::OnboardProcess p(cfg(), r2d::status_t::MODE_LIVE, devnull());
  p.start(1000);
  for (const auto& m : msgs) p.handle(m.channel.c_str(), m.bytes.data(), m.bytes.size());
  auto report = [&](int64_t t) {
    r2d::status_t s;
    const r2d::EncodedMessage e = p.encode_status(t, false);
    EXPECT_EQ(s.decode(e.data, 0, static_cast<int>(e.size)), static_cast<int>(e.size));
    return s;
  };
  const r2d::status_t a = report(2000);
  const int64_t n = static_cast<int64_t>(msgs.size() - 1);
  EXPECT_EQ(a.stage_runs[0], n);
  EXPECT_EQ(a.stage_interval_runs[0], n);
  EXPECT_GT(a.stage_max_ms[0], 0.f);
  EXPECT_EQ(a.stage_worst_ms[0], a.stage_max_ms[0]);
  EXPECT_GE(a.stage_max_ms[0], a.stage_last_ms[0]);
  const r2d::status_t b = report(3000);  // nothing ran between
  EXPECT_EQ(b.stage_runs[0], n);
  EXPECT_EQ(b.stage_interval_runs[0], 0);
  EXPECT_EQ(b.stage_max_ms[0], 0.f);
  EXPECT_EQ(b.stage_worst_ms[0], a.stage_worst_ms[0]);
  p.handle(msgs[0].channel.c_str(), msgs[0].bytes.data(), msgs[0].bytes.size());
  const r2d::status_t c = report(4000);
  EXPECT_EQ(c.stage_interval_runs[0], 1);
  EXPECT_EQ(c.stage_max_ms[0], c.stage_last_ms[0]);
  EXPECT_GE(c.stage_worst_ms[0], c.stage_max_ms[0]);
  char text[8192] = {};
  std::FILE* f = fmemopen(text, sizeof text - 1, "w");
  ASSERT_NE(f, nullptr);
  r2d::print_status_table(b, f);
  std::fclose(f);
  char want[160];
  std::snprintf(want, sizeof want,
                "stage ingest   runs %lld since start, none since the last report; last %.3f ms; "
                "max %.3f ms since start",
                static_cast<long long>(n), b.stage_last_ms[0], b.stage_worst_ms[0]);
  EXPECT_NE(std::string(text).find(want), std::string::npos) << text;
}

TEST(OnboardProcess, FuzzedPayloadsAreCountedNeverFatal) {
  const auto msgs = r2d::test::make_scenario(cfg());
  r2d::OnboardProcess p(cfg(), r2d::status_t::MODE_LIVE, nullptr);
  std::mt19937_64 rng(7);
  const char* chans[] = {cfg().channels.depth.c_str(), cfg().channels.pose.c_str(),
                         cfg().channels.chassis.c_str(), cfg().channels.color.c_str()};
  int64_t sent = 0;
  std::vector<uint8_t> b;
  for (int i = 0; i < 60000; ++i) {
    const auto& seed = msgs[rng() % msgs.size()].bytes;
    b = seed;
    switch (rng() % 4) {
      case 0:  // bit flips
        for (int k = 0; k < 1 + static_cast<int>(rng() % 8) && !b.empty(); ++k) {
          b[rng() % b.size()] ^= static_cast<uint8_t>(1u << (rng() % 8));
        }
        break;
      case 1:  // truncation
        b.resize(b.empty() ? 0 : rng() % b.size());
        break;
      case 2:  // random bytes of random length
        b.resize(rng() % 600);
        for (uint8_t& x : b) x = static_cast<uint8_t>(rng());
        break;
      default:  // overwrite a 4-byte window (hits length fields)
        if (b.size() >= 4) {
          const size_t at = rng() % (b.size() - 3);
          for (int k = 0; k < 4; ++k) b[at + k] = static_cast<uint8_t>(rng());
        }
    }
    p.handle(chans[i % 4], b.data(), b.size());
    ++sent;
  }
  int64_t received = 0;
  for (int c : {r2d::kDepthChannel, r2d::kPoseChannel, r2d::kChassisChannel, r2d::kColorChannel}) {
    const auto& k = p.counters(static_cast<r2d::InputChannel>(c));
    EXPECT_EQ(k.accepted + k.total_rejected(), k.received);
    received += k.received;
  }
  EXPECT_EQ(received, sent);
}

TEST(OnboardProcess, NoHeapAllocationAfterWarmUp) {
  const auto msgs = r2d::test::make_scenario(cfg());
  r2d::OnboardProcess p(cfg(), r2d::status_t::MODE_LIVE, devnull());
  p.start(1);
  // Warm-up: one pass through every kind of message, logging and a report.
  for (const auto& m : msgs) p.handle(m.channel.c_str(), m.bytes.data(), m.bytes.size());
  p.encode_status(2, false);
  // A full-size camera frame is the largest message; it must fit the
  // buffers sized at start-up too.
  std::string dir = r2d::test::make_temp_dir("alloc");
  std::vector<std::vector<uint8_t>> big;
  {
    r2d::depth_frame_t f{};
    f.width = cfg().onboard.max_depth_width;
    f.height = cfg().onboard.max_depth_height;
    f.fx = f.fy = 500;
    f.cx = f.width / 2.0;
    f.cy = f.height / 2.0;
    f.metres_per_unit = 0.001;
    f.nbytes = 2 * f.width * f.height;
    f.data.assign(static_cast<size_t>(f.nbytes), 1);
    for (int i = 0; i < 3; ++i) {
      f.utime = msgs.back().log_utime + i;
      big.emplace_back(static_cast<size_t>(f.getEncodedSize()));
      f.encode(big.back().data(), 0, static_cast<int>(big.back().size()));
    }
  }
  // ... and a full-size colour frame, larger still (3 bytes a pixel).
  std::vector<std::vector<uint8_t>> big_color;
  {
    r2d::color_frame_t f{};
    f.width = cfg().onboard.max_depth_width;
    f.height = cfg().onboard.max_depth_height;
    f.fx = f.fy = 500;
    f.cx = f.width / 2.0;
    f.cy = f.height / 2.0;
    f.nbytes = 3 * f.width * f.height;
    f.data.assign(static_cast<size_t>(f.nbytes), 90);
    // One beside each big depth frame (fused or not), one ahead of them all.
    for (int i = 0; i < 4; ++i) {
      f.utime = msgs.back().log_utime + (i < 3 ? i : 10);
      big_color.emplace_back(static_cast<size_t>(f.getEncodedSize()));
      f.encode(big_color.back().data(), 0, static_cast<int>(big_color.back().size()));
    }
  }
  r2d::test::arm_alloc_counter();
  for (int round = 0; round < 50; ++round) {
    for (const auto& m : msgs) p.handle(m.channel.c_str(), m.bytes.data(), m.bytes.size());
    p.encode_status(3 + round, false);
  }
  for (size_t i = 0; i < big.size(); ++i) {
    p.handle(cfg().channels.depth.c_str(), big[i].data(), big[i].size());
    p.handle(cfg().channels.color.c_str(), big_color[i].data(), big_color[i].size());
  }
  p.handle(cfg().channels.color.c_str(), big_color.back().data(), big_color.back().size());
  const int64_t allocations = r2d::test::disarm_alloc_counter();
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(p.counters(r2d::kColorChannel).last_utime, msgs.back().log_utime + 10);
  EXPECT_EQ(p.counters(r2d::kDepthChannel).last_utime, msgs.back().log_utime + 2);
}

TEST(ChannelCounters, GapsEstimateLostMessages) {
  r2d::ChannelCounters c;
  c.nominal_period_us = 33'333;
  const int64_t max_gap = 5'000'000;
  // Frames 0..11 at 30 Hz with +-20 % jitter; 3, 4 and 8 never arrive.
  const double jitter[] = {0, 0.2, -0.2, 0, 0, 0.1, -0.1, 0.2, 0, -0.2, 0.15, 0};
  for (int i = 0; i < 12; ++i) {
    if (i == 3 || i == 4 || i == 8) continue;
    c.accepted_at(1'000'000 + static_cast<int64_t>((i + jitter[i]) * 33'333), max_gap);
  }
  EXPECT_EQ(c.missed, 3);
  // A pause longer than max_gap is not counted as loss; extreme values do
  // not overflow.
  c.accepted_at(c.last_utime + 2 * max_gap, max_gap);
  EXPECT_EQ(c.missed, 3);
  c.accepted_at(INT64_MAX, INT64_MAX);
  EXPECT_GT(c.missed, 3);
}

TEST(OnboardProcess, LostPosesShowAsMissed) {
  r2d::OnboardProcess p(cfg(), r2d::status_t::MODE_LIVE, nullptr);
  r2d::pose_t m{};
  m.orientation[0] = 1;
  std::vector<uint8_t> b(static_cast<size_t>(m.getEncodedSize()));
  int sent = 0;
  for (int i = 0; i < 100; ++i) {
    if (i % 20 == 7) continue;         // 5 poses lost on the way
    m.utime = 5'000'000 + i * 20'000;  // 50 Hz, as configured
    m.encode(b.data(), 0, static_cast<int>(b.size()));
    p.handle(cfg().channels.pose.c_str(), b.data(), b.size());
    ++sent;
  }
  EXPECT_EQ(p.counters(r2d::kPoseChannel).accepted, sent);
  EXPECT_EQ(p.counters(r2d::kPoseChannel).missed, 5);
  r2d::status_t s;
  const auto e = p.encode_status(1, false);
  ASSERT_GT(s.decode(e.data, 0, static_cast<int>(e.size)), 0);
  EXPECT_EQ(s.channels[r2d::kPoseChannel].missed, 5);
}

TEST(OnboardProcess, FrameWaitsForThePoseAfterIt) {
  // Live order: a frame can arrive before the pose that brackets it. It is
  // held, fused when that pose comes, and a newer frame replaces a held one.
  r2d::OnboardProcess p(cfg(), r2d::status_t::MODE_LIVE, nullptr);
  auto send_pose = [&](int64_t t) {
    const std::vector<uint8_t> b = pose_message(t);
    p.handle(cfg().channels.pose.c_str(), b.data(), b.size());
  };
  auto send_frame = [&](int64_t t) {
    const std::vector<uint8_t> b = depth_message(t);
    p.handle(cfg().channels.depth.c_str(), b.data(), b.size());
  };
  send_pose(1'000'000);
  send_frame(1'010'000);  // its later pose has not arrived
  EXPECT_EQ(p.frames_fused(), 0);
  send_pose(1'020'000);
  EXPECT_EQ(p.frames_fused(), 1);
  // Beyond the fusion rate's period from the first.
  send_pose(1'120'000);
  send_frame(1'130'000);
  send_frame(1'140'000);  // replaces the one before
  send_pose(1'150'000);
  EXPECT_EQ(p.frames_fused(), 2);
  EXPECT_EQ(p.frames_superseded(), 1);
  EXPECT_EQ(p.frames_rate_skipped(), 0);
  // Bracketed by poses 2 s apart (beyond map.pose_max_gap): refused, counted.
  send_pose(4'050'000);
  send_frame(3'000'000);
  EXPECT_EQ(p.frames_no_pose(), 1);
  EXPECT_EQ(p.frames_fused(), 2);
  send_frame(500'000);  // older than the channel's last frame: refused
  EXPECT_EQ(p.counters(r2d::kDepthChannel).rejected[static_cast<int>(r2d::Reason::kTimeBackwards)],
            1);
  EXPECT_GT(p.mapper().grid().cells_known(), 100u);
  EXPECT_TRUE(p.map_due(2'000'000) || cfg().map.publish_rate == 0);
}

// map.max_fusion_rate: a 30 Hz camera fused at 10 Hz gives every third
// frame, even with the frames jittering by a few ms; the others are
// accepted, counted as skipped and leave the map as it was; 0 fuses every
// frame, and a camera slower than the cap loses none.
TEST(OnboardProcess, FramesBeyondTheFusionRateAreSkippedAndCounted) {
  auto run = [](double cap, double camera_hz, int frames, int64_t jitter_us) {
    r2d::Config c = cfg();
    c.map.max_fusion_rate = cap;
    c.camera.rate = camera_hz;
    auto p = std::make_unique<r2d::OnboardProcess>(c, r2d::status_t::MODE_REPLAY, devnull());
    const int64_t period = std::llround(1e6 / camera_hz);
    std::vector<size_t> known_after;
    for (int i = 0; i < frames; ++i) {
      const int64_t t = 1'000'000 + i * period + ((i % 2) ? jitter_us : -jitter_us);
      const std::vector<uint8_t> pose = pose_message(t - 1000), after = pose_message(t + 1000);
      const std::vector<uint8_t> frame = depth_message(t);
      p->handle(c.channels.pose.c_str(), pose.data(), pose.size());
      p->handle(c.channels.pose.c_str(), after.data(), after.size());
      p->handle(c.channels.depth.c_str(), frame.data(), frame.size());
    }
    return p;
  };
  const auto capped = run(10.0, 30.0, 30, 3000);
  EXPECT_EQ(capped->frames_fused(), 10);
  EXPECT_EQ(capped->frames_rate_skipped(), 20);
  EXPECT_EQ(capped->counters(r2d::kDepthChannel).accepted, 30);
  EXPECT_EQ(capped->frames_fused() + capped->frames_rate_skipped() + capped->frames_no_pose() +
                capped->frames_bad_image(),
            30);
  r2d::status_t s;
  const auto e = capped->encode_status(3'000'000, false);
  ASSERT_GT(s.decode(e.data, 0, static_cast<int>(e.size)), 0);
  EXPECT_EQ(s.frames_rate_skipped, 20);
  EXPECT_EQ(s.frames_fused, 10);
  const auto every = run(0.0, 30.0, 30, 3000);
  EXPECT_EQ(every->frames_fused(), 30);
  EXPECT_EQ(every->frames_rate_skipped(), 0);
  const auto slow = run(10.0, 6.0, 12, 3000);
  EXPECT_EQ(slow->frames_fused(), 12);
  EXPECT_EQ(slow->frames_rate_skipped(), 0);
  // A skipped frame changes nothing in the map: the capped map is the map
  // of the fused frames alone (every third), fed without the others.
  r2d::Config c = cfg();
  c.map.max_fusion_rate = 0;
  r2d::OnboardProcess thirds(c, r2d::status_t::MODE_REPLAY, devnull());
  for (int i = 0; i < 30; i += 3) {
    const int64_t t = 1'000'000 + i * std::llround(1e6 / 30.0) + ((i % 2) ? 3000 : -3000);
    const std::vector<uint8_t> pose = pose_message(t - 1000), after = pose_message(t + 1000);
    const std::vector<uint8_t> frame = depth_message(t);
    thirds.handle(c.channels.pose.c_str(), pose.data(), pose.size());
    thirds.handle(c.channels.pose.c_str(), after.data(), after.size());
    thirds.handle(c.channels.depth.c_str(), frame.data(), frame.size());
  }
  ASSERT_EQ(thirds.frames_fused(), 10);
  const r2d::ElevationGrid &a = capped->mapper().grid(), &b = thirds.mapper().grid();
  ASSERT_EQ(a.cells_known(), b.cells_known());
  size_t same = 0, known = 0;
  for (size_t i = 0; i < static_cast<size_t>(a.size()) * a.size(); ++i) {
    if (!a.known(i)) continue;
    ++known;
    same += b.known(i) && a.height(i) == b.height(i) && a.variance(i) == b.variance(i) &&
            a.count(i) == b.count(i);
  }
  EXPECT_GT(known, 100u);
  EXPECT_EQ(same, known);
}

// A rejected pose changes nothing: the traversability map made after a
// non-finite pose message is byte for byte the map made without it (it
// used to be decoded over the last accepted pose, and the next refresh
// placed the region at the NaN's cast to a grid cell).
TEST(OnboardProcess, RejectedPoseLeavesTheRegionWhereTheLastAcceptedPosePutIt) {
  const std::vector<uint8_t> frame = depth_message(1'010'000);
  const std::vector<uint8_t> bad =
      pose_message(1'030'000, std::nan(""), std::numeric_limits<double>::infinity());

  auto map_after = [&](bool with_bad_pose) {
    r2d::OnboardProcess p(cfg(), r2d::status_t::MODE_REPLAY, devnull());
    p.start(1'000'000);
    auto send = [&](const std::string& ch, const std::vector<uint8_t>& b, int64_t now) {
      p.handle(ch.c_str(), b.data(), b.size(), now);
    };
    send(cfg().channels.pose, pose_message(1'000'000, 0.0), 1'000'000);
    send(cfg().channels.depth, frame, 1'010'000);
    send(cfg().channels.pose, pose_message(1'020'000, 0.02), 1'020'000);
    if (with_bad_pose) send(cfg().channels.pose, bad, 1'030'000);
    EXPECT_EQ(p.frames_fused(), 1);
    EXPECT_EQ(p.counters(r2d::kPoseChannel).rejected[static_cast<int>(r2d::Reason::kNonFinite)],
              with_bad_pose ? 1 : 0);
    const r2d::EncodedMessage e = p.encode_traversability(1'040'000);
    return std::vector<uint8_t>(e.data, e.data + e.size);
  };
  const std::vector<uint8_t> clean = map_after(false), after_bad = map_after(true);
  ASSERT_GT(clean.size(), 0u);
  r2d::traversability_map_t m;
  ASSERT_GT(m.decode(after_bad.data(), 0, static_cast<int>(after_bad.size())), 0);
  // The region lies ahead of the last accepted pose (x = 0.02, heading +x).
  const double half = 0.5 * cfg().traversability.region_cells * cfg().map.resolution;
  EXPECT_NEAR(m.origin_x, 0.02 + cfg().traversability.ahead - half, 0.2);
  EXPECT_NEAR(m.origin_y, -half, 0.2);
  EXPECT_EQ(after_bad, clean);
}

// Declared sizes whose product overflows 32 bits - a 65 535 x 65 535 frame
// of 2-byte pixels, 46 341 x 46 341 whose byte count wraps to 9 266, an
// int32-max width - or whose byte count is absurd (2^31 - 1 with a short
// payload, a negative count) are refused from the header, before anything is
// allocated or copied, each counted as a rejection.
TEST(OnboardProcess, DeclaredSizesWhoseProductOverflowsAreRefusedBeforeAnyAllocation) {
  const auto msgs = r2d::test::make_scenario(cfg());
  r2d::OnboardProcess p(cfg(), r2d::status_t::MODE_LIVE, devnull());
  p.start(1);
  for (const auto& m : msgs) p.handle(m.channel.c_str(), m.bytes.data(), m.bytes.size());
  auto frame = [&](int32_t w, int32_t h, int32_t nbytes, size_t data) {
    r2d::depth_frame_t f{};
    f.utime = msgs.back().log_utime + 1;
    f.width = w;
    f.height = h;
    f.fx = f.fy = 500;
    f.cx = 0.5 * w;
    f.cy = 0.5 * h;
    f.metres_per_unit = 0.001;
    f.nbytes = static_cast<int32_t>(data);
    f.data.assign(data, 7);
    std::vector<uint8_t> b(static_cast<size_t>(f.getEncodedSize()));
    f.encode(b.data(), 0, static_cast<int>(b.size()));
    // The declared count, whatever the data that follows.
    for (int i = 0; i < 4; ++i)
      b[r2d::kDepthNbytesOffset + i] =
          static_cast<uint8_t>(static_cast<uint32_t>(nbytes) >> (24 - 8 * i));
    return b;
  };
  const uint32_t wrapped = 2u * 46341u * 46341u;  // 4 294 976 562 mod 2^32
  ASSERT_EQ(wrapped, 9266u);
  const std::vector<std::vector<uint8_t>> bad = {
      frame(65535, 65535, 2, 2),
      frame(46341, 46341, static_cast<int32_t>(wrapped), wrapped),
      frame(INT32_MAX, 2, 8, 8),
      frame(640, 480, INT32_MAX, 16),
      frame(65535, 65535, static_cast<int32_t>(2u * 65535u * 65535u), 16),  // negative
  };
  const r2d::ChannelCounters before = p.counters(r2d::kDepthChannel);
  r2d::test::arm_alloc_counter();
  for (const auto& b : bad) p.handle(cfg().channels.depth.c_str(), b.data(), b.size());
  EXPECT_EQ(r2d::test::disarm_alloc_counter(), 0);
  const r2d::ChannelCounters& after = p.counters(r2d::kDepthChannel);
  EXPECT_EQ(after.received - before.received, 5);
  EXPECT_EQ(after.accepted, before.accepted);
  EXPECT_EQ(after.total_rejected() - before.total_rejected(), 5);
}
