// Colour beside depth: the RGB PNG decoder against OpenCV's encoder; the
// per-cell statistics against a brute force over their weighted pixels;
// the mapper's colour on flat ground rendered here in closed form (each
// pixel's ground point by ray-plane intersection, coloured by where it
// lands); the contract (registered to the last fused depth frame, or
// refused by reason); the colour layer following the circular grid and a
// changed cell; the onboard process pairing colour with depth in any
// order, counting what it cannot pair, publishing it, allocating nothing;
// a depth-only rover unchanged by the colour channel; and the ground
// station's colour PNG.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <functional>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <r2d/chassis_t.hpp>
#include <r2d/color_frame_t.hpp>
#include <r2d/elevation_map_t.hpp>
#include <r2d/pose_t.hpp>
#include <r2d/status_t.hpp>
#include <r2d/traversability_map_t.hpp>
#include <random>
#include <thread>

#include "core/camera_model.hpp"
#include "core/mapping/color_grid.hpp"
#include "core/mapping/color_image.hpp"
#include "core/mapping/elevation_mapper.hpp"
#include "core/rocker_bogie.hpp"
#include "io/color_frame_codec.hpp"
#include "io/depth_frame_codec.hpp"
#include "io/log_writer.hpp"
#include "io/onboard_process.hpp"
#include "map_export.hpp"
#include "support/alloc_counter.hpp"
#include "support/default_config.hpp"
#include "support/small_model.hpp"
#include "support/subprocess.hpp"

namespace {

constexpr auto& cfg = r2d::test::default_config;
constexpr double kZ = 0.22;  // body height over the ground

std::FILE* devnull() {
  static std::FILE* f = std::fopen("/dev/null", "w");
  return f;
}

r2d::PoseSample pose_at(int64_t utime, double x, double y, double yaw) {
  const Eigen::Quaterniond q(r2d::body_to_world(r2d::Attitude{0, 0, yaw}));
  return r2d::PoseSample{utime, {x, y, kZ}, {q.w(), q.x(), q.y(), q.z()}, {0, 0, 0}, {0, 0, 0}};
}

struct Rgb {
  uint8_t r, g, b;
};

// One camera view of the ground plane z = ground_z: per pixel the depth
// count and the world (x, y) its ray meets the plane at (NaN where it does
// not, or beyond the usable range).
struct FlatView {
  std::vector<uint16_t> counts;
  std::vector<double> wx, wy;
};

FlatView flat_view(double x, double y, double yaw, double ground_z = 0) {
  const auto& c = cfg().camera;
  Eigen::Isometry3d body = Eigen::Isometry3d::Identity();
  body.linear() = r2d::body_to_world(r2d::Attitude{0, 0, yaw});
  body.translation() = Eigen::Vector3d(x, y, kZ);
  const Eigen::Isometry3d cam = body * r2d::optical_to_body(c);
  FlatView v;
  const size_t n = static_cast<size_t>(c.width) * c.height;
  v.counts.assign(n, 0);
  v.wx.assign(n, NAN);
  v.wy.assign(n, NAN);
  for (int row = 0; row < c.height; ++row) {
    for (int col = 0; col < c.width; ++col) {
      const Eigen::Vector3d dir = cam.linear() * r2d::optical_ray(col, row, c.fx, c.fy, c.cx, c.cy);
      if (dir.z() >= -1e-9) continue;
      const double d = (ground_z - cam.translation().z()) / dir.z();  // depth along the axis
      if (d < c.min_range + 0.01 || d > c.max_range - 0.01) continue;
      const size_t i = static_cast<size_t>(row) * c.width + col;
      v.counts[i] = static_cast<uint16_t>(std::lround(d / c.metres_per_unit));
      // The point the quantised depth puts it at (what the mapper bins).
      const Eigen::Vector3d p = cam.translation() + v.counts[i] * c.metres_per_unit * dir;
      v.wx[i] = p.x();
      v.wy[i] = p.y();
    }
  }
  return v;
}

r2d::depth_frame_t depth_frame(const FlatView& v, int64_t utime) {
  r2d::depth_frame_t f;
  r2d::encode_depth_frame(cfg().camera, utime, v.counts, false, &f);
  return f;
}

r2d::DepthFrameView view(const r2d::depth_frame_t& f) {
  return r2d::DepthFrameView{f.utime,    f.width,       f.height,     f.fx,
                             f.fy,       f.cx,          f.cy,         f.metres_per_unit,
                             f.encoding, f.data.data(), f.data.size()};
}

// The colour frame registered to the camera's depth frames, each pixel
// coloured by the ground point it sees (black where it sees none).
r2d::color_frame_t color_frame(const FlatView& v, int64_t utime,
                               const std::function<Rgb(double, double, size_t)>& paint,
                               bool png = false) {
  std::vector<uint8_t> rgb(3 * v.counts.size(), 0);
  for (size_t i = 0; i < v.counts.size(); ++i) {
    if (v.counts[i] == 0) continue;
    const Rgb p = paint(v.wx[i], v.wy[i], i);
    rgb[3 * i] = p.r;
    rgb[3 * i + 1] = p.g;
    rgb[3 * i + 2] = p.b;
  }
  r2d::color_frame_t f;
  r2d::encode_color_frame(cfg().camera, utime, rgb, png, &f);
  return f;
}

r2d::ColorFrameView view(const r2d::color_frame_t& f) {
  return r2d::ColorFrameView{f.utime, f.width, f.height,   f.fx,          f.fy,
                             f.cx,    f.cy,    f.encoding, f.data.data(), f.data.size()};
}

constexpr Rgb kRed{200, 60, 40}, kGreen{50, 180, 70};
Rgb halves(double, double y, size_t) { return y >= 0 ? kRed : kGreen; }

template <typename T>
std::vector<uint8_t> encode(const T& m) {
  std::vector<uint8_t> b(static_cast<size_t>(m.getEncodedSize()));
  m.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}

}  // namespace

