// The rover's own experience, evaluated the way the rover runs it: a log's
// states are replayed in order into an ExperienceMemory (the onboard
// component), and each state's offline prediction is conditioned on the
// states driven at least `horizon` metres of path before it - the
// experience the rover had when that ground was still `horizon` ahead.
#pragma once

#include <vector>

#include "core/experience/experience_memory.hpp"
#include "data/log_states.hpp"
#include "data/state_table.hpp"

namespace r2d {

struct ExperienceReplayStats {
  long long taken_in = 0, conditioned = 0, predicted = 0;
};

// offline: the model's predictions for recs (predict_states); threshold:
// the deformation label's. Returns the conditioned predictions.
std::vector<StatePrediction> replay_with_experience(const std::vector<ExperienceRecord>& recs,
                                                    const std::vector<StatePrediction>& offline,
                                                    const ExperienceKernel& kernel,
                                                    const ExperienceSpec& spec, double side,
                                                    double horizon, double threshold,
                                                    ExperienceReplayStats* stats);

}  // namespace r2d
