// The elevation mapper against scenes with a known answer, rendered by the
// simulator's independent ray caster; the circular grid across many
// wrap-arounds; pose bracketing; bad depth; the PNG decoder against
// OpenCV's encoder; and no allocation per frame.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "core/camera_model.hpp"
#include "core/config.hpp"
#include "core/mapping/depth_image.hpp"
#include "core/mapping/elevation_grid.hpp"
#include "core/mapping/elevation_mapper.hpp"
#include "core/rocker_bogie.hpp"
#include "io/depth_frame_codec.hpp"
#include "sim/depth_renderer.hpp"
#include "sim/terrain.hpp"
#include "support/alloc_counter.hpp"
#include "support/default_config.hpp"

using r2d::ElevationGrid;
using r2d::ElevationMapper;
using r2d::FrameResult;

namespace {

constexpr auto& cfg = r2d::test::default_config;

r2d::PoseSample pose_at(int64_t utime, double x, double y, double z, double yaw, double std_pos = 0,
                        double std_att = 0) {
  const Eigen::Quaterniond q(r2d::body_to_world(r2d::Attitude{0, 0, yaw}));
  return r2d::PoseSample{utime,
                         {x, y, z},
                         {q.w(), q.x(), q.y(), q.z()},
                         {std_pos, std_pos, std_pos},
                         {std_att, std_att, std_att}};
}

// A world from a height function at 1 cm, and a renderer for it.
struct Scene {
  std::unique_ptr<r2d::sim::Terrain> terrain;
  std::unique_ptr<r2d::sim::DepthRenderer> renderer;
  Scene(const std::function<double(double, double)>& f, bool noise) {
    r2d::sim::GridSpec s;
    s.resolution = 0.01;
    s.nx = s.ny = 1201;
    s.origin_x = s.origin_y = -6.0;
    terrain = std::make_unique<r2d::sim::Terrain>(s);
    for (int j = 0; j < s.ny; ++j) {
      for (int i = 0; i < s.nx; ++i)
        terrain->ground().at(i, j) = static_cast<float>(f(s.x_of(i), s.y_of(j)));
    }
    terrain->rebuild_surface();
    r2d::sim::SensorSpec sen;
    if (!noise) {
      sen.depth_noise_k = 0;
      sen.disparity_step = 0;
      sen.dropout = 0;
    }
    renderer = std::make_unique<r2d::sim::DepthRenderer>(cfg().camera, sen, 2);
    renderer->update_surface(terrain->surface());
  }
  // Only image columns [u0, u1) keep their returns (a narrow view), when given.
  r2d::depth_frame_t frame(int64_t utime, double x, double y, double z, double yaw, uint64_t seed,
                           bool png, int u0 = -1, int u1 = -1) const {
    Eigen::Isometry3d body = Eigen::Isometry3d::Identity();
    body.linear() = r2d::body_to_world(r2d::Attitude{0, 0, yaw});
    body.translation() = Eigen::Vector3d(x, y, z);
    std::vector<uint16_t> px;
    renderer->render(body * r2d::optical_to_body(cfg().camera), seed, &px);
    if (u0 >= 0) {
      const int w = cfg().camera.width;
      for (size_t i = 0; i < px.size(); ++i) {
        const int u = static_cast<int>(i % static_cast<size_t>(w));
        if (u < u0 || u >= u1) px[i] = 0;
      }
    }
    r2d::depth_frame_t f;
    r2d::encode_depth_frame(cfg().camera, utime, px, png, &f);
    return f;
  }
};

r2d::DepthFrameView view(const r2d::depth_frame_t& f) {
  return r2d::DepthFrameView{f.utime,    f.width,       f.height,     f.fx,
                             f.fy,       f.cx,          f.cy,         f.metres_per_unit,
                             f.encoding, f.data.data(), f.data.size()};
}

// RMS of (map - truth) over known cells whose centre lies within [r0, r1]
// of (x, y) and inside the camera's horizontal view (looking along +x),
// with the coverage of those cells.
struct Score {
  double rms = 0, coverage = 0;
  int cells = 0;
};
Score score(const ElevationGrid& g, const std::function<double(double, double)>& truth, double x,
            double y, double r0, double r1) {
  double s2 = 0;
  int known = 0, all = 0;
  for (int64_t gy = g.origin_gy(); gy < g.origin_gy() + g.size(); ++gy) {
    for (int64_t gx = g.origin_gx(); gx < g.origin_gx() + g.size(); ++gx) {
      const double cx = (static_cast<double>(gx) + 0.5) * g.resolution();
      const double cy = (static_cast<double>(gy) + 0.5) * g.resolution();
      const double r = std::hypot(cx - x, cy - y);
      const double half_fov = std::atan(0.5 * cfg().camera.width / cfg().camera.fx) - 0.1;
      if (r < r0 || r > r1 || std::fabs(std::atan2(cy - y, cx - x)) > half_fov) continue;
      ++all;
      const size_t i = g.index(gx, gy);
      if (!g.known(i)) continue;
      ++known;
      s2 += std::pow(g.height(i) - truth(cx, cy), 2);
    }
  }
  return Score{known ? std::sqrt(s2 / known) : 1e9, all ? static_cast<double>(known) / all : 0,
               known};
}

}  // namespace