TEST(ColorImage, PngDecoderMatchesOpenCvEncoder) {
  std::mt19937 rng(11);
  r2d::ColorImageDecoder dec(64, 48);
  for (int level : {0, 1, 6, 9}) {
    for (int trial = 0; trial < 4; ++trial) {
      const int w = 5 + trial * 13, h = 3 + trial * 11;
      cv::Mat bgr(h, w, CV_8UC3);
      for (int v = 0; v < h; ++v) {
        for (int u = 0; u < w; ++u) {
          // Ramps (every PNG filter gets used) and noise.
          const int base = trial % 2 ? 0 : 3 * u + 5 * v;
          bgr.at<cv::Vec3b>(v, u) = cv::Vec3b(static_cast<uint8_t>(base + rng() % 40),
                                              static_cast<uint8_t>(2 * base + rng() % 9),
                                              static_cast<uint8_t>(rng() % 256));
        }
      }
      std::vector<uint8_t> png;
      ASSERT_TRUE(cv::imencode(".png", bgr, png, {cv::IMWRITE_PNG_COMPRESSION, level}));
      const r2d::ColorFrameView f{1, w, h, 10, 10, 1, 1, 1, png.data(), png.size()};
      ASSERT_TRUE(dec.decode(f)) << dec.error();
      for (int v = 0; v < h; ++v) {
        const uint8_t* row = dec.row(v);
        for (int u = 0; u < w; ++u) {
          const cv::Vec3b p = bgr.at<cv::Vec3b>(v, u);
          ASSERT_EQ(row[3 * u], p[2]);
          ASSERT_EQ(row[3 * u + 1], p[1]);
          ASSERT_EQ(row[3 * u + 2], p[0]);
        }
      }
      const r2d::ColorFrameView cut{1, w, h, 10, 10, 1, 1, 1, png.data(), png.size() / 2};
      EXPECT_FALSE(dec.decode(cut));
    }
  }
  // Grey, 16-bit or with alpha: not the contract's RGB8.
  for (int type : {CV_8UC1, CV_16UC3, CV_8UC4}) {
    std::vector<uint8_t> png;
    ASSERT_TRUE(cv::imencode(".png", cv::Mat(4, 4, type, cv::Scalar::all(9)), png));
    EXPECT_FALSE(dec.decode(r2d::ColorFrameView{1, 4, 4, 10, 10, 1, 1, 1, png.data(), png.size()}))
        << type;
  }
  // A raw frame is read in place.
  std::vector<uint8_t> raw(3 * 4 * 2);
  for (size_t i = 0; i < raw.size(); ++i) raw[i] = static_cast<uint8_t>(i);
  ASSERT_TRUE(dec.decode(r2d::ColorFrameView{1, 4, 2, 10, 10, 1, 1, 0, raw.data(), raw.size()}));
  EXPECT_EQ(dec.row(1), raw.data() + 12);
  EXPECT_FALSE(dec.decode(r2d::ColorFrameView{1, 65, 2, 10, 10, 1, 1, 0, raw.data(), raw.size()}));
}

// The running statistics are those of every pixel fused, each weighted
// by how much the cell's memory has faded it: all weights scale by
// kColorMemory / n whenever n passes kColorMemory.
TEST(ColorGrid, StatisticsEqualABruteForceOverTheirWeightedPixels) {
  const r2d::ElevationGrid grid(0.05, 8);
  r2d::ColorGrid cg(grid);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  struct Px {
    double w, r, g, i, e;
  };
  std::vector<Px> all;
  for (int frame = 0; frame < 60; ++frame) {
    r2d::ColorSums s;
    const int n = 5 + static_cast<int>(rng() % 60);
    for (int k = 0; k < n; ++k) {
      const double r = 0.2 + 0.3 * u01(rng), g = 0.1 + 0.4 * u01(rng);
      const double i = u01(rng), e = 0.5 + u01(rng);
      all.push_back(Px{1, r, g, i, e});
      s.n += 1;
      s.r += r;
      s.g += g;
      s.i += i;
      s.e += e;
      s.rg2 += r * r + g * g;
      s.e2 += e * e;
    }
    cg.fuse(5, s);
    double total = 0;
    for (const Px& p : all) total += p.w;
    if (total > r2d::ColorGrid::kColorMemory) {
      for (Px& p : all) p.w *= r2d::ColorGrid::kColorMemory / total;
    }
    double W = 0, mr = 0, mg = 0, mi = 0, me = 0;
    for (const Px& p : all) {
      W += p.w;
      mr += p.w * p.r;
      mg += p.w * p.g;
      mi += p.w * p.i;
      me += p.w * p.e;
    }
    mr /= W;
    mg /= W;
    mi /= W;
    me /= W;
    double vrg = 0, ve = 0;
    for (const Px& p : all) {
      vrg += p.w * ((p.r - mr) * (p.r - mr) + (p.g - mg) * (p.g - mg));
      ve += p.w * (p.e - me) * (p.e - me);
    }
    const r2d::ColorCell& c = cg.cell(5);
    ASSERT_EQ(c.count, static_cast<uint16_t>(std::lround(W))) << frame;
    EXPECT_NEAR(c.r, mr, 1e-4) << frame;
    EXPECT_NEAR(c.g, mg, 1e-4);
    EXPECT_NEAR(c.i, mi, 1e-4);
    EXPECT_NEAR(c.e, me, 1e-4);
    EXPECT_NEAR(c.chroma_spread(), std::sqrt(vrg / W), 1e-4) << frame;
    EXPECT_NEAR(c.texture(), std::sqrt(ve / W), 1e-4) << frame;
  }
  EXPECT_EQ(cg.cell(5).count, r2d::ColorGrid::kColorMemory);  // it did fill, and forget
  EXPECT_EQ(cg.cells_known(), 1u);
}

