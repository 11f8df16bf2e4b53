// The end-to-end report: for each held-out log, the eval table (DEM-Kin,
// Kin-GP-VE, R2D-TTE over rigid and deformable ground), figures like the
// paper's (prediction against experience with the 1 sigma band, RMSE bars,
// the deformation probability against the label) and, from r2d-onboard's
// replay of the same log, maps of predicted roll, pitch and P(deform) over
// the terrain and of the hazard layer's verdicts with the driven path and a
// planner's paths; a Markdown summary links them. The directory is written
// atomically and not replaced without force.
#pragma once

#include <string>
#include <vector>

#include "core/config.hpp"
#include "core/model/r2d_model.hpp"
#include "data/log_states.hpp"
#include "eval/r2d_eval.hpp"

namespace r2d {

struct ReportLog {
  std::string log;          // simulated (or recorded) input log
  std::string onboard_log;  // r2d-onboard's outputs for it ("" = no maps)
  std::string plans;        // a planner's paths on that log (planned_paths.hpp; "" = none)
};

struct ReportResult {
  std::vector<R2dEval> evals;      // one per log
  std::vector<std::string> files;  // written, relative to the directory
};

ReportResult write_report(const Config& cfg, const R2dModel& model, const std::string& model_dir,
                          const std::vector<ReportLog>& logs, const std::string& out_dir,
                          bool force, const Progress& progress);

}  // namespace r2d
