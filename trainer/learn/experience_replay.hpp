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

// Distance along the rover's own path at each record (m, from the first).
std::vector<double> path_distance(const std::vector<ExperienceRecord>& recs);

// Each log of recs (records come log by log) with its stretch of offline:
// f(run, off), one drive at a time.
template <typename F>
void for_each_log(const std::vector<ExperienceRecord>& recs,
                  const std::vector<StatePrediction>& offline, F&& f) {
  for (size_t b = 0; b < recs.size();) {
    size_t e = b;
    while (e < recs.size() && recs[e].log_index == recs[b].log_index) ++e;
    const std::vector<ExperienceRecord> run(recs.begin() + static_cast<std::ptrdiff_t>(b),
                                            recs.begin() + static_cast<std::ptrdiff_t>(e));
    const std::vector<StatePrediction> off(offline.begin() + static_cast<std::ptrdiff_t>(b),
                                           offline.begin() + static_cast<std::ptrdiff_t>(e));
    f(run, off);
    b = e;
  }
}

// offline: the model's predictions for recs (predict_states); threshold:
// the deformation label's. Returns the conditioned predictions.
std::vector<StatePrediction> replay_with_experience(const std::vector<ExperienceRecord>& recs,
                                                    const std::vector<StatePrediction>& offline,
                                                    const ExperienceKernel& kernel,
                                                    const ExperienceSpec& spec, double side,
                                                    double horizon, double threshold,
                                                    ExperienceReplayStats* stats);

}  // namespace r2d
