// The live process over real UDP multicast (ttl=0, this host only): the
// scenario log is played into r2d-onboard by the real lcm-logplayer, its
// status is recorded by the real lcm-logger, and the final report must hold
// exactly the scenario's counts.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <memory>
#include <thread>

#include "core/config.hpp"
#include "core/model/r2d_model.hpp"
#include "support/scenario.hpp"
#include "support/small_model.hpp"
#include "support/status_log.hpp"
#include "support/subprocess.hpp"

using r2d::test::Subprocess;

namespace {

// A port of this test run's own, so parallel test runs do not hear each other
// (offset 1: the frames' own provider).
std::string test_url(int offset = 0) {
  const int port = 20000 + static_cast<int>((::getpid() + offset) % 20000);
  return "udpm://239.255.76.67:" + std::to_string(port) + "?ttl=0";
}

bool wait_for(const std::function<bool()>& cond, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    if (cond()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return cond();
}

// frames_apart: depth and colour frames on a provider of their own
// (--image-lcm-url), played there by a second lcm-logplayer that takes only
// their channels while the first takes every other one.
void logplayer_into_onboard_recorded_by_logger(bool frames_apart) {
  const std::string dir = r2d::test::make_temp_dir("live");
  const std::string config = r2d::test::write_test_config(dir, 0.2);
  const r2d::Config cfg = r2d::load_config(config);
  const auto msgs = r2d::test::make_scenario(cfg);
  const std::string input = dir + "/in.log", recorded = dir + "/status.log";
  r2d::test::write_scenario_log(msgs, input);
  const std::string url = test_url();

  // Debian's lcm-logger 1.3.1 lists -l in its help but accepts only --lcm-url=.
  Subprocess logger({"lcm-logger", "--lcm-url=" + url, "-c", cfg.channels.status,
                     "--flush-interval=20", "-q", "-f", recorded},
                    dir + "/logger.txt");
  const std::string frames_url = test_url(1);
  std::vector<std::string> args = {R2D_ONBOARD_BIN, "--config", config, "--lcm-url", url};
  if (frames_apart) args.insert(args.end(), {"--image-lcm-url", frames_url});
  Subprocess onboard(args, dir + "/onboard.txt");
  // Ready when the logger has recorded a report from the process: both ends
  // are then subscribed and talking on this URL.
  ASSERT_TRUE(wait_for(
      [&] { return !r2d::test::read_status_log(recorded, cfg.channels.status).empty(); }, 20))
      << r2d::test::read_file(dir + "/onboard.txt") << r2d::test::read_file(dir + "/logger.txt");

  // lcm-logplayer's -e is an LCM channel pattern: anchored, GLib syntax.
  const std::string frames = "(" + cfg.channels.depth + "|" + cfg.channels.color + ")";
  std::unique_ptr<Subprocess> frames_player;
  if (frames_apart)
    frames_player = std::make_unique<Subprocess>(
        std::vector<std::string>{"lcm-logplayer", "--lcm-url=" + frames_url, "-e", frames, input},
        dir + "/frames-player.txt");
  const std::vector<std::string> rest =
      frames_apart ? std::vector<std::string>{"-e", "(?!" + frames + "$).*"}
                   : std::vector<std::string>{};
  std::vector<std::string> player = {"lcm-logplayer", "--lcm-url=" + url};
  player.insert(player.end(), rest.begin(), rest.end());
  player.push_back(input);
  ASSERT_EQ(r2d::test::run_command(player, 60, dir + "/player.txt"), 0)
      << r2d::test::read_file(dir + "/player.txt");
  if (frames_player) {
    ASSERT_EQ(frames_player->wait(60), 0) << r2d::test::read_file(dir + "/frames-player.txt");
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  onboard.signal(SIGTERM);
  ASSERT_EQ(onboard.wait(10), 0) << r2d::test::read_file(dir + "/onboard.txt");
  // The final report is out. lcm-logger writes what it receives at once but
  // flushes its file only when a message comes --flush-interval after the
  // last flush: a final report 20 ms behind a periodic one stays in its
  // buffer (it made this test fail one run in ten, more under load). A
  // clean stop flushes it; give the datagram time to arrive first.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  logger.signal(SIGINT);
  EXPECT_EQ(logger.wait(10), 0);
  int bad = -1;
  const auto reports = r2d::test::read_status_log(recorded, cfg.channels.status, &bad);
  EXPECT_EQ(bad, 0);
  ASSERT_GE(reports.size(), 2u);
  const r2d::status_t& last = reports.back();
  EXPECT_EQ(last.shutting_down, 1);
  EXPECT_EQ(last.mode, r2d::status_t::MODE_LIVE);
  const auto e = r2d::test::expected_counts(cfg, msgs);
  ASSERT_EQ(last.nchannels, 5);  // depth, pose, chassis, query, color
  for (int c = 0; c < r2d::test::kScenarioChannels; ++c) {
    SCOPED_TRACE(last.channels[c].channel);
    EXPECT_EQ(last.channels[c].received, e[c].received);
    EXPECT_EQ(last.channels[c].accepted, e[c].accepted);
    for (int r = 0; r < r2d::kNumReasons; ++r) {
      EXPECT_EQ(last.channels[c].rejected[r], e[c].rejected[r])
          << r2d::reason_name(static_cast<r2d::Reason>(r));
    }
  }
  // Periodic reports at ~5 Hz while the process ran.
  for (size_t i = 1; i < reports.size(); ++i) EXPECT_GT(reports[i].utime, reports[i - 1].utime);
  // Each rejection reason was logged once, not once per message.
  const std::string said = r2d::test::read_file(dir + "/onboard.txt");
  EXPECT_NE(said.find("rejected R2D_DEPTH message: decode_failed"), std::string::npos) << said;
  EXPECT_NE(said.find(frames_apart ? "on " + frames_url : "on the same URL"), std::string::npos)
      << said;
}

}  // namespace

TEST(LiveLcm, LogplayerIntoOnboardRecordedByLogger) {
  logplayer_into_onboard_recorded_by_logger(false);
}

// The same scenario with the frames on their own provider gives the same
// counts, reason by reason.
TEST(LiveLcm, FramesOnTheirOwnProviderFromASecondLogplayer) {
  logplayer_into_onboard_recorded_by_logger(true);
}

// A model directory replaced on disk (as r2d-train fit --force does: one
// atomic exchange) while r2d-onboard runs: the process keeps the model it
// loaded until it is restarted, and then loads the new one.
TEST(LiveLcm, ModelDirectoryReplacedWhileRunningKeepsTheLoadedModel) {
  const std::string dir = r2d::test::make_temp_dir("live-model");
  const std::string config = r2d::test::write_test_config(dir, 0.2);
  const r2d::Config cfg = r2d::load_config(config);
  const std::string model = dir + "/model";
  r2d::R2dModel a = r2d::test::small_model(1, cfg, 12, r2d::R2dInputSet::kPaper, true);
  r2d::write_r2d_model(model, &a, cfg, false);
  const std::string id_a = r2d::load_r2d_model(model, cfg).id;
  const std::string url = test_url(), recorded = dir + "/status.log";

  Subprocess logger({"lcm-logger", "--lcm-url=" + url, "-c", cfg.channels.status,
                     "--flush-interval=20", "-q", "-f", recorded},
                    dir + "/logger.txt");
  auto last_model_id = [&] {
    const auto r = r2d::test::read_status_log(recorded, cfg.channels.status);
    return r.empty() ? std::string("(none)") : r.back().model_id;
  };
  auto reports = [&] { return r2d::test::read_status_log(recorded, cfg.channels.status).size(); };
  {
    Subprocess onboard(
        {R2D_ONBOARD_BIN, "--config", config, "--lcm-url", url, "--model", model, "--quiet"},
        dir + "/onboard.txt");
    ASSERT_TRUE(wait_for([&] { return last_model_id() == id_a; }, 20))
        << last_model_id() << " " << r2d::test::read_file(dir + "/onboard.txt");
    r2d::R2dModel b = r2d::test::small_model(2, cfg, 12, r2d::R2dInputSet::kPaper, true);
    r2d::write_r2d_model(model, &b, cfg, true);
    ASSERT_NE(r2d::load_r2d_model(model, cfg).id, id_a);
    // Then the directory goes away altogether for a moment.
    std::filesystem::rename(model, model + ".away");
    const size_t seen = reports();
    ASSERT_TRUE(wait_for([&] { return reports() >= seen + 5; }, 10));
    EXPECT_TRUE(onboard.running());
    EXPECT_EQ(last_model_id(), id_a);
    std::filesystem::rename(model + ".away", model);
    onboard.signal(SIGTERM);
    ASSERT_EQ(onboard.wait(10), 0) << r2d::test::read_file(dir + "/onboard.txt");
  }
  // Restarted, it loads what the directory now holds.
  const std::string id_b = r2d::load_r2d_model(model, cfg).id;
  Subprocess again(
      {R2D_ONBOARD_BIN, "--config", config, "--lcm-url", url, "--model", model, "--quiet"},
      dir + "/again.txt");
  EXPECT_TRUE(wait_for([&] { return last_model_id() == id_b; }, 20)) << last_model_id();
  again.signal(SIGTERM);
  EXPECT_EQ(again.wait(10), 0);
  logger.signal(SIGINT);
  EXPECT_EQ(logger.wait(10), 0);
}
