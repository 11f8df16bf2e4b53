// The live traversability refresh on a thread of its own, at nice 19: it
// refreshes a second TraversabilityService from a copy of the grid while
// the input path goes on with the first, and the two swap when it is done.
// The hand-off uses no lock the input path could wait on: a nice-19 worker
// preempted while holding a mutex would stall the inputs (priority
// inversion). An atomic state says who owns the second service and the
// grid copy; a semaphore wakes the thread. Everything is sized and the
// thread started at construction.
#pragma once

#include <semaphore.h>

#include <atomic>
#include <memory>
#include <thread>

#include "core/experience/experience_memory.hpp"
#include "io/traversability_service.hpp"

namespace r2d {

class RefreshWorker {
 public:
  RefreshWorker(const Config& cfg, const R2dModel* model);
  ~RefreshWorker();  // a refresh in progress stops at its next layer
  RefreshWorker(const RefreshWorker&) = delete;
  RefreshWorker& operator=(const RefreshWorker&) = delete;

  bool idle() const { return state_.load(std::memory_order_acquire) == kIdle; }
  // Copies the grid and queues a refresh ahead of `pose`. experience (may be
  // null) is read by the worker until finish() returns true: hand it a
  // copy nobody else writes. Only when idle().
  // inputs_rx_utime: when the pose was received (the map's age counts from it).
  // color (may be null): copied too when the model takes appearance inputs
  // or learns by appearance. appearance (may be null): as experience.
  void start(const ElevationGrid& grid, const PoseSample& pose, int64_t now_utime, bool stale,
             ExperienceMemory* experience, int64_t inputs_rx_utime,
             const ColorGrid* color = nullptr, const AppearanceMemory* appearance = nullptr,
             bool map_colored = false);
  // When the refresh is done: swaps the refreshed service into *front (the
  // old one is the worker's next target) and gives its encoded map.
  bool finish(std::unique_ptr<TraversabilityService>* front, EncodedBytes* out);
  size_t bytes() const;

 private:
  enum State : int { kIdle, kQueued, kDone };
  void loop();

  int nice_;
  std::unique_ptr<TraversabilityService> back_;
  ElevationGrid grid_;
  std::unique_ptr<ColorGrid> color_;  // an appearance model's (else none)
  bool have_color_ = false;           // this job's
  bool map_colored_ = false;          // this job's map holds colour (copied or not)
  PoseSample pose_{};
  int64_t now_ = 0, inputs_rx_ = 0;
  bool stale_ = false;
  ExperienceMemory* experience_ = nullptr;
  const AppearanceMemory* appearance_ = nullptr;
  EncodedBytes out_{nullptr, 0};
  std::atomic<int> state_{kIdle};
  std::atomic<bool> quit_{false}, abort_{false};
  sem_t wake_;
  std::thread thread_;  // last: starts once everything above exists
};

}  // namespace r2d
