// The appearance descriptors against truths found without them: where the
// wheels are (the rover's geometry), which side is which (turning the rover
// round swaps them), and the pooled statistics against a brute force over
// every pixel the cells were given, relative to the whole map's; too little
// colour gives nothing.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <map>
#include <random>
#include <set>
#include <vector>

#include "core/appearance/appearance_descriptors.hpp"
#include "core/kinematics/terrain_descriptors.hpp"
#include "core/rocker_bogie.hpp"
#include "support/default_config.hpp"

namespace {

constexpr auto& cfg = r2d::test::default_config;

struct Pixel {
  double r, g, e;
};
using Cell = std::pair<int64_t, int64_t>;

// n pixels of colour p whose intensity alternates p.e +- d: within the
// cell, a spread of exactly d (n even).
std::vector<Pixel> speckled(const Pixel& p, int n, double d) {
  std::vector<Pixel> px;
  for (int k = 0; k < n; ++k) px.push_back({p.r, p.g, p.e + (k % 2 ? d : -d)});
  return px;
}

// One frame's sums of a cell's pixels.
r2d::ColorSums sums_of(const std::vector<Pixel>& px) {
  r2d::ColorSums s;
  for (const Pixel& p : px) {
    s.n += 1;
    s.r += p.r;
    s.g += p.g;
    s.i += p.e * 0.4;
    s.e += p.e;
    s.rg2 += p.r * p.r + p.g * p.g;
    s.e2 += p.e * p.e;
  }
  return s;
}

// What a set of cells' pixels pool to, from the pixels themselves.
struct Pooled {
  size_t seen = 0;
  double n = 0, r = 0, g = 0, e = 0, texture = 0;
};

struct World {
  r2d::ElevationGrid grid{cfg().map.resolution, 96};
  r2d::ColorGrid color{grid};
  std::map<Cell, std::vector<Pixel>> pixels;
  World() {
    grid.recenter(0, 0);
    color.follow(grid);
  }
  // Every cell's pixels from f (cell -> pixels; none: no colour), one frame.
  void paint(const std::function<std::vector<Pixel>(Cell)>& f) {
    for (int64_t gy = grid.origin_gy(); gy < grid.origin_gy() + grid.size(); ++gy)
      for (int64_t gx = grid.origin_gx(); gx < grid.origin_gx() + grid.size(); ++gx) {
        const std::vector<Pixel> px = f({gx, gy});
        if (px.empty()) continue;
        color.fuse(grid.index(gx, gy), sums_of(px));
        pixels[{gx, gy}] = px;
      }
  }
  template <class Cells>
  Pooled pool(const Cells& cells) const {
    Pooled o;
    double m2 = 0;
    for (const Cell& c : cells) {
      const auto it = pixels.find(c);
      if (it == pixels.end()) continue;
      ++o.seen;
      double cm = 0;
      for (const Pixel& p : it->second) cm += p.e / static_cast<double>(it->second.size());
      for (const Pixel& p : it->second) {
        o.n += 1;
        o.r += p.r;
        o.g += p.g;
        o.e += p.e;
        m2 += (p.e - cm) * (p.e - cm);
      }
    }
    if (o.n > 0) {
      o.r /= o.n;
      o.g /= o.n;
      o.e /= o.n;
      o.texture = std::sqrt(m2 / o.n);
    }
    return o;
  }
  Pooled whole_map() const {
    std::vector<Cell> all;
    for (const auto& [c, px] : pixels) all.push_back(c);
    return pool(all);
  }
};

int chassis_half() {
  return r2d::TerrainDescriptors(cfg().rover, cfg().map.resolution).half_cells();
}

r2d::AppearanceDescriptors descriptors() {
  return r2d::AppearanceDescriptors(cfg().rover, cfg().map.resolution, cfg().heading_bins,
                                    chassis_half());
}

std::vector<Cell> cells_at(const r2d::AppearanceDescriptors& ad, int64_t gx, int64_t gy, int bin,
                           int area) {
  std::vector<Cell> out;
  for (const auto& [dx, dy] : ad.area_cells(bin, area)) out.push_back({gx + dx, gy + dy});
  return out;
}

}  // namespace

