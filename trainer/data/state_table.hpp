// Every method's prediction for every experienced state, side by side with
// what was experienced and (for simulated logs) the truth: the one table the
// study scores and `r2d-train export` writes as CSV for a rover team's own
// tools. Columns are documented in the README ("Per-state export").
#pragma once

#include <array>
#include <string>
#include <vector>

#include "core/r2d_tte.hpp"
#include "data/log_states.hpp"

namespace r2d {

struct StatePrediction {
  bool valid = false;  // DEM-Kin found ground and the R2D-TTE features exist
  Angles dem{}, kin{}, kin_sd{}, r2d{}, r2d_sd{};
  double p_deform = 0;
};

// The deformation labels of one state: the paper's (|Kin-GP-VE -
// experienced| > threshold in some angle) and the simulator's (|rigid -
// deformed truth| > threshold; false without truth).
bool paper_label(const ExperienceRecord& r, double threshold);
bool truth_label(const ExperienceRecord& r, double threshold);

// Predictions of one model for each record; without a model (nullptr) the
// R2D-TTE columns repeat Kin-GP-VE's.
std::vector<StatePrediction> predict_states(const std::vector<ExperienceRecord>& recs,
                                            R2dTte* model, const KinGpVeParams& rigid);

// The CSV: a header line of column names, then one row per record.
// `logs` names each record's log_index. Written atomically; refuses to
// replace an existing file unless forced.
void write_state_csv(const std::string& path, const std::vector<ExperienceRecord>& recs,
                     const std::vector<StatePrediction>& pred, const std::vector<std::string>& logs,
                     double threshold, bool force);
std::vector<std::string> state_csv_columns();

}  // namespace r2d