// The window's reference colour follows every change of its cells - fused,
// cleared, left behind as the window moves - and equals the cells'
// statistics summed from scratch.
TEST(ColorGrid, ReferenceEqualsItsCellsSummedFromScratch) {
  r2d::ElevationGrid grid(0.05, 16);
  grid.recenter(0, 0);
  r2d::ColorGrid cg(grid);
  EXPECT_EQ(cg.reference().pixels, 0.0);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const size_t cells = 16 * 16;
  for (int step = 0; step < 3000; ++step) {
    const double what = u01(rng);
    if (what < 0.02) {
      // Move the window a few cells: those entering start empty.
      grid.recenter(static_cast<double>(rng() % 7) * 0.05 - 0.15,
                    static_cast<double>(rng() % 7) * 0.05 - 0.15);
      cg.follow(grid);
    } else if (what < 0.1) {
      cg.clear(rng() % cells);
    } else {
      r2d::ColorSums s;
      const int n = 1 + static_cast<int>(rng() % 400);
      for (int k = 0; k < n; ++k) {
        const double r = 0.3 + 0.2 * u01(rng), g = 0.3 + 0.1 * u01(rng), e = 0.5 + u01(rng);
        s.n += 1;
        s.r += r;
        s.g += g;
        s.e += e;
        s.rg2 += r * r + g * g;
        s.e2 += e * e;
      }
      cg.fuse(rng() % cells, s);
    }
    if (step % 100 != 99) continue;
    double n = 0, r = 0, g = 0, m2 = 0;
    for (size_t i = 0; i < cells; ++i) {
      const r2d::ColorCell& c = cg.cell(i);
      n += c.count;
      r += c.count * static_cast<double>(c.r);
      g += c.count * static_cast<double>(c.g);
      m2 += c.m2_e;
    }
    const r2d::ColorReference ref = cg.reference();
    ASSERT_NEAR(ref.pixels, n, 1e-6) << step;
    if (n == 0) continue;
    EXPECT_NEAR(ref.r, r / n, 1e-9) << step;
    EXPECT_NEAR(ref.g, g / n, 1e-9) << step;
    EXPECT_NEAR(ref.texture, std::sqrt(m2 / n), 1e-9) << step;
  }
  for (size_t i = 0; i < cells; ++i) cg.clear(i);
  EXPECT_EQ(cg.reference().pixels, 0.0);
}

TEST(MapperColor, ColourGoesWhereItsDepthPixelsWent) {
  for (bool png : {false, true}) {
    SCOPED_TRACE(png ? "png" : "raw");
    r2d::ElevationMapper m(cfg());
    ASSERT_NE(m.color(), nullptr);
    const FlatView v = flat_view(0, 0, 0);
    m.add_pose(pose_at(1'000'000, 0, 0, 0));
    ASSERT_EQ(m.add_frame(view(depth_frame(v, 1'000'000))), r2d::FrameResult::kFused);
    r2d::ColorFrameStats st;
    ASSERT_EQ(m.add_color(view(color_frame(v, 1'000'000, halves, png)), &st),
              r2d::ColorResult::kFused);
    EXPECT_TRUE(m.has_color());
    // The frame's mean intensity, by brute force over the pixels that see
    // ground in range.
    double sum = 0;
    int lit = 0;
    for (size_t i = 0; i < v.counts.size(); ++i) {
      if (v.counts[i] == 0) continue;
      const Rgb p = halves(v.wx[i], v.wy[i], i);
      sum += (p.r + p.g + p.b) / 765.0;
      ++lit;
    }
    EXPECT_NEAR(st.mean_intensity, sum / lit, 1e-3 * sum / lit);
    EXPECT_NEAR(st.pixels, lit, 0.001 * lit);
    const r2d::ElevationGrid& g = m.grid();
    const r2d::ColorGrid& cg = *m.color();
    int red = 0, green = 0;
    for (int64_t gy = g.origin_gy(); gy < g.origin_gy() + g.size(); ++gy) {
      if (gy == 0 || gy == -1) continue;  // cells the y = 0 edge may cut (float binning)
      for (int64_t gx = g.origin_gx(); gx < g.origin_gx() + g.size(); ++gx) {
        const size_t i = g.index(gx, gy);
        if (!cg.known(i)) continue;
        // A coloured cell is one the depth frame saw.
        ASSERT_TRUE(g.known(i));
        const Rgb want = gy > 0 ? kRed : kGreen;
        const double s = want.r + want.g + want.b;
        const r2d::ColorCell& c = cg.cell(i);
        ASSERT_NEAR(c.r, want.r / s, 1e-5);
        ASSERT_NEAR(c.g, want.g / s, 1e-5);
        ASSERT_NEAR(c.i, s / 765.0, 1e-5);
        ASSERT_NEAR(c.e, (s / 765.0) / st.mean_intensity, 1e-4);
        ASSERT_LT(c.texture(), 1e-3);
        ASSERT_LT(c.chroma_spread(), 1e-3);
        (gy > 0 ? red : green)++;
      }
    }
    EXPECT_GT(red, 500);
    EXPECT_GT(green, 500);
    // Every cell the frame saw got its colour.
    EXPECT_NEAR(static_cast<double>(cg.cells_known()), static_cast<double>(g.cells_known()),
                0.01 * static_cast<double>(g.cells_known()));
  }
}

