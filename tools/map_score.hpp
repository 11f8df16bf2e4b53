// The published traversability maps of an r2d-onboard run scored against
// the simulator's truth: for each truth sample, the latest map resting on
// an earlier pose, at the published node nearest the true pose (and the
// heading bin nearest its heading) - what a planner would have been told
// before the rover got there.
#pragma once

#include <array>
#include <string>

#include "core/config.hpp"

namespace r2d {

struct MapScore {
  long long maps = 0;
  // [0] rigid ground, [1] deformable (|rigid - deformed| > 0.1 rad on some angle).
  std::array<long long, 2> states{};
  std::array<std::array<double, 4>, 2> rmse{};        // rad: roll, pitch, bogie left, bogie right
  std::array<std::array<double, 4>, 2> within_1sd{};  // share of |error| <= the map's sigma
  double age_mean = 0, age_max = 0;                   // s, of the maps
  long long refreshes_skipped = 0;                    // the last map's count
};

// maps_log: r2d-onboard's output; truth_log: the simulator log it ran on.
MapScore score_maps(const Config& cfg, const std::string& maps_log, const std::string& truth_log);

}  // namespace r2d
