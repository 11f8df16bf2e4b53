// The rover's own experience as r2d-onboard runs it: the recorder taking
// in the states the rover drives, the file the experience is saved to at
// shutdown and restored from at start-up, and (live) the copy the refresh
// worker conditions on while the recorder goes on. The process calls it;
// it knows no transport. Allocation-free after construction, except
// restore() and save() (start-up and shutdown).
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "core/config.hpp"
#include "core/experience_recorder.hpp"

namespace r2d {

// The experience layer's shape from the configuration.
ExperienceSpec experience_spec(const Config& cfg);
// Where the appearance experience is saved: beside experience.path.
std::string appearance_path(const Config& cfg);

// What status reports of it.
struct ExperienceReport {
  int64_t states = 0;  // taken in since start-up (or loaded)
  int32_t sites = 0;   // held now
  float age = 0.f;     // s, of the oldest site held (0: none)
};

class RoverExperience {
 public:
  // Null when there is nothing to learn with: no model, a model without an
  // experience kernel, or experience.enabled = 0. with_snapshot: a second
  // memory for a worker thread (live mode).
  static std::unique_ptr<RoverExperience> create(const Config& cfg, const R2dModel* model,
                                                 bool with_snapshot);
  RoverExperience(const Config& cfg, const R2dModel& model, bool with_snapshot);

  void on_pose(const PoseSample& p, const ElevationGrid& grid, const ColorGrid* color = nullptr) {
    recorder_.on_pose(p, grid, color);
  }
  void on_chassis(const ChassisSample& c, const ElevationGrid& grid,
                  const ColorGrid* color = nullptr) {
    recorder_.on_chassis(c, grid, color);
  }
  void clock_stepped_back() { recorder_.clock_stepped_back(); }

  // What an in-line refresh conditions on.
  ExperienceMemory& memory() { return recorder_.memory(); }
  const ExperienceMemory& memory() const { return recorder_.memory(); }
  // Copies the experience into the worker's memory and returns it (null
  // without one). Call only while the worker is idle.
  ExperienceMemory* snapshot();
  // The appearance experience (null unless uses_appearance_experience), and
  // the worker's copy of it (snapshot() takes it too).
  const AppearanceMemory* appearance() const { return recorder_.appearance(); }
  const AppearanceMemory* appearance_snapshot() const { return appearance_snapshot_.get(); }

  // From experience.path: true when loaded. *note says what happened (no
  // file yet, how many sites, or why it was refused: a refused file is
  // moved aside to PATH.refused.PID, never overwritten). Empty path: false.
  // The appearance experience from PATH.appearance alike (its own note
  // line; its refusal does not refuse the positional file).
  bool restore(std::string* note);
  // To experience.path (and PATH.appearance), atomically. false with
  // *error set on failure, false with *error empty when there is no path.
  bool save(std::string* error) const;

  ExperienceReport report(int64_t now_utime) const;
  const ExperienceRecorder& recorder() const { return recorder_; }
  size_t bytes() const {
    return recorder_.bytes() + (snapshot_ ? snapshot_->bytes() : 0) +
           (appearance_snapshot_ ? appearance_snapshot_->bytes() : 0);
  }

 private:
  const Config& cfg_;
  ExperienceRecorder recorder_;
  std::unique_ptr<ExperienceMemory> snapshot_;
  std::unique_ptr<AppearanceMemory> appearance_snapshot_;
  std::string model_id_;  // the model the experience is tied to
};

}  // namespace r2d
