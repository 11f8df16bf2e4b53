// The tip-over scenario as r2d-logtool hazard-check scores it: the rover
// drives along a flank that steepens until the truth breaks the tilt limit
// (tools/sim/scenarios/tip-over.yaml, its last metres), and what r2d said
// about each pose ahead of time is held against the simulator's truth when
// the wheels got there - the independent judge here is the contact solver.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "core/config.hpp"
#include "hazard_check.hpp"
#include "sim/scenario.hpp"
#include "sim/simulator.hpp"
#include "support/subprocess.hpp"
#include "synth_log.hpp"

namespace {

const std::string kConfig = R2D_SOURCE_DIR "/config/r2d-default.yaml";
const std::string kScenario = R2D_SOURCE_DIR "/tools/sim/scenarios/tip-over.yaml";

double deg(double rad) { return rad * 180 / M_PI; }

TEST(HazardCheck, OnASteepeningFlankNoPoseTheTruthBreaksIsCalledSafeAndTheMarginIsKnownAhead) {
  const r2d::Config cfg = r2d::load_config(kConfig);
  r2d::sim::ScenarioSpec s = r2d::sim::load_scenario(kScenario, 1);
  // The scenario's last 5.2 m only (a cross slope of 19-37 deg), depth only,
  // at 2 Hz, driven at 0.2 m/s: what the check needs, in seconds.
  s.start_x = 4.0;
  s.speed = 0.2;
  s.sensors.camera_rate = 2;
  s.sensors.color = false;
  s.sensors.png = false;
  r2d::sim::SimOptions o;
  const std::string dir = r2d::test::make_temp_dir("hazard");
  o.out = dir + "/flank.log";
  o.progress = false;
  r2d::Config sim_cfg = cfg;
  sim_cfg.camera.rate = s.sensors.camera_rate;
  const r2d::sim::SimReport rep = r2d::sim::run_simulation(sim_cfg, s, o);
  ASSERT_GT(rep.truths, 500);

  const r2d::HazardCheck h = r2d::check_hazards(sim_cfg, nullptr, o.out, {});
  EXPECT_EQ(h.queries_refused, 0);
  // One query per refresh, at traversability.refresh_rate over the log.
  EXPECT_NEAR(static_cast<double>(h.refreshes), rep.sim_seconds * cfg.traversability.refresh_rate,
              2.0);
  // The scenario does what it says: the truth breaks the tilt limit and
  // comes within a few degrees of the 10 deg margin.
  ASSERT_GT(h.broken_states, 100);
  EXPECT_GT(h.broken_by[0], 100);
  EXPECT_LT(deg(h.worst_truth_margin), 13.0);
  ASSERT_GE(h.first_broken, 0);
  std::printf(
      "first broken %.2f m along, unsafe from %.2f / always %.2f m ahead; margin 1-2 m: "
      "RMSE %.2f bias %.2f deg; worst truth margin %.1f deg\n",
      h.first_broken_at, h.first_unsafe_ahead, h.always_unsafe_ahead, deg(h.bins[1].margin_rmse),
      deg(h.bins[1].margin_bias), deg(h.worst_truth_margin));
  // Never safe where the truth broke a limit, at any distance ahead.
  EXPECT_EQ(h.safe_on_broken, 0);
  for (const auto& b : h.bins) EXPECT_EQ(b.safe_on_broken, 0);
  // The first stretch that breaks was called unsafe well before the wheels
  // got there, and by every refresh from some distance on.
  EXPECT_GE(h.first_unsafe_ahead, 1.5);
  EXPECT_GE(h.always_unsafe_ahead, 1.0);
  // The margin predicted 1-3 m ahead against the truth's when the wheels
  // got there (DEM-Kin's roll as an arcsine put it 6 deg off here).
  for (int b : {1, 2}) {
    const r2d::HazardCheck::Bin& n = h.bins[static_cast<size_t>(b)];
    ASSERT_GT(n.known, 100) << b;
    EXPECT_LT(deg(n.margin_rmse), 3.0) << b;
    EXPECT_LT(std::fabs(deg(n.margin_bias)), 2.5) << b;
    EXPECT_LT(deg(n.angle_rmse[0]), 3.0) << b;  // roll, what the flank moves
  }
}

TEST(HazardCheck, ALogWithoutTruthIsRefusedAndSaysWhy) {
  const r2d::Config cfg = r2d::load_config(kConfig);
  const std::string dir = r2d::test::make_temp_dir("hazard");
  r2d::SynthOptions o;
  o.duration_s = 2;
  r2d::write_synthetic_log(cfg, o, dir + "/synth.log", false);
  try {
    r2d::check_hazards(cfg, nullptr, dir + "/synth.log", {});
    ADD_FAILURE() << "a log without truth was scored";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no simulator truth"), std::string::npos) << e.what();
  }
  EXPECT_THROW(r2d::check_hazards(cfg, nullptr, dir + "/missing.log", {}), std::runtime_error);
}

}  // namespace
