// Which inputs each output's correction may depend on, chosen on held-out
// folds before the multi-output GP is fitted.
//
// Why: ARD by the marginal likelihood cannot tell an irrelevant input from a
// relevant one on a few hundred states whose errors are correlated along the
// traverse — any input that tells one stretch of it from another lets the
// likelihood explain the stretch's shared error as signal, and with eight
// inputs a learnable signal of two of them is diluted (the study's planted
// signal: given only its two inputs the GP recovers as much as the trees,
// given all eight about half). The held-out folds are whole logs or areas,
// as the rover meets new ground: an input joins an output's set only if a
// model using it predicts the folds it did not see better.
//
// The rule, per output (greedy forward selection): start from no input (the
// training mean); at each step fit, for each input not yet chosen, an exact
// single-output GP (ridge linear mean plus ARD squared exponential, ML-II) on
// the chosen inputs and that one, without each fold in turn, and score the
// weighted squared error on the fold; take the best input if it lowers the
// pooled held-out error by at least min_gain of the current one and lowers
// it on more than half of the folds; stop otherwise.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/gp/conv_kernel.hpp"

namespace r2d {

struct InputSelectionOptions {
  int max_points = 1000;   // training states the candidate GPs are fitted on
  int max_scored = 3000;   // held-out rows scored per fold (a random subset beyond)
  double min_gain = 0.01;  // share of the held-out error an input must remove
  int max_evals = 60;      // ML-II evaluations per candidate and fold
  double min_length = 0.3, max_length = 20;  // as the main fit's bounds
  unsigned seed = 1;
  int threads = 2;
};

struct OutputSelection {
  std::vector<int> inputs;    // in the order they joined
  std::vector<double> ratio;  // held-out error / the training mean's, after each join
  int next = -1;              // the best input refused (-1: none left)
  double next_ratio = NAN;    // its ratio
  int next_folds = 0;         // folds it improved
};

struct InputSelectionReport {
  std::vector<OutputSelection> outputs;
  int points = 0;  // states the candidates were fitted on
  int folds = 0;
  int candidates = 0;  // models fitted (per fold)
  double seconds = 0;
};

// d: inputs and targets as the GP sees them (normalised); fold: each row's
// fold (0 .. folds - 1); fit_rows: the rows the candidates may be fitted on
// (decorrelated; at most max_points are used). Returns the mask, Q x D,
// [q * D + d] = 1 where output q may depend on input d.
std::vector<uint8_t> select_inputs(const gp::MoData& d, const std::vector<int>& fold, int folds,
                                   const std::vector<int>& fit_rows, const InputSelectionOptions& o,
                                   InputSelectionReport* report,
                                   const std::function<void(const std::string&)>& progress);

// One output's selection as text, each input with the held-out error ratio
// after it joined: "pitch_curv 0.94, pitch 0.81 (next: roll 0.81, better in
// 1 folds)", or "none (next: ...)".
std::string selection_text(const OutputSelection& s, const std::vector<std::string>& input_names);

}  // namespace r2d
