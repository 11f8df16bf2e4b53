// The rover taking in its own experience: each driven pose is paired with
// the encoders read at the same time, the offline model's prediction for
// that pose is made from the map as it stands (the ground under the wheels
// was seen before they got there), and the residual - experienced minus
// predicted, per angle, and the deformation label minus P(deform) - goes
// into the ExperienceMemory - and, with colour and a model that learnt it,
// into the AppearanceMemory under the appearance of the ground beneath the
// wheels. Only poses the memory would take (spacing) are predicted. The onboard process calls it;
// it knows no transport. Allocation-free after construction.
#pragma once

#include <memory>

#include "core/experience/appearance_memory.hpp"
#include "core/experience/experience_memory.hpp"
#include "core/inputs.hpp"
#include "core/kinematics/rigid_predictor.hpp"
#include "core/mapping/elevation_grid.hpp"
#include "core/r2d_tte.hpp"

namespace r2d {

struct ExperienceRecorderStats {
  long long paired = 0;               // pose + encoder pairs seen
  long long taken_in = 0;             // residuals the memory took
  long long unpredicted = 0;          // pairs whose pose had no offline prediction (unseen ground)
  long long appearance_taken_in = 0;  // residuals the appearance memory took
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

  // The pose or encoder clock stepped back: pairs resume below the old
  // clock's last (a sample of the old clock cannot pair with one of the
  // new: they are further apart than the pairing window). The memory keeps
  // what it took.
  void clock_stepped_back() { last_paired_ = 0; }

  ExperienceMemory& memory() { return memory_; }
  const ExperienceMemory& memory() const { return memory_; }
  // Null unless uses_appearance_experience().
  AppearanceMemory* appearance() { return appearance_memory_.get(); }
  const AppearanceMemory* appearance() const { return appearance_memory_.get(); }
  const ExperienceRecorderStats& stats() const { return stats_; }
  size_t bytes() const {
    return memory_.bytes() + tte_.bytes() + (appearance_memory_ ? appearance_memory_->bytes() : 0);
  }

 private:
  void try_pair(const ElevationGrid& grid, const ColorGrid* color);

  RigidPredictor predictor_;
  AppearanceDescriptors appearance_;
  R2dTte tte_;
  ExperienceMemory memory_;
  std::unique_ptr<AppearanceMemory> appearance_memory_;
  double threshold_;
  PoseSample pose_{};
  ChassisSample chassis_{};
  bool have_pose_ = false, have_chassis_ = false;
  int64_t last_paired_ = 0;
  ExperienceRecorderStats stats_;
  RigidFeatures rf_;
};

}  // namespace r2d
