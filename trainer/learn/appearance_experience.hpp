// The rover's experience in appearance space (core/experience/
// appearance_memory.hpp), replayed and learnt the way the rover runs it: a
// log's states in order, each taken into the store once the rover has
// driven `horizon` metres past it, each state predicted from what was taken
// in before. The kernel (descriptor scales, length, prior counts, shares)
// is chosen by replaying the training logs one by one, on the residuals of
// states held out of the fit: appearance experience is learnt on each site
// afresh, so it is judged on how it does from an empty store.
#pragma once

#include <array>
#include <limits>
#include <vector>

#include "core/experience/appearance_memory.hpp"
#include "data/log_states.hpp"
#include "data/state_table.hpp"
#include "learn/experience_replay.hpp"

namespace r2d {

struct AppearanceReplayOptions {
  double horizon = 1.0;  // m of path between a state taken in and one predicted
  double threshold = 0.1;
  // States taken in only while the path driven is below this (m): the
  // experience of the first metres of a site, held fixed after.
  double take_until = std::numeric_limits<double>::infinity();
  double spacing = 0.02;  // m of travel (or 0.05 rad of turn) between states taken in
};

// offline: the model's predictions for recs (one log). Returns them
// conditioned on the appearance experience.
std::vector<StatePrediction> replay_with_appearance(const std::vector<ExperienceRecord>& recs,
                                                    const std::vector<StatePrediction>& offline,
                                                    const AppearanceKernel& kernel,
                                                    const AppearanceSpec& spec,
                                                    const AppearanceReplayOptions& o,
                                                    ExperienceReplayStats* stats);

struct AppearanceLearnReport {
  long long states = 0;       // training states with appearance and a held-out residual
  long long conditioned = 0;  // of them, predicted from experience in the chosen replay
  // Per output: the replay's mean squared residual without and with the
  // correction (the share applied), on the conditioned states.
  std::array<double, kExperienceOutputs> mse_before{}, mse_after{};
  std::vector<double> lengths_tried;
};

// recs: the training states (log by log); offline: their predictions held
// out of the fit (valid where there is one). Throws std::runtime_error when
// too few training states have appearance.
AppearanceKernel learn_appearance_kernel(const std::vector<ExperienceRecord>& recs,
                                         const std::vector<StatePrediction>& offline,
                                         const AppearanceSpec& spec,
                                         const AppearanceReplayOptions& o,
                                         AppearanceLearnReport* report);

}  // namespace r2d
