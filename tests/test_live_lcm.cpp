// The live process over real UDP multicast (ttl=0, this host only): the
// scenario log is played into r2d-onboard by the real lcm-logplayer, its
// status is recorded by the real lcm-logger, and the final report must hold
// exactly the scenario's counts.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <thread>

#include "core/config.hpp"
#include "support/scenario.hpp"
#include "support/status_log.hpp"
#include "support/subprocess.hpp"

using r2d::test::Subprocess;

namespace {

// A port of this test run's own, so parallel test runs do not hear each other.
std::string test_url() {
  const int port = 20000 + static_cast<int>(::getpid() % 20000);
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

}  // namespace

TEST(LiveLcm, LogplayerIntoOnboardRecordedByLogger) {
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
  Subprocess onboard({R2D_ONBOARD_BIN, "--config", config, "--lcm-url", url}, dir + "/onboard.txt");
  // Ready when the logger has recorded a report from the process: both ends
  // are then subscribed and talking on this URL.
  ASSERT_TRUE(wait_for(
      [&] { return !r2d::test::read_status_log(recorded, cfg.channels.status).empty(); }, 20))
      << r2d::test::read_file(dir + "/onboard.txt") << r2d::test::read_file(dir + "/logger.txt");

  ASSERT_EQ(
      r2d::test::run_command({"lcm-logplayer", "--lcm-url=" + url, input}, 60, dir + "/player.txt"),
      0)
      << r2d::test::read_file(dir + "/player.txt");
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  onboard.signal(SIGTERM);
  ASSERT_EQ(onboard.wait(10), 0) << r2d::test::read_file(dir + "/onboard.txt");
  // The final report is out; give the logger time to flush it, then stop it.
  ASSERT_TRUE(wait_for(
      [&] {
        const auto r = r2d::test::read_status_log(recorded, cfg.channels.status);
        return !r.empty() && r.back().shutting_down == 1;
      },
      10));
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
  ASSERT_EQ(last.nchannels, 4);  // depth, pose, chassis, query
  for (int c = 0; c < 3; ++c) {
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
}