TEST(Mapper, FlatPlaneReconstructsWithinTheNoise) {
  auto plane = [](double, double) { return 0.0; };
  const Scene scene(plane, true);
  ElevationMapper m(cfg());
  const double z = cfg().rover.wheel_radius - cfg().rover.axle_z;
  for (int k = 0; k < 10; ++k) {
    const int64_t t = 1'000'000 + k * 100'000;
    m.add_pose(pose_at(t - 10'000, 0, 0, z, 0));
    m.add_pose(pose_at(t + 10'000, 0, 0, z, 0));
    r2d::FrameStats st;
    ASSERT_EQ(
        m.add_frame(view(scene.frame(t, 0, 0, z, 0, static_cast<uint64_t>(k), k % 2 == 0)), &st),
        FrameResult::kFused);
    EXPECT_GT(st.pixels, 200000);
  }
  // The camera's view reaches the ground about 1 m ahead of the body.
  const Score near = score(m.grid(), plane, 0, 0, 1.1, 2.0);
  const Score far = score(m.grid(), plane, 0, 0, 2.0, 3.0);
  EXPECT_LT(near.rms, 0.005);  // sensor noise at 1-2 m is a few mm, averaged
  EXPECT_LT(far.rms, 0.015);
  EXPECT_GT(near.coverage, 0.95);
  EXPECT_GT(far.coverage, 0.9);
}

TEST(Mapper, StepReconstructsBothLevels) {
  // 8 cm step up at x = 1.8 m across the whole view.
  auto step = [](double x, double) { return x >= 1.8 ? 0.08 : 0.0; };
  const Scene scene(step, true);
  ElevationMapper m(cfg());
  const double z = cfg().rover.wheel_radius - cfg().rover.axle_z;
  for (int k = 0; k < 10; ++k) {
    const int64_t t = 1'000'000 + k * 100'000;
    m.add_pose(pose_at(t, 0, 0, z, 0));
    ASSERT_EQ(m.add_frame(view(scene.frame(t, 0, 0, z, 0, static_cast<uint64_t>(k), false))),
              FrameResult::kFused);
  }
  const ElevationGrid& g = m.grid();
  int low = 0, high = 0;
  for (double x = 0.9; x < 3.0; x += 0.05) {
    for (double y = -0.5; y < 0.5; y += 0.05) {
      const float h = g.height_at(x, y);
      if (std::isnan(h)) continue;
      // Cells straddling the edge hold a mix; judge those one cell away.
      if (x < 1.75) {
        EXPECT_NEAR(h, 0.0, 0.02) << x;
        ++low;
      } else if (x > 1.85) {
        EXPECT_NEAR(h, 0.08, 0.02) << x;
        ++high;
      }
    }
  }
  EXPECT_GT(low, 100);
  EXPECT_GT(high, 100);
}

TEST(ElevationGridTest, WrapAroundKeepsEveryCellConsistent) {
  // Drive the window ten map sizes along x (and some along y); every cell
  // written holds the value its global index implies, every cell entering
  // the window starts unknown.
  ElevationGrid g(0.05, 32);
  auto value = [](int64_t gx, int64_t gy) { return static_cast<float>(gx * 1000 + gy); };
  double x = 0, y = 0;
  for (int step = 0; step < 400; ++step) {
    x += 0.05 * 0.8;  // 10 x 32 cells over the run
    y += (step % 7 == 0) ? 0.05 * 3 : -0.02;
    g.recenter(x, y);
    for (int64_t gy = g.origin_gy(); gy < g.origin_gy() + g.size(); ++gy) {
      for (int64_t gx = g.origin_gx(); gx < g.origin_gx() + g.size(); ++gx) {
        const size_t i = g.index(gx, gy);
        if (g.known(i)) {
          ASSERT_EQ(g.height(i), value(gx, gy)) << step << " " << gx << "," << gy;
        } else if ((gx + gy) % 3 == 0) {
          g.fuse(i, value(gx, gy), 0.01f, step + 1, 3, 3, 1e-6f);
        }
      }
    }
  }
  EXPECT_GT(g.origin_gx(), 320 - 32);
  // Jumping further than the window clears it whole.
  g.recenter(x + 100, y);
  EXPECT_EQ(g.cells_known(), 0u);
}

TEST(Mapper, FramesWithoutBracketingPoseAreRejected) {
  const Scene scene([](double, double) { return 0.0; }, false);
  ElevationMapper m(cfg());
  const double z = 0.22;
  const auto f = scene.frame(2'000'000, 0, 0, z, 0, 1, false);
  EXPECT_EQ(m.add_frame(view(f)), FrameResult::kNoPose);  // no pose at all
  m.add_pose(pose_at(1'000'000, 0, 0, z, 0));
  EXPECT_EQ(m.add_frame(view(f)), FrameResult::kNoPose);  // only older poses
  m.add_pose(pose_at(3'000'000, 0, 0, z, 0));
  EXPECT_EQ(m.add_frame(view(f)), FrameResult::kNoPose);  // bracketed, but 2 s apart
  m.add_pose(pose_at(3'010'000, 0, 0, z, 0));
  auto late = f;
  late.utime = 3'005'000;
  EXPECT_EQ(m.add_frame(view(late)), FrameResult::kFused);
  EXPECT_EQ(m.grid().cells_known() > 0, true);
}

TEST(Mapper, ZeroAndOutOfRangeDepthIsIgnored) {
  ElevationMapper m(cfg());
  m.add_pose(pose_at(1'000'000, 0, 0, 0.22, 0));
  const auto& c = cfg().camera;
  std::vector<uint16_t> px(static_cast<size_t>(c.width) * c.height, 0);
  for (size_t i = 0; i < px.size(); ++i) {
    // zero, too near, too far: all refused
    px[i] = i % 3 == 0 ? 0
                       : (i % 3 == 1 ? static_cast<uint16_t>(c.min_range / c.metres_per_unit - 5)
                                     : static_cast<uint16_t>(c.max_range / c.metres_per_unit + 5));
  }
  r2d::depth_frame_t f;
  r2d::encode_depth_frame(c, 1'000'000, px, false, &f);
  r2d::FrameStats st;
  ASSERT_EQ(m.add_frame(view(f), &st), FrameResult::kFused);
  EXPECT_EQ(st.pixels, 0);
  EXPECT_EQ(m.grid().cells_known(), 0u);
  // A PNG payload that does not inflate is a bad image, not a crash.
  r2d::encode_depth_frame(c, 1'000'000, px, true, &f);
  f.data[f.data.size() / 2] ^= 0xff;
  f.data[f.data.size() / 2 + 1] ^= 0xff;
  EXPECT_EQ(m.add_frame(view(f)), FrameResult::kBadImage);
}

TEST(DepthImage, PngDecoderMatchesOpenCvEncoder) {
  std::mt19937 rng(5);
  r2d::DepthImageDecoder dec(64, 48);
  for (int level : {0, 1, 3, 9}) {
    for (int trial = 0; trial < 5; ++trial) {
      const int w = 7 + trial * 11, h = 5 + trial * 8;
      cv::Mat img(h, w, CV_16UC1);
      for (int v = 0; v < h; ++v) {
        for (int u = 0; u < w; ++u) {
          // Smooth ramps (so every PNG filter gets used) plus noise and holes.
          img.at<uint16_t>(v, u) =
              static_cast<uint16_t>((trial % 2 ? 0 : 1000 + 30 * u + 7 * v + rng() % 50) +
                                    (rng() % 9 == 0 ? 0 : rng() % 3000));
        }
      }
      std::vector<uint8_t> png;
      ASSERT_TRUE(cv::imencode(".png", img, png, {cv::IMWRITE_PNG_COMPRESSION, level}));
      const r2d::DepthFrameView f{1, w, h, 10, 10, 1, 1, 0.001, 1, png.data(), png.size()};
      ASSERT_TRUE(dec.decode(f)) << dec.error();
      for (int v = 0; v < h; ++v) {
        for (int u = 0; u < w; ++u) ASSERT_EQ(dec.counts()[v * w + u], img.at<uint16_t>(v, u));
      }
      // Truncated payloads are refused.
      const r2d::DepthFrameView cut{1, w, h, 10, 10, 1, 1, 0.001, 1, png.data(), png.size() / 2};
      EXPECT_FALSE(dec.decode(cut));
    }
  }
}

TEST(Mapper, NoHeapAllocationPerFrame) {
  const Scene scene([](double x, double y) { return 0.05 * std::sin(x) * std::cos(y); }, true);
  ElevationMapper m(cfg());
  const auto raw = scene.frame(1'000'000, 0, 0, 0.22, 0, 1, false);
  const auto png = scene.frame(1'000'000, 0, 0, 0.22, 0, 2, true);
  m.add_pose(pose_at(0, 0, 0, 0.22, 0));
  // Warm-up.
  m.add_pose(pose_at(1'000'000, 0, 0, 0.22, 0));
  m.add_frame(view(raw));
  m.add_frame(view(png));
  r2d::test::arm_alloc_counter();
  int fused = 0;
  for (int k = 0; k < 1000; ++k) {
    const int64_t t = 1'000'000 + (k + 1) * 20'000;
    m.add_pose(pose_at(t, 0.001 * k, 0, 0.22, 0.001 * k));
    auto v = view(k % 2 ? raw : png);
    v.utime = t;
    fused += m.add_frame(v) == FrameResult::kFused;
  }
  const int64_t allocs = r2d::test::disarm_alloc_counter();
  EXPECT_EQ(fused, 1000);
  EXPECT_EQ(allocs, 0);
  // The budget is what the README's formula says it is.
  EXPECT_GE(m.bytes(), ElevationGrid::bytes_for(cfg().map.size_cells));
}

TEST(Mapper, LeftIsLeftAndAheadIsAhead) {
  // A raised block only to the rover's front-left, with the rover turned to
  // face +y: it must appear at its world position, not mirrored.
  auto block = [](double x, double y) {
    return (x < -0.3 && x > -1.2 && y > 1.4 && y < 2.2) ? 0.1 : 0.0;
  };
  const Scene scene(block, false);
  ElevationMapper m(cfg());
  const double yaw = M_PI / 2;
  m.add_pose(pose_at(1'000'000, 0, 0, 0.22, yaw));
  ASSERT_EQ(m.add_frame(view(scene.frame(1'000'000, 0, 0, 0.22, yaw, 1, false))),
            FrameResult::kFused);
  EXPECT_NEAR(m.grid().height_at(-0.75, 1.8), 0.1, 0.01);
  EXPECT_NEAR(m.grid().height_at(0.75, 1.8), 0.0, 0.01);
  EXPECT_TRUE(std::isnan(m.grid().height_at(0.0, -1.8)));  // behind: never seen
}

// The trainer freezes cells the wheels have reached: later measurements
// leave them as they were, until the cell leaves the window.
TEST(ElevationGrid, FrozenCellsTakeNoMeasurementsUntilTheyLeave) {
  r2d::ElevationGrid g(0.05, 64);
  g.recenter(0, 0);
  const size_t i = g.index(3, -2), j = g.index(4, -2);
  ASSERT_TRUE(g.fuse(i, 0.10f, 1e-4f, 1, 3.f, 3, 1e-6f));
  ASSERT_TRUE(g.fuse(j, 0.10f, 1e-4f, 1, 3.f, 3, 1e-6f));
  g.freeze(i);
  EXPECT_TRUE(g.frozen(i));
  EXPECT_FALSE(g.frozen(j));
  for (int k = 0; k < 10; ++k) {  // a rut seen afterwards, repeatedly
    EXPECT_FALSE(g.fuse(i, 0.05f, 1e-4f, 2 + k, 3.f, 3, 1e-6f));
    g.fuse(j, 0.05f, 1e-4f, 2 + k, 3.f, 3, 1e-6f);
  }
  EXPECT_FLOAT_EQ(g.height(i), 0.10f);
  EXPECT_EQ(g.count(i), 1);
  EXPECT_NEAR(g.height(j), 0.05f, 1e-3);  // re-initialised after three disagreements
  // Out of the window and back: a fresh, unfrozen, unknown cell.
  g.recenter(100, 0);
  g.recenter(0, 0);
  EXPECT_FALSE(g.frozen(g.index(3, -2)));
  EXPECT_FALSE(g.known(g.index(3, -2)));
}

// Frame registration (FrameAligner inside the mapper). The mapper is told a
// pose that states the localisation's usual error (2 cm, 1 degree); the
// frames are rendered from the true pose, so the truth of each offset is
// known exactly.
namespace {

double rough(double x, double y) {
  return 0.03 * std::sin(1.7 * x) * std::cos(2.3 * y) + 0.02 * std::sin(4.1 * x + 1.0);
}

r2d::PoseSample stated_pose(int64_t utime, const Eigen::Isometry3d& body) {
  const Eigen::Quaterniond q = Eigen::Quaterniond(body.linear()).normalized();
  const Eigen::Vector3d p = body.translation();
  return r2d::PoseSample{utime,
                         {p.x(), p.y(), p.z()},
                         {q.w(), q.x(), q.y(), q.z()},
                         {0.02, 0.02, 0.02},
                         {0.0175, 0.0175, 0.0175}};
}

Eigen::Isometry3d body_at(double x, double z, double roll, double pitch, double yaw) {
  Eigen::Isometry3d b = Eigen::Isometry3d::Identity();
  b.linear() = r2d::body_to_world(r2d::Attitude{roll, pitch, yaw});
  b.translation() = Eigen::Vector3d(x, 0, z);
  return b;
}

r2d::Config config_with_registration(bool on) {
  r2d::Config c = cfg();
  c.map.registration.enabled = on;
  return c;
}

// Drives 1 m along +x at exact poses that state the usual error, one frame
// every 5 cm, narrowed to columns [u0, u1) when given.
void build_map(ElevationMapper* m, const Scene& scene, double z, int u0 = -1, int u1 = -1) {
  for (int k = 0; k < 20; ++k) {
    const int64_t t = 1'000'000 + k * 100'000;
    const double x = 0.05 * k;
    m->add_pose(stated_pose(t, body_at(x, z, 0, 0, 0)));
    ASSERT_EQ(
        m->add_frame(view(scene.frame(t, x, 0, z, 0, static_cast<uint64_t>(k), false, u0, u1))),
        FrameResult::kFused);
  }
}

// The correction that takes the stated camera to the true one, as the
// aligner parametrises it: (dz, rotation about world x, about world y).
Eigen::Vector3d true_correction(const Eigen::Isometry3d& stated, const Eigen::Isometry3d& truth) {
  const Eigen::Isometry3d cam = r2d::optical_to_body(cfg().camera);
  const Eigen::Isometry3d cs = stated * cam, ct = truth * cam;
  const Eigen::AngleAxisd err(ct.linear() * cs.linear().transpose());
  const Eigen::Vector3d rv = err.angle() * err.axis();
  return {ct.translation().z() - cs.translation().z(), rv.x(), rv.y()};
}

}  // namespace

TEST(Registration, RecoversAnInjectedOffsetAndKeepsTheMapRight) {
  const Scene scene(rough, true);
  const double z = cfg().rover.wheel_radius - cfg().rover.axle_z;
  ElevationMapper on(config_with_registration(true)), off(config_with_registration(false));
  build_map(&on, scene, z);
  build_map(&off, scene, z);
  // The next frame's pose is 2.5 cm low, rolled 1 degree and pitched -1.2
  // degrees: about what the localisation's error does to a frame.
  const Eigen::Isometry3d truth = body_at(1.0, z, 0, 0, 0);
  const Eigen::Isometry3d stated = body_at(1.0, z - 0.025, 0.0175, -0.021, 0);
  const Eigen::Vector3d want = true_correction(stated, truth);
  const int64_t t = 3'000'000;
  for (ElevationMapper* m : {&on, &off}) m->add_pose(stated_pose(t, stated));
  const r2d::depth_frame_t f = scene.frame(t, 1.0, 0, z, 0, 99, false);
  r2d::FrameStats st;
  ASSERT_EQ(on.add_frame(view(f), &st), FrameResult::kFused);
  ASSERT_EQ(off.add_frame(view(f)), FrameResult::kFused);
  ASSERT_TRUE(st.registration_tried);
  ASSERT_EQ(st.alignment.verdict, r2d::AlignVerdict::kAligned);
  EXPECT_NEAR(st.alignment.against_map[0], want[0], 0.003);
  EXPECT_NEAR(st.alignment.against_map[1], want[1], 0.0015);  // < 0.1 degree
  EXPECT_NEAR(st.alignment.against_map[2], want[2], 0.0015);
  const r2d::RegistrationConfig& rc = cfg().map.registration;
  EXPECT_DOUBLE_EQ(st.alignment.offset[0], rc.height_gain * st.alignment.against_map[0]);
  EXPECT_DOUBLE_EQ(st.alignment.offset[1], rc.tilt_gain * st.alignment.against_map[1]);
  // The misplaced frame, fused as it came, pulls the map away from the truth;
  // registered, it leaves the map near it.
  const Score s_on = score(on.grid(), rough, 1.0, 0, 1.1, 3.0);
  const Score s_off = score(off.grid(), rough, 1.0, 0, 1.1, 3.0);
  EXPECT_LT(s_on.rms, 0.6 * s_off.rms);
  EXPECT_LT(s_on.rms, 0.006);
}

TEST(Registration, RefusesAnOverlapThatLeavesATiltFree) {
  const Scene scene(rough, true);
  const double z = cfg().rover.wheel_radius - cfg().rover.axle_z;
  ElevationMapper m(config_with_registration(true));
  // An empty map: nothing to register to.
  m.add_pose(stated_pose(900'000, body_at(0, z, 0, 0, 0)));
  r2d::FrameStats first;
  ASSERT_EQ(m.add_frame(view(scene.frame(900'000, 0, 0, z, 0, 7, false, 312, 328)), &first),
            FrameResult::kFused);
  EXPECT_EQ(first.alignment.verdict, r2d::AlignVerdict::kTooFewPoints);
  // Only a strip straight ahead known: the ground along one line pins the
  // height and the pitch but not the roll about it.
  build_map(&m, scene, z, 312, 328);
  const Eigen::Isometry3d stated = body_at(1.0, z - 0.02, 0.0175, 0.01, 0);
  const int64_t t = 3'000'000;
  m.add_pose(stated_pose(t, stated));
  const r2d::ElevationGrid before = m.grid();
  r2d::FrameStats st;
  ASSERT_EQ(m.add_frame(view(scene.frame(t, 1.0, 0, z, 0, 99, false)), &st), FrameResult::kFused);
  EXPECT_EQ(st.alignment.verdict, r2d::AlignVerdict::kUnconstrained);
  EXPECT_EQ(st.alignment.offset, Eigen::Vector3d::Zero());
  EXPECT_GT(st.alignment.points, cfg().map.registration.min_points);
  // Refused means fused exactly as without registration.
  ElevationMapper plain(config_with_registration(false));
  plain.add_pose(stated_pose(900'000, body_at(0, z, 0, 0, 0)));
  ASSERT_EQ(plain.add_frame(view(scene.frame(900'000, 0, 0, z, 0, 7, false, 312, 328))),
            FrameResult::kFused);
  build_map(&plain, scene, z, 312, 328);
  plain.add_pose(stated_pose(t, stated));
  ASSERT_EQ(plain.add_frame(view(scene.frame(t, 1.0, 0, z, 0, 99, false))), FrameResult::kFused);
  const ElevationGrid& a = m.grid();
  const ElevationGrid& b = plain.grid();
  int differ = 0;
  for (size_t i = 0; i < static_cast<size_t>(a.size()) * a.size(); ++i)
    differ += !(a.same_cell(b, i) && (!a.known(i) || a.variance(i) == b.variance(i)));
  EXPECT_EQ(differ, 0);
  // And it was refused for the tilt, not for want of points or bounds.
  EXPECT_EQ(m.registration().by_verdict[static_cast<int>(r2d::AlignVerdict::kOutOfBounds)], 0);
  EXPECT_LT(before.cells_known(), a.cells_known());
}

TEST(Registration, LeavesAMapFromExactPosesAsItWasAndRepeatsBitForBit) {
  const Scene scene(rough, true);
  const double z = cfg().rover.wheel_radius - cfg().rover.axle_z;
  ElevationMapper on(config_with_registration(true)), again(config_with_registration(true)),
      off(config_with_registration(false));
  build_map(&on, scene, z);
  build_map(&again, scene, z);
  build_map(&off, scene, z);
  const r2d::RegistrationCounters& rc = on.registration();
  EXPECT_GT(rc.by_verdict[static_cast<int>(r2d::AlignVerdict::kAligned)], 10);
  // The poses are right: whatever was applied is within the noise.
  EXPECT_LT(std::fabs(rc.last_aligned.offset[0]), 0.003);
  EXPECT_LT(std::fabs(rc.last_aligned.offset[1]), 0.001);
  EXPECT_LT(std::fabs(rc.last_aligned.offset[2]), 0.001);
  // Not bit for bit: the ground seen at grazing angles far ahead sits a
  // little high in the map, so each frame is tilted up by ~0.03 degree to
  // meet it (measured: 2-3 m RMSE 0.24 -> 0.89 mm here). Held to a third of
  // a cell's standard deviation floor.
  for (double r0 : {1.1, 2.0}) {
    const Score s_on = score(on.grid(), rough, 0.95, 0, r0, r0 + 1.0);
    const Score s_off = score(off.grid(), rough, 0.95, 0, r0, r0 + 1.0);
    EXPECT_LT(s_on.rms, s_off.rms + 0.001) << r0;
    EXPECT_NEAR(s_on.coverage, s_off.coverage, 0.01) << r0;
  }
  // Deterministic: the same inputs give the same grid, bit for bit.
  const ElevationGrid& a = on.grid();
  const ElevationGrid& b = again.grid();
  for (size_t i = 0; i < static_cast<size_t>(a.size()) * a.size(); ++i) {
    ASSERT_TRUE(a.same_cell(b, i) && (!a.known(i) || a.variance(i) == b.variance(i))) << i;
  }
}
