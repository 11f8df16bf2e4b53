// The traversability outputs of the onboard process, transport-free: the
// region ahead refreshed at its rate and encoded as traversability_map_t,
// and pose queries decoded, validated and answered as pose_reply_t. Every
// message buffer is sized at start-up from the configuration; a query larger
// than the configured maximum is refused from its header, before decoding.
#pragma once

#include <atomic>
#include <r2d/pose_query_t.hpp>
#include <r2d/pose_reply_t.hpp>
#include <r2d/traversability_map_t.hpp>
#include <string>
#include <vector>

#include "core/inputs.hpp"
#include "core/kinematics/tip_over.hpp"
#include "core/rejection.hpp"
#include "core/traversability_region.hpp"
#include "core/verdict.hpp"

namespace r2d {

struct EncodedBytes {
  const uint8_t* data;
  size_t size;
};

class TraversabilityService {
 public:
  // model may be null: rigid predictions only, with the default kernel.
  TraversabilityService(const Config& cfg, const R2dModel* model);

  bool due(int64_t now_utime) const { return period_us_ > 0 && now_utime >= next_utime_; }
  // The next refresh falls on the period grid after now: arithmetic, not a
  // loop, because the first call may be ~1e9 periods past the epoch.
  void schedule_next(int64_t now_utime) {
    if (period_us_ > 0 && next_utime_ <= now_utime) {
      next_utime_ += ((now_utime - next_utime_) / period_us_ + 1) * period_us_;
    }
  }
  void schedule_from(const TraversabilityService& o) { next_utime_ = o.next_utime_; }
  // Whole periods the next refresh is late by at now: the refreshes that
  // did not start because the one before overran (counted as skipped).
  // None before the first refresh has set the schedule.
  int64_t periods_overdue(int64_t now_utime) const {
    return period_us_ > 0 && next_utime_ > 0 && next_utime_ <= now_utime
               ? (now_utime - next_utime_) / period_us_
               : 0;
  }
  // Refreshes the region ahead of `pose` and encodes it; schedules the next.
  // stale: the pose is older than traversability.max_pose_age (judged by the
  // caller on its receive clock). abort (optional): set from another thread
  // to stop early (nothing encoded).
  // experience (optional): conditions the nodes (TraversabilityRegion).
  // inputs_rx_utime: when the pose (and so the grid as it is) was received,
  // on the caller's clock (default: now) - what the map's age counts from.
  // color (optional): the grid's colour, for an appearance model and the
  // appearance experience (optional: conditions the nodes by their look).
  // map_colored: the map holds colour (what the published map says it had,
  // whether or not this refresh is given the colour to compute with).
  EncodedBytes refresh(const ElevationGrid& grid, const PoseSample& pose, int64_t now_utime,
                       bool stale, const std::atomic<bool>* abort = nullptr,
                       ExperienceMemory* experience = nullptr, int64_t inputs_rx_utime = -1,
                       const ColorGrid* color = nullptr,
                       const AppearanceMemory* appearance = nullptr, bool map_colored = false);
  // The encoded map, stamped at publication with its age and the count of
  // refreshes skipped so far (two fixed-size fields, written in place).
  EncodedBytes stamp(int64_t publish_utime, int64_t refreshes_skipped);
  // Age of the region's inputs at now (-1: no region yet).
  float age_at(int64_t now_utime) const {
    return region_.valid() ? static_cast<float>(static_cast<double>(now_utime - inputs_rx_) * 1e-6)
                           : -1.f;
  }

  // Decodes and answers a query. Returns the verdict to count (kAccepted
  // for an answered query); *reply is set whenever there is a reply to send
  // (also for a refused query whose request id could be read).
  Reason handle_query(const void* data, size_t len, int64_t now_utime, bool* reply);
  EncodedBytes reply() const { return {reply_buf_.data(), reply_size_}; }
  const char* detail() const { return detail_; }

  // The next refresh recomputes the whole region (benchmarks, model swap).
  void invalidate() { region_.invalidate(); }
  const std::string& model_id() const { return model_id_; }
  const TraversabilityRegion& region() const { return region_; }
  // The multipliers the bounds are made with (the model's for this
  // configuration's centre of mass; the normal distribution's without one).
  const R2dBounds& bounds() const { return bounds_; }
  size_t bytes() const;

 private:
  // The multiplier of an estimate's sigma for quantity q (an angle or
  // kBoundMargin) at the configured confidence and kind.
  double multiplier(const NodeEstimate& e, int quantity) const;
  // An estimate's bound half-widths at the configured confidence (rad).
  std::array<float, kNumAngles> half_widths(const NodeEstimate& e) const;
  // An estimate's hazard: its tip-over margin (and sigma, lower bound) and
  // its verdict against the configured limits.
  struct Hazard {
    TipOverEstimate tip;
    double tip_lower = 0;
    std::array<float, kNumAngles> half{};
    PoseVerdict verdict;
  };
  Hazard hazard_of(const NodeEstimate& e, const PoseGeometry& g) const;
  void encode_reply(int64_t now, int64_t request_id, int8_t status, const char* reason, int n);

  const Config& cfg_;
  TraversabilityRegion region_;
  std::string model_id_;
  R2dBounds bounds_;
  int level_ = 0;  // of cfg.traversability.bound_confidence
  BoundKind kind_ = BoundKind::kWorstGround;
  bool has_model_ = false;
  int64_t period_us_ = 0, next_utime_ = 0;
  int64_t inputs_rx_ = 0;  // receive time of the region's inputs
  traversability_map_t map_;
  std::vector<uint8_t> map_buf_;
  size_t map_size_ = 0;
  size_t age_offset_ = 0;  // of traversability_map_t.age in the encoding
  pose_query_t query_;
  pose_reply_t reply_;
  std::vector<uint8_t> reply_buf_;
  size_t reply_size_ = 0;
  char detail_[120] = "";
};

}  // namespace r2d