// Texture: pixels of random brightness spread the normalised intensity by
// their own spread over the frame's mean; uniform ground does not.
TEST(MapperColor, TextureIsTheSpreadOfBrightnessAcrossACellsPixels) {
  r2d::ElevationMapper m(cfg());
  const FlatView v = flat_view(0, 0, 0);
  std::mt19937 rng(9);
  std::vector<uint8_t> level(v.counts.size());
  for (uint8_t& l : level) l = static_cast<uint8_t>(40 + rng() % 181);  // uniform on 40..220
  auto paint = [&](double, double y, size_t i) {
    return y >= 0 ? Rgb{level[i], level[i], level[i]} : Rgb{130, 130, 130};
  };
  m.add_pose(pose_at(1'000'000, 0, 0, 0));
  ASSERT_EQ(m.add_frame(view(depth_frame(v, 1'000'000))), r2d::FrameResult::kFused);
  r2d::ColorFrameStats st;
  ASSERT_EQ(m.add_color(view(color_frame(v, 1'000'000, paint)), &st), r2d::ColorResult::kFused);
  const double sd = 181.0 / std::sqrt(12.0) / 255.0;  // intensity std of the textured half
  const r2d::ElevationGrid& g = m.grid();
  double rough = 0, smooth = 0;
  int nr = 0, ns = 0;
  for (int64_t gy = g.origin_gy(); gy < g.origin_gy() + g.size(); ++gy) {
    if (gy == 0 || gy == -1) continue;
    for (int64_t gx = g.origin_gx(); gx < g.origin_gx() + g.size(); ++gx) {
      const r2d::ColorCell& c = m.color()->cell(g.index(gx, gy));
      if (c.count < 30) continue;
      if (gy > 0) {
        rough += c.texture();
        ++nr;
      } else {
        smooth += c.texture();
        ++ns;
      }
      ASSERT_NEAR(c.r, 1.0 / 3, 1e-5);  // grey either way
    }
  }
  ASSERT_GT(nr, 100);
  ASSERT_GT(ns, 100);
  // A sample's std is below the population's by ~1/(4n) at n >= 30.
  EXPECT_NEAR(rough / nr, sd / st.mean_intensity, 0.05 * sd / st.mean_intensity);
  EXPECT_LT(smooth / ns, 1e-3);
}

TEST(MapperColor, OnlyAFrameRegisteredToTheLastFusedDepthFrameIsFused) {
  r2d::ElevationMapper m(cfg());
  const FlatView v = flat_view(0, 0, 0);
  const auto colour = color_frame(v, 1'000'000, halves);
  EXPECT_EQ(m.add_color(view(colour)), r2d::ColorResult::kNoDepth);  // no depth yet
  m.add_pose(pose_at(1'000'000, 0, 0, 0));
  m.add_pose(pose_at(1'100'000, 0, 0, 0));
  ASSERT_EQ(m.add_frame(view(depth_frame(v, 1'000'000))), r2d::FrameResult::kFused);
  auto other = view(colour);
  other.utime = 1'033'000;
  EXPECT_EQ(m.add_color(other), r2d::ColorResult::kNoDepth);
  other = view(colour);
  other.fx += 0.5;
  EXPECT_EQ(m.add_color(other), r2d::ColorResult::kNotRegistered);
  other = view(colour);
  other.fx += 1e-4;  // another rounding of the same intrinsics
  EXPECT_EQ(m.add_color(other), r2d::ColorResult::kFused);
  // A PNG whose header holds and whose data do not.
  auto png = color_frame(v, 1'000'000, halves, true);
  for (size_t i = png.data.size() / 2; i < png.data.size() / 2 + 64; ++i) png.data[i] ^= 0x5a;
  EXPECT_EQ(m.add_color(view(png)), r2d::ColorResult::kBadImage);
  // Nothing was fused from the refused ones: every cell is red or green.
  // A later depth frame moves "last fused" on.
  ASSERT_EQ(m.add_frame(view(depth_frame(v, 1'100'000))), r2d::FrameResult::kFused);
  EXPECT_EQ(m.add_color(view(colour)), r2d::ColorResult::kNoDepth);
  // Without a colour channel there is no colour layer.
  r2d::Config depth_only = cfg();
  depth_only.channels.color = "";
  r2d::ElevationMapper d(depth_only);
  EXPECT_EQ(d.color(), nullptr);
  EXPECT_LT(d.bytes() + r2d::ColorGrid::bytes_for(cfg().map.size_cells), m.bytes() + 1);
}

// A cell re-initialised because its ground changed (a rock came, sand
// slumped) starts its colour again from the frames that saw the change.
TEST(MapperColor, ACellWhoseGroundChangedStartsItsColourAgain) {
  r2d::ElevationMapper m(cfg());
  const FlatView before = flat_view(0, 0, 0, 0.0), after = flat_view(0, 0, 0, 0.10);
  int64_t t = 1'000'000;
  auto fuse = [&](const FlatView& v, Rgb rgb) {
    m.add_pose(pose_at(t, 0, 0, 0));
    ASSERT_EQ(m.add_frame(view(depth_frame(v, t))), r2d::FrameResult::kFused);
    ASSERT_EQ(m.add_color(view(color_frame(v, t, [&](double, double, size_t) { return rgb; }))),
              r2d::ColorResult::kFused);
    t += 100'000;
  };
  for (int k = 0; k < 3; ++k) fuse(before, kRed);
  // 10 cm higher everywhere: frames that disagree until each cell resets.
  // Before it does, their colour is another surface's and stays out.
  fuse(after, kGreen);
  fuse(after, kGreen);
  const r2d::ElevationGrid& g = m.grid();
  int kept = 0;
  for (size_t i = 0; i < static_cast<size_t>(g.size()) * g.size(); ++i) {
    const r2d::ColorCell& c = m.color()->cell(i);
    if (c.count == 0 || std::fabs(g.height(i)) > 0.02f) continue;
    ++kept;
    ASSERT_NEAR(c.r, 200.0f / 300.0f, 1e-5f);
  }
  EXPECT_GT(kept, 1000);
  for (int k = 0; k < 2; ++k) fuse(after, kGreen);
  int reset = 0, mixed = 0;
  for (size_t i = 0; i < static_cast<size_t>(g.size()) * g.size(); ++i) {
    const r2d::ColorCell& c = m.color()->cell(i);
    if (c.count == 0 || std::fabs(g.height(i) - 0.10f) > 0.02f) continue;
    ++reset;
    mixed += std::fabs(c.r - 50.0f / 300.0f) > 1e-5f;
  }
  EXPECT_GT(reset, 1000);
  EXPECT_EQ(mixed, 0);  // none keeps any red from before
}

