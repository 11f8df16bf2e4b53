// Simulator physics and sensors against independent truth: Bekker's law
// properties, terrain persistence, analytic depth of a known plane, file
// formats, mesh import and the route geometry.
#include <gtest/gtest.h>

#include <cmath>

#include "core/camera_model.hpp"
#include "core/config.hpp"
#include "core/rocker_bogie.hpp"
#include "sim/deformation.hpp"
#include "sim/depth_renderer.hpp"
#include "sim/mesh_import.hpp"
#include "sim/route.hpp"
#include "sim/scenario.hpp"
#include "sim/terrain.hpp"
#include "sim/terrain_gen.hpp"
#include "sim/terrain_io.hpp"
#include "support/default_config.hpp"
#include "support/flat_world.hpp"
#include "support/subprocess.hpp"

using namespace r2d::sim;

namespace {

constexpr auto& cfg = r2d::test::default_config;
using r2d::test::flat_world;
using r2d::test::noiseless_sensor;

WheelLoad load_at(double x, double y, double n) {
  return WheelLoad{Eigen::Vector3d(x, y, 0), Eigen::Vector2d(1, 0), n};
}

}  // namespace

TEST(Bekker, SinkageGrowsWithLoadAndSoftness) {
  const SoilModel m;
  double prev = 0;
  for (double w : {5.0, 20.0, 40.0, 80.0, 160.0}) {
    const double z = bekker_sinkage(m.loose_sand, w, 0.06, 0.05, 1.0);
    EXPECT_GT(z, prev) << w;
    prev = z;
  }
  prev = 0;
  for (double s : {0.5, 1.0, 2.0, 4.0}) {
    const double z = bekker_sinkage(m.loose_sand, 40, 0.06, 0.05, s);
    EXPECT_GT(z, prev) << s;
    prev = z;
  }
  EXPECT_EQ(bekker_sinkage(m.loose_sand, 0, 0.06, 0.05, 1), 0.0);
  // Sand gives more than compact soil, and the figure is of the right order
  // for a 25 kg rover's wheel (a few cm in dry sand, millimetres in soil).
  const double sand = bekker_sinkage(m.loose_sand, 41, 0.06, 0.05, 1);
  const double soil = bekker_sinkage(m.compact_soil, 41, 0.06, 0.05, 1);
  EXPECT_GT(sand, soil);
  EXPECT_GT(sand, 0.01);
  EXPECT_LT(sand, 0.05);
  EXPECT_GT(soil, 0.001);
  EXPECT_LT(soil, 0.01);
  // The closed form solved the other way: p(z) at the sinkage balances W.
  // Bekker: W = b (k_c/b + k_phi) sqrt(D) z^(n+1/2) (3-n)/3.
  const BekkerParams& p = m.loose_sand;
  const double z = sand, b = 0.05, d = 0.12;
  const double w =
      b * (p.k_c / b + p.k_phi) * std::sqrt(d) * std::pow(z, p.n + 0.5) * (3 - p.n) / 3;
  EXPECT_NEAR(w, 41.0, 1e-6 * 41.0);
}

TEST(Deformer, BedrockNeverGivesWay) {
  Terrain t = flat_world(Material::kBedrock);
  Deformer d(SoilModel{}, 0.06, 0.05);
  EXPECT_EQ(d.apply(t, load_at(0, 0, 200)), 0.0);
  EXPECT_EQ(t.height(0, 0), 0.0);
}

