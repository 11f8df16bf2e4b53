// The two ways r2d-onboard runs: live on an LCM URL, or replaying a log
// in-process into an output log. Both return a process exit code.
#pragma once

#include <string>

#include "core/config.hpp"

namespace r2d {

struct LiveOptions {
  std::string lcm_url;
  bool quiet = false;
};

struct ReplayOptions {
  std::string input_log;
  std::string output_log;
  bool force = false;
  bool quiet = false;
};

int run_live(const Config& cfg, const LiveOptions& opt);
int run_replay(const Config& cfg, const ReplayOptions& opt);

}  // namespace r2d