TEST(MapperColor, ColourFollowsTheCircularGrid) {
  r2d::ElevationMapper m(cfg());
  const FlatView here = flat_view(0, 0, 0);
  m.add_pose(pose_at(1'000'000, 0, 0, 0));
  ASSERT_EQ(m.add_frame(view(depth_frame(here, 1'000'000))), r2d::FrameResult::kFused);
  ASSERT_EQ(m.add_color(view(color_frame(here, 1'000'000, halves))), r2d::ColorResult::kFused);
  const size_t seen = m.color()->cells_known();
  ASSERT_GT(seen, 1000u);
  // 4 m back: the far cells seen leave the window; those kept keep their
  // colour, and every cell entering comes in empty.
  const double dx = -4.0;
  const FlatView there = flat_view(dx, 0, 0);
  m.add_pose(pose_at(2'000'000, dx, 0, 0));
  ASSERT_EQ(m.add_frame(view(depth_frame(there, 2'000'000))), r2d::FrameResult::kFused);
  const r2d::ElevationGrid& g = m.grid();
  size_t kept = 0;
  for (size_t i = 0; i < static_cast<size_t>(g.size()) * g.size(); ++i) {
    if (m.color()->known(i)) {
      ++kept;
      // Only the first frame painted anything: the cell is where it saw ground.
      ASSERT_GT(g.count(i), 0);
    }
  }
  EXPECT_LT(kept, seen);  // some left the window with their colour
  EXPECT_GT(kept, seen / 10);
  // Far away: everything clears.
  m.add_pose(pose_at(3'000'000, 100, 0, 0));
  const FlatView far = flat_view(100, 0, 0);
  ASSERT_EQ(m.add_frame(view(depth_frame(far, 3'000'000))), r2d::FrameResult::kFused);
  EXPECT_EQ(m.color()->cells_known(), 0u);
}

TEST(MapperColor, NoHeapAllocationPerColourFrame) {
  r2d::ElevationMapper m(cfg());
  const FlatView v = flat_view(0, 0, 0);
  const auto depth = depth_frame(v, 1'000'000);
  const auto raw = color_frame(v, 1'000'000, halves, false);
  const auto png = color_frame(v, 1'000'000, halves, true);
  m.add_pose(pose_at(0, 0, 0, 0));
  m.add_pose(pose_at(1'000'000, 0, 0, 0));
  m.add_frame(view(depth));
  m.add_color(view(raw));
  m.add_color(view(png));
  r2d::test::arm_alloc_counter();
  int fused = 0;
  for (int k = 0; k < 200; ++k) {
    const int64_t t = 1'000'000 + (k + 1) * 20'000;
    m.add_pose(pose_at(t, 0.001 * k, 0, 0));
    auto d = view(depth);
    d.utime = t;
    m.add_frame(d);
    auto c = view(k % 2 ? raw : png);
    c.utime = t;
    fused += m.add_color(c) == r2d::ColorResult::kFused;
  }
  EXPECT_EQ(r2d::test::disarm_alloc_counter(), 0);
  EXPECT_EQ(fused, 200);
}

namespace {

// The process fed a 30 Hz camera over flat ground, the rover still; colour
// before or after its depth frame (or held back, or never sent).
struct Fed {
  std::unique_ptr<r2d::OnboardProcess> p;
  int64_t last_t = 0;
};

enum class Order { kColourFirst, kColourAfter, kColourBeforeItsPose, kNoColour };

Fed feed(const r2d::Config& c, Order order, int frames, int8_t mode = r2d::status_t::MODE_REPLAY) {
  Fed f;
  f.p = std::make_unique<r2d::OnboardProcess>(c, mode, devnull());
  f.p->start(1'000'000);
  const FlatView v = flat_view(0, 0, 0);
  const int64_t period = 33'333;
  auto send = [&](const std::string& ch, const std::vector<uint8_t>& b) {
    f.p->handle(ch.c_str(), b.data(), b.size());
  };
  auto pose = [&](int64_t t) {
    r2d::pose_t m{};
    m.utime = t;
    m.orientation[0] = 1;
    m.position[2] = kZ;
    return encode(m);
  };
  for (int i = 0; i < frames; ++i) {
    const int64_t t = 1'000'000 + i * period;
    const auto depth = encode(depth_frame(v, t));
    const auto colour = encode(color_frame(v, t, halves));
    switch (order) {
      case Order::kColourFirst:
        send(c.channels.pose, pose(t));
        send(c.channels.color, colour);
        send(c.channels.depth, depth);
        break;
      case Order::kColourAfter:
        send(c.channels.pose, pose(t));
        send(c.channels.depth, depth);
        send(c.channels.color, colour);
        break;
      case Order::kColourBeforeItsPose:  // the depth frame waits for its pose, colour beside it
        send(c.channels.depth, depth);
        send(c.channels.color, colour);
        send(c.channels.pose, pose(t));
        break;
      case Order::kNoColour:
        send(c.channels.pose, pose(t));
        send(c.channels.depth, depth);
        break;
    }
    f.last_t = t;
  }
  return f;
}

}  // namespace

