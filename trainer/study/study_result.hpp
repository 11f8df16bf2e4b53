// What a study measured, between computing it (study.cpp) and writing it
// (study_report.cpp).
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "core/r2d_tte.hpp"
#include "learn/kernel_learning.hpp"
#include "learn/tree_learner.hpp"
#include "study/study.hpp"
#include "study/study_score.hpp"

namespace r2d {

struct StudyLogInfo {
  std::string path;
  long long bytes = 0;
  std::string fnv1a64;  // of the whole file
  long long states = 0;
  long long colored = 0;  // of them, with colour under the rover (appearance descriptors)
  bool has_truth = false;
};

struct StudyRowResult {
  StudyRow row;
  R2dModel model;
  R2dFitReport fit;
  InputSelectionReport selection;    // with select=on
  std::vector<uint8_t> input_mask;   // outputs x inputs (empty: all)
  std::vector<std::string> dropped;  // inputs held constant (the row's and select=union's)
  CalibrationReport calibration;
  long long states = 0, unique = 0, deformed = 0;
  std::array<double, kR2dOutputs> noise_floor{};  // normalised
  double seconds = 0;
  bool shared_fit = false;  // re-calibrated from an earlier row's fit
  // >= 0: a derived row, the row experience_base conditioned on experience
  // from states driven this many metres before each state.
  double experience_horizon = -1;
  size_t experience_base = 0;
  // >= 0: a derived row, experience_base conditioned on the appearance
  // experience of states driven this many metres before each state.
  double appearance_horizon = -1;
  // The reference learner's row (learner=trees): its trees, and how many
  // rounds each output's held-out folds chose.
  std::shared_ptr<TreeModel> trees;
  TreeFitReport tree_report;
};

// A planted bogie signal on one held-out log: how much of it a row missed.
struct PlantScore {
  std::string log, row;
  long long n = 0;         // held-out states where it is planted
  double planted_rms = 0;  // degrees
  Interval left;           // RMS(correction - planted) / RMS(planted); 0: all of it recovered
};

// The appearance experience on one held-out log by how far the rover had
// driven there: the states whose path from the log's start falls in
// [metres, until), predicted by the reference row alone and conditioned on
// the appearance experience of the states driven before them (from an
// empty store at the log's start, as onboard). Ratios to Kin-GP-VE [95 %]
// against the experienced angles, per ground (by the truth: 0 rigid, 1
// deformable) and angle, both on the same states and blocks.
struct DrivenPoint {
  double metres = 0, until = 0;
  std::array<long long, 2> n{};
  size_t blocks = 0;
  std::array<std::array<Interval, kNumAngles>, 2> vs_kin{}, base_vs_kin{};
  std::array<std::array<double, kNumAngles>, 2> cover1{};
};
struct AppearanceCurve {
  std::string log;
  double path_metres = 0;  // the log's whole path
  long long taken_in = 0;
  std::vector<DrivenPoint> points;
};

// Per input (the paper's), how well it alone ranks the simulator's
// deformation label: AUC of the value and of its magnitude.
// The inputs scored: the extended set's (the paper's first), then the
// appearance descriptors (NaN for a log without colour).
constexpr int kStudyAucInputs = kR2dMaxOnboardInputs + kAppearanceDescriptors;
const char* study_auc_input_name(int d);
struct InputAuc {
  std::string log;
  std::array<double, kStudyAucInputs> signed_auc{}, abs_auc{};
  long long positives = 0, negatives = 0, states = 0;
};

// Per input, the tails the GP sees under plain and under robust scaling.
struct InputTail {
  std::string name;
  double kurtosis_plain = 0, max_plain = 0;    // of (x - mean) / sd
  double kurtosis_robust = 0, max_robust = 0;  // of the robust, squashed, standardised value
};

// Kin-GP-VE against DEM-Kin on one held-out log, rigid ground (degrees).
struct KinVsDem {
  std::string log;
  std::array<double, kNumAngles> rms_diff{}, dem_vs_truth_rigid{}, kin_vs_truth_rigid{};
  long long n = 0;
};

// Where DEM-Kin's rigid-ground error on one held-out log comes from
// (degrees, RMS): `total` at the rover's pose against the rigid truth;
// `model`, DEM-Kin on the true terrain at the true pose against it (the
// kinematic model's part; NAN without the true terrain); `map`, DEM-Kin on
// the rover's map at the true pose against DEM-Kin on the true terrain (the
// map's part; with no true terrain, against the rigid truth: map and model
// together); `pose`, the rover's pose against the true pose on that map.
// Per material under the wheels (-1: all ground).
struct RigidErrorSplit {
  std::string log;
  int material = -1;
  long long n = 0;
  bool has_model = false;
  std::array<double, kNumAngles> total{}, model{}, map{}, pose{};
};

struct ExactVsSparse {
  bool done = false;
  int states = 0;
  double pitc_lml = 0, exact_lml = 0;  // per output value, same hyperparameters and subset
  std::string eval_log;
  std::array<double, kNumAngles> rmse_kin{}, rmse_pitc{}, rmse_exact{};  // degrees
  double seconds = 0;
};

// One sensitivity set: other training and held-out logs (e.g. simulated
// with another attitude error), the reference row fitted on them.
struct SensitivityResult {
  std::string label;
  std::vector<std::string> train_logs, eval_logs;
  std::vector<LogScore> scores;
};

// For the prediction figure: one log's series (reference row).
struct SeriesData {
  std::vector<double> t;
  std::array<std::vector<double>, kNumAngles> exp, truth, kin, r2d, lo, hi;
  std::vector<double> p, label;
};

struct StudyResult {
  std::string config_hash;
  KinGpVeFile kernel;
  KinGpVeLearnReport kernel_report;
  std::vector<StudyLogInfo> train, eval;
  std::vector<StudyRowResult> rows;
  std::vector<LogScore> scores;    // per eval log
  std::vector<SeriesData> series;  // per eval log
  std::vector<InputAuc> input_auc;
  std::vector<InputTail> tails;
  std::vector<KinVsDem> kin_vs_dem;
  std::vector<RigidErrorSplit> rigid_error_split;
  ExactVsSparse exact;
  std::vector<SensitivityResult> sensitivity;
  PlantedFunction planted;                         // kind kNone: no --plant
  std::vector<PlantScore> plant_scores;            // per held-out log x row (bogie plant)
  std::vector<AppearanceCurve> appearance_curves;  // per held-out log, when learnt
  double seconds = 0;
};

// Writes DIR (atomically; refused if it exists unless forced): study.md,
// study.csv (every score cell), deform.csv, study.yaml (the record of the
// command) and the PNG figures.
void write_study(const StudyResult& r, const StudyOptions& o, const Config& cfg);

}  // namespace r2d
