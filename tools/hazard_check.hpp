// What r2d said about a pose before the rover got there, against what the
// simulator's truth says when the wheels are there: a simulated log is
// replayed through the onboard process (in replay mode, as r2d-onboard
// --replay runs it), and after every traversability refresh the poses the
// rover will truly drive over the next `horizon` metres are asked as one
// pose query. Each answer (predicted tip-over margin, its lower bound, the
// verdict) is kept with how far ahead of the rover it was given, and scored
// against the truth's configuration at that pose: its tip-over margin
// (rover.com_xyz, the truth's rocker) and whether it broke a limit (tilt,
// bogies, rocker, tip-over margin; the belly clearance is not in the truth
// and is not judged).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "core/config.hpp"

namespace r2d {

struct R2dModel;

struct HazardCheckOptions {
  double horizon = 4.0;   // m of the rover's true path asked about after each refresh
  double spacing = 0.05;  // m between the poses asked
};

struct HazardCheck {
  long long truth_states = 0, refreshes = 0, answers = 0;
  long long queries_refused = 0;  // refreshes whose query got no answer (0 on a sound log)
  double path_length = 0;         // m, of the truth's path
  // By distance ahead of the rover when the answer was given: [0, 1), [1, 2), ... m.
  static constexpr int kBins = 4;
  struct Bin {
    long long answers = 0;                    // every answer in the bin
    long long known = 0;                      // not unknown (ground seen, pose and map fresh)
    double margin_rmse = 0, margin_bias = 0;  // rad, predicted - truth, over the known
    double margin_sd = 0;                     // rad, mean of the predicted sigma
    // The answers' roll, pitch, bogie left and right against the truth's (rad).
    std::array<double, 4> angle_rmse{}, angle_bias{};
    std::array<double, 4> angle_sd{};       // rad, the answers' mean sigma
    std::array<double, 4> outside_bound{};  // share of the truth outside mean +- the bound
    double below_lower = 0;        // share of the known whose truth margin is below the lower bound
    long long truth_broken = 0;    // known answers at poses where the truth broke a limit
    long long safe_on_broken = 0;  // ... of them judged safe (must be 0)
    long long truth_held = 0;      // known answers where every limit held in the truth
    long long unsafe_on_held = 0;  // ... of them judged unsafe (refusals the truth did not need)
  };
  std::array<Bin, kBins> bins{};
  // The truth's states that broke a limit, by limit (tilt, bogie left,
  // bogie right, rocker, tip-over margin; one state may break several).
  long long broken_states = 0;
  std::array<long long, 5> broken_by{};
  double worst_truth_margin = 0;  // rad
  // The first truth state along the path that broke a limit (-1: none),
  // and of the refreshes that asked about the stretch of broken states that
  // begins there (0.25 m) while the rover was short of it: the farthest
  // short of it at which one answer there said unsafe, and the distance
  // from which every refresh did (NAN: none did).
  long long first_broken = -1;
  double first_broken_at = 0;  // m along the path
  double first_unsafe_ahead = 0, always_unsafe_ahead = 0;
  long long answers_on_first = 0;  // answers about that stretch
  // Over every state that broke a limit and was asked about: answers safe
  // (all distances), and the median distance of its first unsafe answer.
  long long safe_on_broken = 0;
  double median_first_unsafe_ahead = 0;
};

// Throws std::runtime_error if the log cannot be read or has no truth.
HazardCheck check_hazards(const Config& cfg, const R2dModel* model, const std::string& log,
                          const HazardCheckOptions& opt);

}  // namespace r2d
