// r2d-train study: one reproducible command that trains on a set of logs,
// evaluates on held-out logs and writes DIR/study.md with its figures and
// a CSV of every number. Rows are model variants fitted on the same
// training states and scored on the same held-out states: the reference
// ("paper": the paper's inputs with this build's fitting, calibration and
// fallback), the oracle (the paper's inputs plus the simulator's truth
// under the wheels: what is learnable at all), and ablations chosen on the
// command line. DEM-Kin and Kin-GP-VE (one kernel, learnt once) are scored
// beside them. See README "Study".
#pragma once

#include <string>
#include <vector>

#include "core/config.hpp"
#include "core/experience/experience_memory.hpp"
#include "data/log_states.hpp"
#include "data/planted_signal.hpp"
#include "learn/train.hpp"

namespace r2d {

struct StudyRow {
  std::string name;
  std::string spec;  // as given ("latent=1,inducing=32"), empty for the defaults
  TrainSpec train;
};

// "NAME:key=value,key=value" on top of `base`. Keys: latent, inducing,
// opt-points, opt-spacing, min-length, restarts, max-evals, folds,
// inputs (paper|oracle), scaling (robust|std), calibration (on|off),
// fallback (on|off), label (paper|truth), linear (on|off: the linear mean),
// objective (pitc|exact: the likelihood the hyperparameters maximise),
// shrink (robust|pooled: the shares every fold supports, or the pooled fit),
// share-bins (1-3: shares per bin of the GP's confidence; 1: per angle),
// learner (gp|trees: the reference learner on the same rows and folds),
// noise-floor (each output's smallest noise variance, a share of its variance),
// seed (the fit's: its subset, inducing inputs and restarts), tie (outputs|
// none: one smoothing length per latent and input for every output).
// False with a message on error.
// The fit-relevant part of a row: rows with the same key share one GP fit
// (they differ only in calibration).
std::string study_fit_key(const TrainSpec& s);

bool parse_study_row(const std::string& text, const TrainSpec& base, StudyRow* row,
                     std::string* error);

// Other training and held-out logs on which the reference row is fitted
// and scored again (e.g. the same routes simulated with another attitude
// error): "LABEL:TRAIN[,TRAIN...]:EVAL[,EVAL...]".
struct SensitivitySet {
  std::string label;
  std::vector<std::string> train, eval;
};
bool parse_sensitivity(const std::string& text, SensitivitySet* s, std::string* error);

struct StudyOptions {
  std::vector<std::string> train_logs, eval_logs;
  std::string config_path, out_dir;
  std::string command_line;  // recorded verbatim
  bool quick = false, force = false, oracle = true;
  bool trees = true;  // the reference learner's row
  // A known signal (or pure noise) added to every training and held-out
  // state's experienced angles (--plant): does the fit find it?
  PlantSpec plant;
  TrainSpec base;              // the reference row
  std::vector<StudyRow> rows;  // ablations
  double block_seconds = 5;    // bootstrap block length
  int replicates = 1000;       // bootstrap replicates (AUC: a fifth)
  unsigned seed = 1;
  int threads = 2;
  int exact_subset = 3000;  // states of the sparse-vs-exact comparison; 0 skips it
  int stride = 1;
  // Off only to measure what freezing the tracks changes (--no-freeze).
  bool freeze_tracks = true;
  std::vector<SensitivitySet> sensitivity;
  // The rows of the rover's own experience on the extended row: one per
  // horizon (m of path between the experience and the state predicted).
  std::vector<double> experience_horizons = {0.5, 1.0, 1.5, 3.0};
  ExperienceSpec experience;
  // The rover's experience in appearance space on the reference row (when
  // its model learnt it: every log with colour): one row per horizon, and
  // per held-out log its gain by the metres driven there (bins from each
  // figure to the next; the last open).
  std::vector<double> appearance_horizons = {1.0};
  std::vector<double> appearance_metres = {0, 5, 10, 20};
};

// Throws std::runtime_error on unreadable logs or an existing DIR without
// force; prints progress through `progress`.
void run_study(const Config& cfg, const StudyOptions& o, const Progress& progress);

}  // namespace r2d