TEST(Deformer, SoilSinksByBekkerAndRemembersIt) {
  for (Material m : {Material::kCompactSoil, Material::kLooseSand}) {
    Terrain t = flat_world(m);
    Deformer d(SoilModel{}, 0.06, 0.05);
    const SoilModel sm;
    const BekkerParams& p = m == Material::kLooseSand ? sm.loose_sand : sm.compact_soil;
    const double expect = bekker_sinkage(p, 40, 0.06, 0.05, 1.0);
    const double got = d.apply(t, load_at(0, 0, 40));
    EXPECT_NEAR(got, expect, 1e-5) << material_name(m);
    EXPECT_NEAR(t.height(0, 0), -expect, 1e-5);
    // Persistence: the same load again adds nothing; a heavier one adds the
    // difference only.
    EXPECT_NEAR(d.apply(t, load_at(0, 0, 40)), 0.0, 1e-9);
    const double heavier = bekker_sinkage(p, 80, 0.06, 0.05, 1.0);
    EXPECT_NEAR(d.apply(t, load_at(0, 0, 80)), heavier - expect, 1e-5);
    // Away from the wheel nothing sank.
    EXPECT_NEAR(t.height(0.5, 0.5), 0.0, 1e-9);
    if (m == Material::kLooseSand) {
      EXPECT_GT(t.height(0, 0.045), 0.0);  // berm beside the rut
    }
  }
}

TEST(Deformer, StableRocksStayLooseRocksMoveDeterministically) {
  auto world = [](bool loose) {
    Terrain t = flat_world(Material::kCompactSoil);
    Rock r;
    r.rx = r.ry = 0.08;
    r.height = 0.06;
    r.loose = loose;
    r.mobility = loose ? 1.0 : 0.0;
    r.seed = 42;
    t.add_rock(r);
    t.rebuild_surface();
    return t;
  };
  Deformer d(SoilModel{}, 0.06, 0.05);
  Terrain stable = world(false);
  const double h0 = stable.height(0, 0);
  EXPECT_NEAR(h0, 0.06, 1e-6);
  EXPECT_EQ(stable.material_at(0, 0), Material::kStableRock);
  EXPECT_EQ(d.apply(stable, load_at(0, 0, 80)), 0.0);
  EXPECT_EQ(stable.height(0, 0), h0);

  Terrain a = world(true), b = world(true);
  EXPECT_EQ(a.material_at(0, 0), Material::kUnstableRock);
  const double da = d.apply(a, load_at(0, 0, 40));
  EXPECT_GT(da, 0.005);  // settled and shifted under the wheel
  EXPECT_EQ(d.apply(b, load_at(0, 0, 40)), da);
  EXPECT_EQ(a.rocks()[0].x, b.rocks()[0].x);
  EXPECT_GT(a.rocks()[0].x, 0.0);  // pushed along the travel direction (+x)
  // Mobility is used up: repeated loading converges.
  double last = 1;
  for (int k = 0; k < 12; ++k) last = d.apply(a, load_at(a.rocks()[0].x, 0, 40));
  EXPECT_LT(last, 1e-3);
}

