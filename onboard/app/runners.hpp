// The two ways r2d-onboard runs: live on an LCM URL, or replaying a log
// in-process into an output log. Both return a process exit code.
#pragma once

#include <string>

#include "core/config.hpp"
#include "core/model/r2d_model.hpp"
#include "io/onboard_process.hpp"

namespace r2d {

struct LiveOptions {
  std::string lcm_url;
  std::string image_lcm_url;  // depth and colour frames' provider ("" or lcm_url: the same one)
  bool quiet = false;
  const R2dModel* model = nullptr;  // null: rigid predictions only
};

struct ReplayOptions {
  std::string input_log;
  std::string output_log;
  bool force = false;
  bool quiet = false;
  const R2dModel* model = nullptr;
};

// Every buffer is allocated when the process is built; a configuration
// (or model) that needs more than onboard.memory_budget_mb is refused
// before any input is handled, with the numbers.
inline bool within_memory_budget(const OnboardProcess& proc, const Config& cfg) {
  const double need = static_cast<double>(proc.preallocated_bytes()) / (1024.0 * 1024.0);
  if (need <= cfg.onboard.memory_budget_mb) return true;
  std::fprintf(stderr,
               "r2d-onboard: this configuration needs %.1f MB of buffers, over "
               "onboard.memory_budget_mb = %d; "
               "refusing to start\n",
               need, cfg.onboard.memory_budget_mb);
  return false;
}

int run_live(const Config& cfg, const LiveOptions& opt);
int run_replay(const Config& cfg, const ReplayOptions& opt);

}  // namespace r2d