// Each side's cells are those under that side's three wheels: within a
// wheel radius (along) and half a wheel width (across) of one of its axles,
// a cell's size of slack for the cells' own extent, at every heading.
TEST(AppearanceDescriptors, EachSidesCellsLieUnderThatSidesWheels) {
  const auto ad = descriptors();
  const r2d::RoverGeometry& g = cfg().rover;
  const double res = cfg().map.resolution;
  const auto axles = r2d::axle_centres_body(g, r2d::Joints{});
  for (int b = 0; b < ad.heading_bins(); ++b) {
    const double yaw = b * 2 * M_PI / ad.heading_bins(), c = std::cos(yaw), s = std::sin(yaw);
    for (int area = 0; area < 2; ++area) {
      const auto& cells = ad.area_cells(b, area);
      ASSERT_GE(cells.size(), 3u) << "bin " << b;
      std::vector<int> wheel_hits(3, 0);
      for (const auto& [dx, dy] : cells) {
        // The cell's centre in the body frame.
        const double wx = dx * res, wy = dy * res;
        const double bx = c * wx + s * wy, by = -s * wx + c * wy;
        bool under = false;
        for (int w = 0; w < 3; ++w) {
          const auto& a = axles[static_cast<size_t>(area * 3 + w)];
          const bool hit = std::fabs(bx - a.x()) <= g.wheel_radius + res &&
                           std::fabs(by - a.y()) <= 0.5 * g.wheel_width + res;
          wheel_hits[static_cast<size_t>(w)] += hit;
          under |= hit;
        }
        EXPECT_TRUE(under) << "bin " << b << " area " << area << " cell " << dx << "," << dy;
        EXPECT_EQ(by > 0, area == r2d::kAreaLeftWheels) << "left is +y in the body frame";
      }
      for (int w = 0; w < 3; ++w) EXPECT_GT(wheel_hits[static_cast<size_t>(w)], 0);
    }
    const int h = chassis_half();
    EXPECT_EQ(ad.area_cells(b, r2d::kAreaChassis).size(),
              static_cast<size_t>((2 * h + 1) * (2 * h + 1)));
  }
}

// Ground that is one colour and grain to the north (+y) and another to the
// south: facing east the left wheels see the north's, facing west the
// south's, each against the whole map's; the chassis window straddles both
// and has no heading.
TEST(AppearanceDescriptors, TurningRoundSwapsTheSides) {
  World w;
  const Pixel north{0.45, 0.33, 1.2}, south{0.38, 0.34, 0.7};
  w.paint(
      [&](Cell c) { return c.second >= 0 ? speckled(north, 20, 0.05) : speckled(south, 60, 0.1); });
  const auto ad = descriptors();
  const Pooled ref = w.whole_map();
  double east[r2d::kAppearanceDescriptors], west[r2d::kAppearanceDescriptors];
  ASSERT_TRUE(ad.at_cell(w.grid, w.color, 0, 0, 0, east));
  ASSERT_TRUE(ad.at_cell(w.grid, w.color, 0, 0, ad.heading_bins() / 2, west));
  EXPECT_NEAR(east[0], north.r - ref.r, 1e-6);
  EXPECT_NEAR(east[1], north.g - ref.g, 1e-6);
  EXPECT_NEAR(east[2], north.e, 1e-6);
  EXPECT_NEAR(east[3], 0.05 / ref.texture, 1e-4);
  EXPECT_NEAR(east[4], south.r - ref.r, 1e-6);
  EXPECT_NEAR(east[6], south.e, 1e-6);
  EXPECT_NEAR(east[7], 0.1 / ref.texture, 1e-4);
  EXPECT_NEAR(west[0], south.r - ref.r, 1e-6);
  EXPECT_NEAR(west[2], south.e, 1e-6);
  EXPECT_NEAR(west[4], north.r - ref.r, 1e-6);
  EXPECT_NEAR(west[6], north.e, 1e-6);
  for (int k = 8; k < 12; ++k) EXPECT_NEAR(east[k], west[k], 1e-9) << "the window has no heading";
  // The same ground under another white balance (every chromaticity
  // shifted alike) describes the same.
  World shifted;
  const Pixel n2{north.r + 0.02, north.g - 0.01, north.e},
      s2{south.r + 0.02, south.g - 0.01, south.e};
  shifted.paint(
      [&](Cell c) { return c.second >= 0 ? speckled(n2, 20, 0.05) : speckled(s2, 60, 0.1); });
  double east2[r2d::kAppearanceDescriptors];
  ASSERT_TRUE(ad.at_cell(shifted.grid, shifted.color, 0, 0, 0, east2));
  for (int k = 0; k < r2d::kAppearanceDescriptors; ++k) EXPECT_NEAR(east2[k], east[k], 1e-6) << k;
}

