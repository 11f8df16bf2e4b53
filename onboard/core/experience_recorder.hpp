// The rover taking in its own experience: each driven pose is paired with
// the encoders read at the same time, the offline model's prediction for
// that pose is made from the map as it stands (the ground under the wheels
// was seen before they got there), and the residual - experienced minus
// predicted, per angle, and the deformation label minus P(deform) - goes
// into the ExperienceMemory. Only poses the memory would take (spacing) are
// predicted. The onboard process calls it; it knows no transport.
// Allocation-free after construction.
#pragma once

#include <memory>

#include "core/experience/experience_memory.hpp"
#include "core/inputs.hpp"
#include "core/kinematics/rigid_predictor.hpp"
#include "core/mapping/elevation_grid.hpp"
#include "core/r2d_tte.hpp"

namespace r2d {

struct ExperienceRecorderStats {
  long long paired = 0;       // pose + encoder pairs seen
  long long taken_in = 0;     // residuals the memory took
  long long unpredicted = 0;  // pairs whose pose had no offline prediction (unseen ground)
};

class ExperienceRecorder {
 public:
  // The model must hold an experience kernel (has_experience).
  ExperienceRecorder(const Config& cfg, const R2dModel& model, const ExperienceSpec& spec);

  // color (optional): the grid's colour, for a model that takes the
  // appearance descriptors (without it, such a model predicts nothing).
  void on_pose(const PoseSample& p, const ElevationGrid& grid, const ColorGrid* color = nullptr);
  void on_chassis(const ChassisSample& c, const ElevationGrid& grid,
                  const ColorGrid* color = nullptr);

  ExperienceMemory& memory() { return memory_; }
  const ExperienceMemory& memory() const { return memory_; }
  const ExperienceRecorderStats& stats() const { return stats_; }
  size_t bytes() const { return memory_.bytes() + tte_.bytes(); }

 private:
  void try_pair(const ElevationGrid& grid, const ColorGrid* color);

  RigidPredictor predictor_;
  AppearanceDescriptors appearance_;
  R2dTte tte_;
  ExperienceMemory memory_;
  double threshold_;
  PoseSample pose_{};
  ChassisSample chassis_{};
  bool have_pose_ = false, have_chassis_ = false;
  int64_t last_paired_ = 0;
  ExperienceRecorderStats stats_;
  RigidFeatures rf_;
};

}  // namespace r2d
