#include "rover_experience.hpp"

#include <unistd.h>

#include <cstdio>
#include <exception>

namespace r2d {

ExperienceSpec experience_spec(const Config& cfg) {
  ExperienceSpec s;
  s.site = cfg.experience.site;
  s.sectors = cfg.experience.sectors;
  s.neighbours = cfg.experience.neighbours;
  s.spacing = cfg.experience.spacing;
  return s;
}

std::unique_ptr<RoverExperience> RoverExperience::create(const Config& cfg, const R2dModel* model,
                                                         bool with_snapshot) {
  if (model == nullptr || !model->has_experience || !cfg.experience.enabled) return nullptr;
  return std::make_unique<RoverExperience>(cfg, *model, with_snapshot);
}

RoverExperience::RoverExperience(const Config& cfg, const R2dModel& model, bool with_snapshot)
    : cfg_(cfg), recorder_(cfg, model, experience_spec(cfg)), model_id_(model.id) {
  if (with_snapshot)
    snapshot_ = std::make_unique<ExperienceMemory>(model.experience, experience_spec(cfg),
                                                   cfg.map.size_cells * cfg.map.resolution);
  if (with_snapshot && recorder_.appearance())
    appearance_snapshot_ =
        std::make_unique<AppearanceMemory>(model.appearance_experience, appearance_spec(cfg));
}

ExperienceMemory* RoverExperience::snapshot() {
  if (!snapshot_) return nullptr;
  snapshot_->copy_from(recorder_.memory());
  if (appearance_snapshot_) appearance_snapshot_->copy_from(*recorder_.appearance());
  return snapshot_.get();
}

std::string appearance_path(const Config& cfg) { return cfg.experience.path + ".appearance"; }

namespace {

// Loads one experience file with `load`; a refused file is moved aside.
template <typename Load>
bool restore_file(const std::string& path, const Load& load, std::string* note) {
  if (::access(path.c_str(), F_OK) != 0) {
    *note = path + ": no experience saved yet";
    return false;
  }
  try {
    *note = path + ": " + load();
    return true;
  } catch (const std::exception& e) {
    // Kept for whoever wants to look at it, under a name nothing reads.
    const std::string aside = path + ".refused." + std::to_string(::getpid());
    std::rename(path.c_str(), aside.c_str());
    *note = std::string(e.what()) + " (refused; moved to " + aside + ")";
    return false;
  }
}

}  // namespace

bool RoverExperience::restore(std::string* note) {
  note->clear();
  const std::string& path = cfg_.experience.path;
  if (path.empty()) return false;
  const uint64_t hash = model_relevant_hash(cfg_);
  std::string app_note;
  if (AppearanceMemory* a = recorder_.appearance())
    restore_file(
        appearance_path(cfg_),
        [&] {
          a->load(appearance_path(cfg_), model_id_, hash);
          return std::to_string(a->stats().prototypes) + " appearance prototypes loaded";
        },
        &app_note);
  const bool ok = restore_file(
      path,
      [&] {
        recorder_.memory().load(path, model_id_, hash, cfg_.experience.world_frame);
        return std::to_string(recorder_.memory().stats().sites) + " experience sites loaded";
      },
      note);
  if (!app_note.empty()) *note += "; " + app_note;
  return ok;
}

bool RoverExperience::save(std::string* error) const {
  error->clear();
  if (cfg_.experience.path.empty()) return false;
  try {
    recorder_.memory().save(cfg_.experience.path, model_id_, model_relevant_hash(cfg_),
                            cfg_.experience.world_frame);
    if (const AppearanceMemory* a = recorder_.appearance())
      a->save(appearance_path(cfg_), model_id_, model_relevant_hash(cfg_));
    return true;
  } catch (const std::exception& e) {
    *error = e.what();
    return false;
  }
}

ExperienceReport RoverExperience::report(int64_t now_utime) const {
  const ExperienceMemoryStats s = recorder_.memory().stats();
  ExperienceReport r;
  r.states = s.states;
  r.sites = static_cast<int32_t>(s.sites);
  if (s.sites > 0)
    r.age = static_cast<float>(static_cast<double>(now_utime - s.oldest_utime) * 1e-6);
  return r;
}

}  // namespace r2d
