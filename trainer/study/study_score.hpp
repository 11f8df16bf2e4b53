// Scoring a study: every method's predictions on the states of one held-out
// log, per split of the states (ground that deformed or held by the
// simulator's truth; the material under the wheels; how far ahead the
// ground was last seen), per angle, against the experienced angles and
// against the simulator's noise-free configuration: RMSE with
// block-bootstrap intervals, reductions against DEM-Kin and Kin-GP-VE with
// paired intervals, 1 sigma / 2 sigma coverage; and the deformation
// probability's AUC (with its interval), Brier score against the base
// rate's, and a reliability diagram.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "core/model/r2d_bounds.hpp"
#include "data/log_states.hpp"
#include "data/state_table.hpp"
#include "eval/bootstrap.hpp"

namespace r2d {

enum class Target : int { kExperienced = 0, kTruth = 1 };
const char* target_name(Target t);

// The splits a state belongs to, one per family. -1: none (e.g. no truth).
struct StateSplit {
  int ground = -1;    // 0 rigid, 1 deformable
  int material = -1;  // wheel_truth_t::MATERIAL_*: unstable rock if any wheel is on one, else
                      // the material under most wheels (ties to the softer)
  int seen = -1;      // 0: 0-1 m, 1: 1-2 m, 2: 2-4 m, 3: beyond 4 m
};
constexpr int kSplitFamilies = 5;  // all, ground, material, last seen from, driven before
// Per state idx[k] of recs: 1 where an earlier state of the same log, at
// least 6 s before, stood within 0.15 m (ground the rover drives again).
std::vector<int> driven_before(const std::vector<ExperienceRecord>& recs,
                               const std::vector<size_t>& idx);
const char* split_family_name(int family);
// The name of split `index` of a family ("rigid", "loose_sand", "1-2 m", ...).
std::string split_name(int family, int index);
int split_count(int family);

StateSplit split_of(const ExperienceRecord& r, bool by_truth, double threshold);

// One method's predictions for the log's records (same order).
struct MethodPredictions {
  std::string name;
  std::vector<Angles> mean, sd;  // sd empty: no sigma (DEM-Kin)
  std::vector<double> p_deform;  // empty: no P(deform)
  // The bounds' multipliers (null: no bounds); rigid: Kin-GP-VE's.
  const R2dBounds* bounds = nullptr;
  bool rigid_bounds = false;
  // The static tip-over margin of each prediction and its sigma (rad;
  // empty: not computed).
  std::vector<double> margin, margin_sd;
};

struct ScoreCell {
  std::string method;
  int family = 0, split = 0, angle = 0;
  Target target = Target::kExperienced;
  long long n = 0;
  size_t blocks = 0;
  Interval rmse;  // degrees
  double p95 = 0;
  Interval vs_kin, vs_dem;  // RMSE ratios, paired (NAN for the method itself)
  double cover1 = NAN, cover2 = NAN;
  // Per bound kind and level (BoundKind, kBoundConfidence): the share of
  // states outside the bound, with its block-bootstrap interval, and the
  // bound's mean half-width (degrees); beside it the mean of 2 sigma.
  std::array<std::array<Interval, kBoundLevels>, kBoundKinds> outside{};
  std::array<std::array<double, kBoundLevels>, kBoundKinds> half_width{};
  double two_sd = NAN;
  bool has_bounds = false;
};

struct ReliabilityBin {
  double lo = 0, hi = 0, mean_p = NAN, observed = NAN;
  long long n = 0;
};

struct DeformScore {
  std::string method;
  bool against_truth = true;  // else the paper's label
  long long positives = 0, negatives = 0;
  Interval auc;
  double brier = NAN, brier_base = NAN;  // base: the log's own base rate, predicted everywhere
  std::vector<ReliabilityBin> bins;
};

struct LogScore {
  std::string log;
  bool has_truth = false;
  long long states = 0, scored = 0;  // records; records every method predicts
  size_t blocks = 0;
  std::vector<ScoreCell> cells;
  // The tip-over margin's cells (angle = kBoundMargin; all and ground
  // splits, against the experienced configuration's margin; its bounds
  // one-sided: outside where the truth is below the lower bound).
  std::vector<ScoreCell> margin_cells;
  std::vector<DeformScore> deform;
};

struct ScoreOptions {
  double block_seconds = 5;
  BootstrapOptions boot;
  int auc_replicates = 200;
  double threshold = 0.1;
};

// methods[0] must be DEM-Kin and methods[1] Kin-GP-VE (the references of
// the ratios); valid[i]: every method predicts record i. exp_margin (rad;
// empty: no margin cells): the experienced configuration's tip-over margin
// of each record, scored against the methods' margins.
LogScore score_log(const std::string& name, const std::vector<ExperienceRecord>& recs,
                   const std::vector<uint8_t>& valid, const std::vector<MethodPredictions>& methods,
                   const ScoreOptions& o, const std::vector<double>& exp_margin = {});
// A cell of the tip-over margin; nullptr if absent.
const ScoreCell* find_margin_cell(const LogScore& s, const std::string& method, int family,
                                  int split);

// A cell by its coordinates; nullptr if absent.
const ScoreCell* find_cell(const LogScore& s, const std::string& method, int family, int split,
                           int angle, Target target);

}  // namespace r2d