TEST(OnboardColor, ColourPairsWithItsDepthFrameInAnyOrder) {
  for (Order o : {Order::kColourFirst, Order::kColourAfter, Order::kColourBeforeItsPose}) {
    SCOPED_TRACE(static_cast<int>(o));
    const Fed f = feed(cfg(), o, 30);
    const r2d::OnboardProcess& p = *f.p;
    // 30 Hz fused at 10 Hz: every third depth frame, and its colour.
    EXPECT_EQ(p.frames_fused(), 10);
    EXPECT_EQ(p.color_frames_fused(), p.frames_fused());
    EXPECT_EQ(p.color_frames_unpaired(), p.frames_rate_skipped());
    EXPECT_EQ(p.color_frames_unregistered(), 0);
    EXPECT_EQ(p.counters(r2d::kColorChannel).accepted, 30);
    const r2d::ColorGrid& cg = *p.mapper().color();
    EXPECT_GT(cg.cells_known(), 1000u);
    r2d::status_t s;
    const auto e = f.p->encode_status(f.last_t, false);
    ASSERT_GT(s.decode(e.data, 0, static_cast<int>(e.size)), 0);
    EXPECT_EQ(s.color_frames_fused, 10);
    EXPECT_EQ(s.color_frames_unpaired, 20);
    EXPECT_EQ(s.map_cells_colored, static_cast<int64_t>(cg.cells_known()));
    ASSERT_EQ(s.nstages, 6);
    EXPECT_EQ(s.stage_name[5], "color");
    EXPECT_EQ(s.stage_runs[5], 10);
    // The published window carries it, NaN where the cell has none.
    r2d::elevation_map_t m;
    const auto em = f.p->encode_map(f.last_t);
    ASSERT_GT(m.decode(em.data, 0, static_cast<int>(em.size)), 0);
    ASSERT_EQ(m.ncolor, m.ncells);
    int red = 0, none = 0;
    for (int k = 0; k < m.ncells; ++k) {
      if (m.color_count[k] == 0) {
        EXPECT_EQ(m.chroma_r[k], 0);
        ++none;
        continue;
      }
      EXPECT_FALSE(std::isnan(m.height[k]));
      const double y = m.origin_y + (k / m.cols + 0.5) * m.resolution;
      if (y > 0.1) {
        // In bytes: 255 r, 255 g, 255 intensity, 64 normalised intensity.
        EXPECT_EQ(m.chroma_r[k], 170);
        EXPECT_EQ(m.chroma_g[k], 51);
        EXPECT_EQ(m.intensity[k], 100);
        EXPECT_EQ(m.texture[k], 0);
        EXPECT_EQ(m.intensity_norm[k], 64);  // red and green are equally bright: e = 1
        ++red;
      }
    }
    EXPECT_GT(red, 500);
    EXPECT_GT(none, 0);
  }
}