TEST(DepthRenderer, KnownPlaneMatchesAnalyticDepth) {
  // Ground plane z = 0; camera from the config on a body 0.25 m up, rolled
  // and pitched a little so no symmetry hides an error.
  Terrain t = flat_world(Material::kBedrock, 14.0, 0.01);
  const SensorSpec clean = noiseless_sensor();
  DepthRenderer r(cfg().camera, clean, 2);
  r.update_surface(t.surface());
  Eigen::Isometry3d body = Eigen::Isometry3d::Identity();
  body.linear() = r2d::body_to_world(r2d::Attitude{0.05, -0.03, 0.4});
  body.translation() = Eigen::Vector3d(0.1, -0.2, 0.25);
  const Eigen::Isometry3d cam = body * r2d::optical_to_body(cfg().camera);
  std::vector<float> depth, cosi;
  r.render_true(cam, &depth, &cosi);
  const auto& c = cfg().camera;
  int in_range = 0, matched = 0;
  double worst = 0;
  for (int v = 0; v < c.height; ++v) {
    for (int u = 0; u < c.width; ++u) {
      const Eigen::Vector3d d = cam.linear() * r2d::optical_ray(u, v, c.fx, c.fy, c.cx, c.cy);
      const double z = d.z() < 0 ? -cam.translation().z() / d.z() : -1;
      if (z < c.min_range || z > c.max_range) continue;
      ++in_range;
      const double got = depth[static_cast<size_t>(v) * c.width + u];
      if (got <= 0) continue;
      ++matched;
      worst = std::max(worst, std::fabs(got - z));
    }
  }
  EXPECT_GT(in_range, 100000);
  EXPECT_GE(matched, in_range - in_range / 1000);
  EXPECT_LT(worst, 1e-3);

  // With the sensor model: residuals follow sigma = k Z^2 (plus disparity
  // quantisation), within 25 %, at 1.0-1.5 m.
  SensorSpec noisy;
  DepthRenderer rn(cfg().camera, noisy, 2);
  rn.update_surface(t.surface());
  std::vector<uint16_t> counts;
  rn.render(cam, 7, &counts);
  double sum2 = 0, model2 = 0;
  int n = 0, dropped = 0, eligible = 0;
  for (size_t k = 0; k < counts.size(); ++k) {
    const double z = depth[k];
    if (z < 1.0 || z > 1.5) continue;
    ++eligible;
    if (counts[k] == 0) {
      ++dropped;
      continue;
    }
    const double e = counts[k] * c.metres_per_unit - z;
    const double step = z * z * noisy.disparity_step / noisy.disparity_fb;
    sum2 += e * e;
    model2 += std::pow(noisy.depth_noise_k * z * z, 2) + step * step / 12 +
              c.metres_per_unit * c.metres_per_unit / 12;
    ++n;
  }
  ASSERT_GT(n, 10000);
  EXPECT_NEAR(std::sqrt(sum2 / n), std::sqrt(model2 / n), 0.25 * std::sqrt(model2 / n));
  EXPECT_LT(dropped, eligible / 50);  // a flat floor at 1 m: few dropouts
}

TEST(DepthRenderer, NearerSurfaceOccludesWhatIsBehind) {
  Terrain t = flat_world(Material::kBedrock, 10.0, 0.01);
  // A 30 cm wall across the view, 2 m ahead.
  for (int j = 0; j < t.spec().ny; ++j) {
    for (int i = 0; i < t.spec().nx; ++i) {
      if (std::fabs(t.spec().x_of(i) - 2.0) < 0.05) t.ground().at(i, j) = 0.3f;
    }
  }
  t.rebuild_surface();
  const SensorSpec clean = noiseless_sensor();
  DepthRenderer r(cfg().camera, clean, 1);
  r.update_surface(t.surface());
  Eigen::Isometry3d body = Eigen::Isometry3d::Identity();
  body.translation() = Eigen::Vector3d(0, 0, 0.2);
  const Eigen::Isometry3d cam = body * r2d::optical_to_body(cfg().camera);
  std::vector<float> depth, cosi;
  r.render_true(cam, &depth, &cosi);
  // A hit beyond the wall is only possible along a ray that clears the
  // wall's top; and some rays do end on the wall.
  const auto& c = cfg().camera;
  int on_wall = 0, beyond = 0;
  const Eigen::Vector3d o = cam.translation();
  for (int v = 0; v < c.height; ++v) {
    for (int u = 0; u < c.width; ++u) {
      const float z = depth[static_cast<size_t>(v) * c.width + u];
      if (z <= 0) continue;
      const Eigen::Vector3d p = cam * (z * r2d::optical_ray(u, v, c.fx, c.fy, c.cx, c.cy));
      if (std::fabs(p.x() - 2.0) <= 0.051) ++on_wall;
      if (p.x() <= 2.051) continue;
      ++beyond;
      for (double xw : {1.95, 2.05}) {
        const double s = (xw - o.x()) / (p.x() - o.x());
        EXPECT_GE(o.z() + s * (p.z() - o.z()), 0.3 - 2e-3) << u << "," << v;
      }
    }
  }
  EXPECT_GT(on_wall, 5000);
  EXPECT_GT(beyond, 1000);
}

