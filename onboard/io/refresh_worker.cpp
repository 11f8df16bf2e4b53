#include "refresh_worker.hpp"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

namespace r2d {

RefreshWorker::RefreshWorker(const Config& cfg, const R2dModel* model)
    : nice_(cfg.onboard.refresh_nice),
      back_(std::make_unique<TraversabilityService>(cfg, model)),
      grid_(cfg.map.resolution, cfg.map.size_cells) {
  if (model &&
      (model->inputs == R2dInputSet::kAppearance || uses_appearance_experience(cfg, *model)))
    color_ = std::make_unique<ColorGrid>(grid_);
  sem_init(&wake_, 0, 0);
  thread_ = std::thread([this] { loop(); });
}

RefreshWorker::~RefreshWorker() {
  abort_.store(true);
  quit_.store(true);
  sem_post(&wake_);
  thread_.join();
  sem_destroy(&wake_);
}

size_t RefreshWorker::bytes() const {
  return back_->bytes() + ElevationGrid::bytes_for(grid_.size()) +
         (color_ ? ColorGrid::bytes_for(grid_.size()) : 0);
}

void RefreshWorker::loop() {
  // Below the inputs: a busy machine delays the map rather than drops
  // messages (a niced thread still gets a share, unlike SCHED_IDLE).
  setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), nice_);
  while (true) {
    while (sem_wait(&wake_) != 0) {  // EINTR: a signal, wait again
    }
    if (quit_.load()) return;
    if (state_.load(std::memory_order_acquire) != kQueued) continue;
    out_ = back_->refresh(grid_, pose_, now_, stale_, &abort_, experience_, inputs_rx_,
                          have_color_ ? color_.get() : nullptr, appearance_, map_colored_);
    state_.store(kDone, std::memory_order_release);
  }
}

void RefreshWorker::start(const ElevationGrid& grid, const PoseSample& pose, int64_t now_utime,
                          bool stale, ExperienceMemory* experience, int64_t inputs_rx_utime,
                          const ColorGrid* color, const AppearanceMemory* appearance,
                          bool map_colored) {
  if (!idle()) return;
  // Idle: the thread touches nothing below until it is woken.
  grid_ = grid;  // same size: the vectors reuse their storage
  have_color_ = color_ && color;
  if (have_color_) *color_ = *color;
  pose_ = pose;
  now_ = now_utime;
  inputs_rx_ = inputs_rx_utime;
  stale_ = stale;
  experience_ = experience;
  appearance_ = appearance;
  map_colored_ = map_colored;
  state_.store(kQueued, std::memory_order_release);
  sem_post(&wake_);
}

bool RefreshWorker::finish(std::unique_ptr<TraversabilityService>* front, EncodedBytes* out) {
  if (state_.load(std::memory_order_acquire) != kDone) return false;
  back_->schedule_from(**front);  // the front keeps the clock
  std::swap(*front, back_);
  *out = out_;
  // The published bytes live in *front now; back_ is free for the next job.
  state_.store(kIdle, std::memory_order_release);
  return true;
}

}  // namespace r2d