TEST(OnboardColor, WhatCannotBePairedIsCountedByWhy) {
  r2d::Config c = cfg();
  c.map.max_fusion_rate = 0;  // every depth frame fused
  r2d::OnboardProcess p(c, r2d::status_t::MODE_REPLAY, devnull());
  const FlatView v = flat_view(0, 0, 0);
  r2d::pose_t pose{};
  pose.orientation[0] = 1;
  pose.position[2] = kZ;
  auto send = [&](const std::string& ch, const std::vector<uint8_t>& b) {
    p.handle(ch.c_str(), b.data(), b.size());
  };
  int64_t t = 1'000'000;
  auto step = [&]() {
    t += 33'333;
    pose.utime = t;
    send(c.channels.pose, encode(pose));
    send(c.channels.depth, encode(depth_frame(v, t)));
  };
  step();
  auto other = color_frame(v, t, halves);
  other.fx = 600;  // another camera's intrinsics
  send(c.channels.color, encode(other));
  EXPECT_EQ(p.color_frames_unregistered(), 1);
  step();
  auto png = color_frame(v, t, halves, true);
  for (size_t i = png.data.size() / 2; i < png.data.size() / 2 + 64; ++i) png.data[i] ^= 0x5a;
  send(c.channels.color, encode(png));
  EXPECT_EQ(p.color_frames_bad_image(), 1);
  EXPECT_EQ(p.counters(r2d::kColorChannel).accepted, 2);  // both passed validation
  // A colour frame for a depth frame that never comes: held, then given
  // up when a later depth frame is fused.
  send(c.channels.color, encode(color_frame(v, t + 10'000, halves)));
  EXPECT_EQ(p.color_frames_unpaired(), 0);
  step();
  EXPECT_EQ(p.color_frames_unpaired(), 1);
  // Between depth frames already done with: never pairs.
  send(c.channels.color, encode(color_frame(v, t - 1000, halves)));
  EXPECT_EQ(p.color_frames_unpaired(), 2);
  EXPECT_EQ(p.color_frames_fused(), 0);
  EXPECT_FALSE(p.mapper().has_color());
  r2d::elevation_map_t m;
  const auto em = p.encode_map(t);
  ASSERT_GT(m.decode(em.data, 0, static_cast<int>(em.size)), 0);
  EXPECT_EQ(m.ncolor, 0);  // nothing fused: the map says it has no colour
}

// A clock stepped back under every stream (a GPS time correction of 20 s):
// each stream is re-anchored on its onboard.reanchor_after-th message in a
// row older than its last, and from there depth fuses at its rate again,
// colour pairs with it, a frame held for a pose of the old clock is given
// up - whether a frame comes before or after its pose. With re-anchoring
// off, the streams wait until their time passes the old one (not within
// this one second).
TEST(OnboardClock, AStreamSteppedBackInTimeIsReanchoredAndFusingGoesOn) {
  for (int after : {cfg().onboard.reanchor_after, 0}) {
    for (bool depth_first : {false, true}) {
      SCOPED_TRACE(::testing::Message()
                   << "reanchor_after " << after << " depth first " << depth_first);
      r2d::Config c = cfg();
      c.onboard.reanchor_after = after;
      c.onboard.pose_rate = c.onboard.chassis_rate = 30;  // sent with each frame: nothing missed
      ASSERT_GT(cfg().onboard.reanchor_after, 1);
      // With the rover's experience: its pose/encoder pairs go on too.
      const r2d::R2dModel model =
          r2d::test::small_model(6, c, 12, r2d::R2dInputSet::kPaper, /*experience=*/true);
      // Outlives the process, which writes to it until destroyed.
      const std::unique_ptr<std::FILE, int (*)(std::FILE*)> log(std::tmpfile(), &std::fclose);
      r2d::OnboardProcess p(c, r2d::status_t::MODE_REPLAY, log.get(), &model);
      ASSERT_NE(p.experience(), nullptr);
      const auto paired = [&] { return p.experience()->recorder().stats().paired; };
      const FlatView v = flat_view(0, 0, 0);
      const auto depth0 = encode(depth_frame(v, 1));
      const auto colour0 = encode(color_frame(v, 1, halves));
      auto send = [&](const std::string& ch, std::vector<uint8_t> b, int64_t t) {
        for (int i = 0; i < 8; ++i) b[8 + i] = static_cast<uint8_t>(t >> (8 * (7 - i)));
        p.handle(ch.c_str(), b.data(), b.size());
      };
      r2d::pose_t pose{};
      pose.orientation[0] = 1;
      pose.position[2] = kZ;
      r2d::chassis_t enc{};
      enc.valid = r2d::chassis_t::VALID_BOGIE_LEFT | r2d::chassis_t::VALID_BOGIE_RIGHT |
                  r2d::chassis_t::VALID_ROCKER;
      const auto pose0 = encode(pose), enc0 = encode(enc);
      const int64_t period = 33'333;  // the camera's 30 Hz, fused at 10 Hz
      auto drive = [&](int64_t t0, int frames, bool depth_before_pose) {
        for (int i = 0; i < frames; ++i) {
          const int64_t t = t0 + i * period;
          if (!depth_before_pose) send(c.channels.pose, pose0, t);
          send(c.channels.depth, depth0, t);
          send(c.channels.color, colour0, t);
          if (depth_before_pose) send(c.channels.pose, pose0, t);
          send(c.channels.chassis, enc0, t);
        }
      };
      drive(30'000'000, 30, false);
      ASSERT_EQ(p.frames_fused(), 10);
      ASSERT_EQ(p.color_frames_fused(), 10);
      ASSERT_EQ(paired(), 30);
      // A frame whose pose is still to come when the clock steps back.
      send(c.channels.depth, depth0, 30'000'000 + 30 * period);
      drive(10'000'000, 30, depth_first);
      const int n = after;
      const r2d::InputChannel streams[] = {r2d::kDepthChannel, r2d::kPoseChannel,
                                           r2d::kColorChannel, r2d::kChassisChannel};
      for (r2d::InputChannel ch : streams) {
        SCOPED_TRACE(ch);
        const r2d::ChannelCounters& k = p.counters(ch);
        const int64_t back = k.rejected[static_cast<int>(r2d::Reason::kTimeBackwards)];
        EXPECT_EQ(back, n > 0 ? n - 1 : 30);
        EXPECT_EQ(k.reanchored, n > 0 ? 1 : 0);
        EXPECT_EQ(k.missed, 0);
        const int64_t old_last = 30'000'000 + (ch == r2d::kDepthChannel ? 30 : 29) * period;
        EXPECT_EQ(k.last_utime, n > 0 ? 10'000'000 + 29 * period : old_last);
      }
      // Each pose and encoder sample of the new clock from the n-th on.
      EXPECT_EQ(paired(), n > 0 ? 30 + 31 - n : 30);
      // One line per stream re-anchored, saying by how much.
      std::string text(4096, '\0');
      std::rewind(log.get());
      text.resize(std::fread(text.data(), 1, text.size(), log.get()));
      std::fseek(log.get(), 0, SEEK_END);  // the process writes on after this read
      size_t lines = 0;
      for (size_t at = 0; (at = text.find("stepped back 20.", at)) != std::string::npos; ++at)
        ++lines;
      EXPECT_EQ(lines, n > 0 ? 4u : 0u) << text;
      if (n == 0) {
        EXPECT_EQ(p.frames_fused(), 10);
        EXPECT_EQ(p.frames_no_pose(), 0);
        continue;
      }
      // Re-anchored on frame n - 1 of the new clock; from there every third
      // frame fuses, with its colour. Pose first: that frame fuses at once
      // and the held one is given up when the pose stream re-anchors; depth
      // first: that frame has no pose yet on the new clock (given up), the
      // held one is superseded when the depth stream re-anchors, and
      // fusing starts one frame later.
      const int first = depth_first ? n : n - 1;
      const int fused_after = (30 - first + 2) / 3;
      EXPECT_EQ(p.frames_fused(), 10 + fused_after);
      EXPECT_EQ(p.color_frames_fused(), 10 + fused_after);
      EXPECT_EQ(p.frames_no_pose(), 1);
      EXPECT_EQ(p.frames_superseded(), depth_first ? 1 : 0);
      EXPECT_EQ(p.mapper().last_fused_utime(),
                10'000'000 + (first + 3 * (fused_after - 1)) * period);
      r2d::status_t s;
      const auto e = p.encode_status(2, false);
      ASSERT_GT(s.decode(e.data, 0, static_cast<int>(e.size)), 0);
      for (int ch = 0; ch < s.nchannels; ++ch)
        EXPECT_EQ(s.channels[ch].reanchored, ch == r2d::kQueryChannel ? 0 : 1);
    }
  }
}

// A depth-only rover: the same inputs give the same maps, byte for byte,
// with or without a colour channel configured; without one the status
// lists the four channels and five stages it always did.
TEST(OnboardColor, ADepthOnlyRoverIsUnchangedByTheColourChannel) {
  r2d::Config depth_only = cfg();
  depth_only.channels.color = "";
  Fed with = feed(cfg(), Order::kNoColour, 30), without = feed(depth_only, Order::kNoColour, 30);
  const auto a = with.p->encode_map(with.last_t);
  const std::vector<uint8_t> map_with(a.data, a.data + a.size);
  const auto b = without.p->encode_map(without.last_t);
  ASSERT_EQ(map_with, std::vector<uint8_t>(b.data, b.data + b.size));
  const auto ta = with.p->encode_traversability(with.last_t);
  const std::vector<uint8_t> trav_with(ta.data, ta.data + ta.size);
  const auto tb = without.p->encode_traversability(without.last_t);
  ASSERT_GT(tb.size, 0u);
  EXPECT_EQ(trav_with, std::vector<uint8_t>(tb.data, tb.data + tb.size));
  r2d::status_t s;
  const auto e = without.p->encode_status(without.last_t, false);
  ASSERT_GT(s.decode(e.data, 0, static_cast<int>(e.size)), 0);
  EXPECT_EQ(s.nchannels, 4);
  EXPECT_EQ(s.nstages, 5);
  EXPECT_EQ(s.color_frames_fused, 0);
  // A colour frame sent anyway is not an input of a depth-only rover.
  const auto colour = encode(color_frame(flat_view(0, 0, 0), without.last_t, halves));
  EXPECT_FALSE(without.p->handle("R2D_COLOR", colour.data(), colour.size()));
  EXPECT_LT(without.p->preallocated_bytes() + r2d::ColorGrid::bytes_for(cfg().map.size_cells),
            with.p->preallocated_bytes());
}

// Whether the published map had colour, live as in replay: with colour
// fused and no model that takes it, "mapped" - the live worker's map too,
// which is given no colour to compute with - and before any colour is
// fused, "none".
TEST(OnboardColor, TheTraversabilityMapSaysWhetherItHadColourLiveAsInReplay) {
  auto decoded = [](const r2d::EncodedMessage& e) {
    r2d::traversability_map_t m;
    EXPECT_GT(m.decode(e.data, 0, static_cast<int>(e.size)), 0);
    return m;
  };
  Fed replay = feed(cfg(), Order::kColourAfter, 30);
  Fed live = feed(cfg(), Order::kColourAfter, 30, r2d::status_t::MODE_LIVE);
  ASSERT_TRUE(replay.p->mapper().has_color());
  const r2d::traversability_map_t a = decoded(replay.p->encode_traversability(replay.last_t));
  live.p->start_traversability(live.last_t);
  r2d::EncodedMessage b{nullptr, 0};
  for (int i = 0; i < 20000 && !live.p->traversability_ready(live.last_t, &b); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  ASSERT_GT(b.size, 0u);
  const r2d::traversability_map_t l = decoded(b);
  EXPECT_EQ(a.color, r2d::traversability_map_t::COLOR_MAPPED);
  EXPECT_EQ(a.color_share, 0.f);
  EXPECT_EQ(l.color, a.color);
  EXPECT_EQ(l.color_share, a.color_share);
  EXPECT_EQ(l.roll, a.roll);
  Fed none = feed(cfg(), Order::kNoColour, 30);
  EXPECT_EQ(decoded(none.p->encode_traversability(none.last_t)).color,
            r2d::traversability_map_t::COLOR_NONE);
}

// The ground station's colour PNG of a traverse: each mapped cell in the
// colour the camera saw there (from its chromaticity and intensity back to
// RGB), north up, unknown in grey; refused for a log without colour.
TEST(ColorExport, ThePngShowsEachCellInTheColourItWasSeenIn) {
  const std::string dir = r2d::test::make_temp_dir("color-export");
  const FlatView v = flat_view(0, 0, 0);
  {
    r2d::LogWriter w(dir + "/colour.log", true);
    for (int i = 0; i < 3; ++i) {
      const int64_t t = 1'000'000 + i * 100'000;
      r2d::pose_t pose{};
      pose.utime = t;
      pose.orientation[0] = 1;
      pose.position[2] = kZ;
      w.write(cfg().channels.pose, t, pose);
      w.write(cfg().channels.depth, t, depth_frame(v, t));
      w.write(cfg().channels.color, t, color_frame(v, t, halves, i % 2 == 1));
    }
    w.commit();
  }
  r2d::ExportOptions opt;
  opt.color_png = dir + "/colour.png";
  const r2d::ExportReport rep = r2d::export_map(cfg(), dir + "/colour.log", opt);
  EXPECT_EQ(rep.frames, 3);
  EXPECT_GT(rep.color_cells, 1000u);
  EXPECT_NEAR(static_cast<double>(rep.color_cells), static_cast<double>(rep.mosaic_cells),
              0.01 * static_cast<double>(rep.mosaic_cells));
  const cv::Mat img = cv::imread(opt.color_png, cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  // The image spans the mosaic's cells at 2 px each, north up: find the
  // rows of the y = 0 edge from the colours themselves, and check every
  // pixel is red, green or the unknown grey, with both halves on their sides.
  int red_above = 0, green_below = 0, wrong = 0;
  for (int r = 0; r < img.rows; ++r) {
    for (int c = 0; c < img.cols; ++c) {
      const cv::Vec3b p = img.at<cv::Vec3b>(r, c);
      const bool red = p == cv::Vec3b(kRed.b, kRed.g, kRed.r);
      const bool green = p == cv::Vec3b(kGreen.b, kGreen.g, kGreen.r);
      const bool grey = p == cv::Vec3b(60, 60, 60);
      wrong += !(red || green || grey);
      red_above += red && r < img.rows / 2;
      green_below += green && r >= img.rows / 2;
    }
  }
  EXPECT_EQ(wrong, 0);
  EXPECT_GT(red_above, 2000);  // world +y (red) is image up
  EXPECT_GT(green_below, 2000);
  // A configuration without colour, or a log without it: refused by name.
  r2d::Config depth_only = cfg();
  depth_only.channels.color = "";
  opt.force = true;
  EXPECT_THROW(r2d::export_map(depth_only, dir + "/colour.log", opt), std::runtime_error);
  {
    r2d::LogWriter w(dir + "/depth.log", true);
    r2d::pose_t pose{};
    pose.utime = 1'000'000;
    pose.orientation[0] = 1;
    pose.position[2] = kZ;
    w.write(cfg().channels.pose, 1'000'000, pose);
    w.write(cfg().channels.depth, 1'000'000, depth_frame(v, 1'000'000));
    w.commit();
  }
  try {
    r2d::export_map(cfg(), dir + "/depth.log", opt);
    ADD_FAILURE() << "a log without colour gave a colour PNG";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no colour frame"), std::string::npos) << e.what();
  }
}