TEST(TerrainFile, RoundTripAndRefusals) {
  Terrain t = flat_world(Material::kLooseSand, 1.0, 0.02);
  t.ground().at(3, 4) = 0.123f;
  t.rebuild_surface();
  const std::string dir = r2d::test::make_temp_dir("terrain");
  const std::string p = dir + "/t.r2dterrain";
  save_terrain(snapshot_of(t), p, false);
  const TerrainSnapshot s = load_terrain(p);
  EXPECT_EQ(s.spec.nx, t.spec().nx);
  EXPECT_EQ(s.height, t.surface().data());
  EXPECT_EQ(s.material[0], static_cast<uint8_t>(Material::kLooseSand));
  EXPECT_THROW(save_terrain(snapshot_of(t), p, false), std::runtime_error);
  std::string bytes = r2d::test::read_file(p);
  r2d::test::write_file(dir + "/short", bytes.substr(0, bytes.size() - 9));
  EXPECT_THROW(load_terrain(dir + "/short"), std::runtime_error);
  bytes[100] ^= 1;
  r2d::test::write_file(dir + "/flip", bytes);
  try {
    load_terrain(dir + "/flip");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("checksum"), std::string::npos);
  }
}

TEST(MeshImport, PyramidRasterisesToItsAnalyticHeights) {
  // A square pyramid, 2 m base from (0,0) to (2,2), apex 0.5 m at (1,1).
  const std::string dir = r2d::test::make_temp_dir("mesh");
  const std::string obj = dir + "/pyramid.obj";
  r2d::test::write_file(obj,
                        "v 0 0 0\nv 2 0 0\nv 2 2 0\nv 0 2 0\nv 1 1 0.5\n"
                        "f 1 2 5\nf 2 3 5\nf 3 4 5\nf 4 1 5\n");
  GridSpec g;
  g.resolution = 0.05;
  g.nx = g.ny = 61;
  g.origin_x = g.origin_y = -0.5;
  const MeshRaster m = rasterise_mesh(obj, g, 0.0, 0.0, 0.0);
  EXPECT_EQ(m.triangles, 4u);
  for (int j = 0; j < g.ny; ++j) {
    for (int i = 0; i < g.nx; ++i) {
      const double x = g.x_of(i), y = g.y_of(j);
      const bool inside = x >= 0 && x <= 2 && y >= 0 && y <= 2;
      const size_t c = g.index(i, j);
      if (inside && x > 1e-9 && y > 1e-9 && x < 2 - 1e-9 && y < 2 - 1e-9) {
        ASSERT_TRUE(m.covered[c]) << x << "," << y;
        const double expect = 0.5 * (1.0 - std::max(std::fabs(x - 1), std::fabs(y - 1)));
        EXPECT_NEAR(m.height[c], expect, 1e-5) << x << "," << y;
      }
      if (!inside) {
        EXPECT_FALSE(m.covered[c]);
      }
    }
  }
  EXPECT_THROW(rasterise_mesh(dir + "/missing.obj", g, 0, 0, 0), std::runtime_error);
  // Through a scenario: the mesh becomes the base of the area.
  ScenarioSpec s = preset_scenario("tiny", 1);
  s.areas[0].base_mesh = obj;
  s.areas[0].undulation_amp = 0;
  s.areas[0].rock_density = 0;
  s.areas[0].piles = 0;
  s.areas[0].bedrock_fraction = 0;
  s.areas[0].sand_fraction = 0;
  WorldStats st;
  const auto w = generate_world(s, &st);
  EXPECT_GT(st.mesh_cells, 1000u);
  EXPECT_NEAR(w->ground().height(1.0, 1.0), 0.5, 0.01);
}

