#include "experience_recorder.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/experience/experience_residual.hpp"
#include "core/rocker_bogie.hpp"

namespace r2d {

namespace {

constexpr int64_t kPairWindowUs = 25'000;  // pose and encoders within half a 50 Hz period

double side_of(const Config& cfg) { return cfg.map.size_cells * cfg.map.resolution; }

}  // namespace

ExperienceRecorder::ExperienceRecorder(const Config& cfg, const R2dModel& model,
                                       const ExperienceSpec& spec)
    : predictor_(cfg, model.rigid.params),
      appearance_(cfg.rover, cfg.map.resolution, cfg.heading_bins,
                  TerrainDescriptors(cfg.rover, cfg.map.resolution).half_cells()),
      tte_(model),
      memory_(model.experience, spec, side_of(cfg)),
      threshold_(model.deform_threshold) {
  if (!model.has_experience)
    throw std::invalid_argument("the model holds no experience kernel (refit it with folds)");
  if (uses_appearance_experience(cfg, model))
    appearance_memory_ =
        std::make_unique<AppearanceMemory>(model.appearance_experience, appearance_spec(cfg));
}

void ExperienceRecorder::on_pose(const PoseSample& p, const ElevationGrid& grid,
                                 const ColorGrid* color) {
  pose_ = p;
  have_pose_ = true;
  try_pair(grid, color);
}

void ExperienceRecorder::on_chassis(const ChassisSample& c, const ElevationGrid& grid,
                                    const ColorGrid* color) {
  const int8_t both = ChassisSample::kValidBogieLeft | ChassisSample::kValidBogieRight;
  if ((c.valid & both) != both) return;
  chassis_ = c;
  have_chassis_ = true;
  try_pair(grid, color);
}

void ExperienceRecorder::try_pair(const ElevationGrid& grid, const ColorGrid* color) {
  if (!have_pose_ || !have_chassis_) return;
  if (std::llabs(pose_.utime - chassis_.utime) > kPairWindowUs) return;
  const int64_t t = std::max(pose_.utime, chassis_.utime);
  if (t <= last_paired_) return;
  last_paired_ = t;
  ++stats_.paired;
  const Attitude att = attitude_from_quaternion(pose_.orientation[0], pose_.orientation[1],
                                                pose_.orientation[2], pose_.orientation[3]);
  const double x = pose_.position[0], y = pose_.position[1];
  memory_.recenter(x, y);
  if (!memory_.wants(x, y, att.yaw)) return;
  predictor_.at(grid, x, y, att.yaw, &rf_);
  const bool looks = tte_.model().inputs == R2dInputSet::kAppearance || appearance_memory_;
  rf_.appearance_valid = looks && color != nullptr &&
                         appearance_.at(grid, *color, x, y, att.yaw, rf_.appearance.data());
  R2dPrediction p;
  if (!rf_.dem.valid) {
    ++stats_.unpredicted;
    return;
  }
  tte_.predict(rf_, false, &p);
  if (!p.valid) {
    ++stats_.unpredicted;
    return;
  }
  const AngleArray experienced = {att.roll, att.pitch, chassis_.bogie_left, chassis_.bogie_right};
  const std::array<double, kExperienceOutputs> res =
      experience_residual(experienced, p.deform, p.rigid, p.p_deform, threshold_);
  stats_.taken_in += memory_.add(x, y, att.yaw, t, res);
  if (appearance_memory_ && rf_.appearance_valid)
    stats_.appearance_taken_in += appearance_memory_->add(rf_.appearance.data(), t, res);
}

}  // namespace r2d