// Random pixels in every cell: each area's descriptors equal the mean over
// all of its pixels and the root mean square of each pixel's e about its
// own cell's mean, against the same over every pixel of the map, computed
// from the pixels themselves.
TEST(AppearanceDescriptors, EqualABruteForceOverEveryPixel) {
  World w;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  w.paint([&](Cell) {
    std::vector<Pixel> px;
    if (u(rng) < 0.1) return px;  // a tenth of the cells unseen
    const int n = 1 + static_cast<int>(u(rng) * 30);
    const double r0 = 0.3 + 0.2 * u(rng), e0 = 0.5 + u(rng), spread = 0.2 * u(rng);
    for (int k = 0; k < n; ++k)
      px.push_back(
          {r0 + 0.01 * (u(rng) - 0.5), 0.33 + 0.02 * (u(rng) - 0.5), e0 + spread * (u(rng) - 0.5)});
    return px;
  });
  const Pooled ref = w.whole_map();
  const auto ad = descriptors();
  int checked = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const int64_t gx = static_cast<int64_t>(u(rng) * 30) - 15,
                  gy = static_cast<int64_t>(u(rng) * 30) - 15;
    const int bin = static_cast<int>(u(rng) * ad.heading_bins());
    double d[r2d::kAppearanceDescriptors];
    const bool ok = ad.at_cell(w.grid, w.color, gx, gy, bin, d);
    bool want = true;
    for (int area = 0; area < r2d::kAppearanceAreas; ++area) {
      const std::vector<Cell> cells = cells_at(ad, gx, gy, bin, area);
      const Pooled p = w.pool(cells);
      const double share = area == r2d::kAreaChassis ? r2d::AppearanceDescriptors::kMinChassisShare
                                                     : r2d::AppearanceDescriptors::kMinWheelShare;
      if (static_cast<double>(p.seen) < share * static_cast<double>(cells.size())) {
        want = false;
        continue;
      }
      if (!ok) continue;
      const double* o = d + area * r2d::kAppearancePerArea;
      EXPECT_NEAR(o[0], p.r - ref.r, 1e-5);
      EXPECT_NEAR(o[1], p.g - ref.g, 1e-5);
      EXPECT_NEAR(o[2], p.e, 1e-5);
      EXPECT_NEAR(o[3], p.texture / ref.texture, 1e-3);
    }
    EXPECT_EQ(ok, want) << "trial " << trial;
    checked += ok;
  }
  EXPECT_GT(checked, 30);
}

// Colour under fewer than half of a side's wheel cells (or under less than
// the chassis window's share) gives no descriptors, and the output is left
// alone; outside the grid counts as unseen; a map without grain to compare
// with gives none either.
TEST(AppearanceDescriptors, TooLittleColourGivesNothing) {
  const auto ad = descriptors();
  const Pixel soil{0.4, 0.3, 1};
  for (int area = 0; area < r2d::kAppearanceAreas; ++area) {
    World w;
    const auto& cells = ad.area_cells(0, area);
    const double share = area == r2d::kAreaChassis ? r2d::AppearanceDescriptors::kMinChassisShare
                                                   : r2d::AppearanceDescriptors::kMinWheelShare;
    const size_t keep =
        static_cast<size_t>(std::ceil(share * static_cast<double>(cells.size()))) - 1;
    // The chassis window holds the wheels' cells: those stay seen, the
    // others first in line to be hidden.
    std::vector<std::pair<int, int>> order;
    std::set<std::pair<int, int>> wheels;
    if (area == r2d::kAreaChassis)
      for (int a = 0; a < 2; ++a)
        for (const auto& c : ad.area_cells(0, a)) wheels.insert(c);
    for (const auto& c : cells)
      if (wheels.count(c)) order.push_back(c);
    ASSERT_LE(order.size(), keep);
    for (const auto& c : cells)
      if (!wheels.count(c)) order.push_back(c);
    std::set<Cell> hide;
    for (size_t k = keep; k < order.size(); ++k) hide.insert({order[k].first, order[k].second});
    w.paint([&](Cell c) { return hide.count(c) ? std::vector<Pixel>{} : speckled(soil, 10, 0.1); });
    double d[r2d::kAppearanceDescriptors];
    std::fill(d, d + r2d::kAppearanceDescriptors, -7.0);
    EXPECT_FALSE(ad.at_cell(w.grid, w.color, 0, 0, 0, d)) << "area " << area;
    EXPECT_EQ(d[0], -7.0);
    // One more cell seen is enough.
    w.color.fuse(w.grid.index(order[keep].first, order[keep].second),
                 sums_of(speckled(soil, 10, 0.1)));
    EXPECT_TRUE(ad.at_cell(w.grid, w.color, 0, 0, 0, d)) << "area " << area;
  }
  World w;
  w.paint([&](Cell) { return speckled(soil, 10, 0.1); });
  double d[r2d::kAppearanceDescriptors];
  EXPECT_TRUE(ad.at_cell(w.grid, w.color, 0, 0, 3, d));
  // At the grid's edge the window reaches outside: unseen.
  EXPECT_FALSE(ad.at_cell(w.grid, w.color, w.grid.origin_gx() - 1, 0, 3, d));
  // Grain nowhere: nothing to measure texture against.
  World flat;
  flat.paint([&](Cell) { return std::vector<Pixel>(10, soil); });
  EXPECT_FALSE(ad.at_cell(flat.grid, flat.color, 0, 0, 3, d));
}