// A flank that steepens along x (slope_y_end): the bare ground's rise per
// metre across is slope_y at x0 and slope_y_end at the far edge, linear in
// between (measured by differences across y), and the key survives a round
// trip; without it an area is the plane it was.
TEST(Scenario, AFlankSteepensLinearlyFromSlopeYToSlopeYEnd) {
  ScenarioSpec s = preset_scenario("tiny", 1);
  AreaSpec& a = s.areas[0];
  a.x0 = 0;
  a.y0 = 0;
  a.size_x = 6;
  a.size_y = 4;
  a.undulation_amp = 0;
  a.rock_density = 0;
  a.piles = 0;
  a.bedrock_fraction = 0;
  a.sand_fraction = 0;
  a.slope_y = 0.1;
  a.slope_y_end = 0.7;
  const auto w = generate_world(s, nullptr);
  for (double x : {1.0, 3.0, 5.0}) {
    const double rise = (w->ground().height(x, 2.5) - w->ground().height(x, 1.5)) / 1.0;
    EXPECT_NEAR(rise, 0.1 + 0.6 * x / 6, 0.01) << x;
  }
  const std::string dir = r2d::test::make_temp_dir("flank");
  save_scenario(s, dir + "/flank.yaml");
  EXPECT_DOUBLE_EQ(load_scenario(dir + "/flank.yaml", 1).areas[0].slope_y_end, 0.7);
  a.slope_y_end = std::numeric_limits<double>::quiet_NaN();
  const auto plane = generate_world(s, nullptr);
  EXPECT_NEAR(plane->ground().height(5.0, 2.5) - plane->ground().height(5.0, 1.5), 0.1, 0.01);
  save_scenario(s, dir + "/plane.yaml");
  EXPECT_TRUE(std::isnan(load_scenario(dir + "/plane.yaml", 1).areas[0].slope_y_end));
  EXPECT_EQ(r2d::test::read_file(dir + "/plane.yaml").find("slope_y_end"), std::string::npos);
}

TEST(Scenario, PresetsRoundTripThroughTheFileFormat) {
  const std::string dir = r2d::test::make_temp_dir("scen");
  for (const std::string& name : preset_names()) {
    const ScenarioSpec s = preset_scenario(name, 5);
    ASSERT_FALSE(s.route.empty()) << name;
    save_scenario(s, dir + "/" + name + ".yaml");
    const ScenarioSpec l = load_scenario(dir + "/" + name + ".yaml", s.seed);
    ASSERT_EQ(l.areas.size(), s.areas.size());
    ASSERT_EQ(l.route.size(), s.route.size());
    EXPECT_DOUBLE_EQ(l.areas.back().sand_fraction, s.areas.back().sand_fraction);
    EXPECT_EQ(l.areas.back().piles, s.areas.back().piles);
    EXPECT_EQ(l.areas.back().pile_sites, s.areas.back().pile_sites);
    EXPECT_DOUBLE_EQ(l.route.back().a, s.route.back().a);
    EXPECT_DOUBLE_EQ(l.sensors.camera_rate, s.sensors.camera_rate);
    EXPECT_DOUBLE_EQ(Trajectory(l).duration(), Trajectory(s).duration());
    EXPECT_EQ(l.sensors.color, s.sensors.color) << name;
    EXPECT_EQ(l.appearance.sand, s.appearance.sand) << name;
    EXPECT_DOUBLE_EQ(l.appearance.sun_elevation, s.appearance.sun_elevation) << name;
    EXPECT_DOUBLE_EQ(l.appearance.sun_azimuth, s.appearance.sun_azimuth) << name;
    EXPECT_EQ(l.appearance.confounders, s.appearance.confounders) << name;
  }
  // The held-out new site's sand is another unit than training's.
  EXPECT_NE(preset_scenario("newsite", 1).appearance.sand,
            preset_scenario("train", 1).appearance.sand);
  EXPECT_FALSE(preset_scenario("tiny", 1).sensors.color);
  EXPECT_TRUE(preset_scenario("validate", 1).sensors.color);
  r2d::test::write_file(dir + "/bad-unit.yaml",
                        "%YAML:1.0\n---\nappearance: { sand: basalt }\nareas:\n  - { size_x: 3 "
                        "}\nroute:\n  - { turn: 1 }\n");
  try {
    load_scenario(dir + "/bad-unit.yaml", 1);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("appearance.sand"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("dark_soil"), std::string::npos) << e.what();
  }
  EXPECT_THROW(preset_scenario("nope", 1), std::invalid_argument);
  r2d::test::write_file(dir + "/bad.yaml",
                        "%YAML:1.0\n---\nareas:\n  - { size_x: -3 }\nroute:\n  - { turn: 1 }\n");
  try {
    load_scenario(dir + "/bad.yaml", 1);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("areas[0].size_x"), std::string::npos) << e.what();
  }
}

TEST(Scenario, AGrouseredWheelRoundTripsAndABadOneIsRefused) {
  const std::string dir = r2d::test::make_temp_dir("scen-wheel");
  ScenarioSpec s = preset_scenario("tiny", 1);
  s.wheel = r2d::sim::grousered_wheel(0.06);
  // The source's proportions: 7.5 mm on a 250 mm radius, every 15 degrees.
  EXPECT_EQ(s.wheel.grousers, 24);
  EXPECT_NEAR(s.wheel.grouser_height, 0.0018, 1e-12);
  save_scenario(s, dir + "/g.yaml");
  const ScenarioSpec l = load_scenario(dir + "/g.yaml", 1);
  EXPECT_EQ(l.wheel.grousers, 24);
  EXPECT_DOUBLE_EQ(l.wheel.grouser_height, s.wheel.grouser_height);
  // A smooth wheel writes no wheel section, so older scenario files and
  // their outputs are unchanged.
  save_scenario(preset_scenario("tiny", 1), dir + "/s.yaml");
  EXPECT_EQ(r2d::test::read_file(dir + "/s.yaml").find("wheel"), std::string::npos);
  EXPECT_EQ(load_scenario(dir + "/s.yaml", 1).wheel.grousers, 0);
  for (const char* bad :
       {"{ grousers: 2, grouser_height: 0.002 }", "{ grousers: 24.5, grouser_height: 0.002 }",
        "{ grousers: 24, grouser_height: 0.2 }"}) {
    std::string text = r2d::test::read_file(dir + "/s.yaml");
    text += std::string("wheel: ") + bad + "\n";
    r2d::test::write_file(dir + "/bad-wheel.yaml", text);
    try {
      load_scenario(dir + "/bad-wheel.yaml", 1);
      ADD_FAILURE() << bad;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("wheel."), std::string::npos) << e.what();
    }
  }
}

TEST(Route, LegsFollowTheirGeometry) {
  ScenarioSpec s;
  s.speed = 0.1;
  s.turn_rate = 0.5;
  s.route = {RouteLeg{RouteLeg::kGoto, 1.0, 0.0}, RouteLeg{RouteLeg::kArc, 1.0, M_PI / 2},
             RouteLeg{RouteLeg::kTurn, -M_PI / 2, 0}};
  const Trajectory tr(s);
  EXPECT_NEAR(tr.duration(), 10.0 + (M_PI / 2) / 0.1 + (M_PI / 2) / 0.5, 1e-9);
  const Motion mid = tr.at(5.0);
  EXPECT_NEAR(mid.x, 0.5, 1e-12);
  EXPECT_NEAR(mid.vx, 0.1, 1e-12);
  // End of the quarter arc to the left: (2, 1), heading +y.
  const Motion arc_end = tr.at(10.0 + (M_PI / 2) / 0.1 - 1e-9);
  EXPECT_NEAR(arc_end.x, 2.0, 1e-6);
  EXPECT_NEAR(arc_end.y, 1.0, 1e-6);
  EXPECT_NEAR(arc_end.yaw, M_PI / 2, 1e-6);
  const Motion end = tr.at(1e6);
  EXPECT_TRUE(end.done);
  EXPECT_NEAR(end.yaw, 0.0, 1e-9);
  EXPECT_NEAR(tr.distance(), 1.0 + M_PI / 2, 1e-9);
}
