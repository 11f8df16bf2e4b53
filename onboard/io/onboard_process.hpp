// The onboard process minus its transport: takes raw payloads by channel
// name, decodes, validates and counts them, and encodes status reports. The
// live (UDP) and replay (log file) runners both drive this one object, so
// what is tested in-process is what runs on the rover.
#pragma once

#include <array>
#include <cstdio>
#include <memory>
#include <r2d/elevation_map_t.hpp>
#include <r2d/status_t.hpp>
#include <vector>

#include "core/config.hpp"
#include "core/input_validator.hpp"
#include "core/mapping/elevation_mapper.hpp"
#include "core/perf_counter.hpp"
#include "core/reject_log.hpp"
#include "core/rover_experience.hpp"
#include "io/refresh_worker.hpp"
#include "io/traversability_service.hpp"
#include "message_decoder.hpp"

namespace r2d {

enum InputChannel : int {
  kDepthChannel = 0,
  kPoseChannel = 1,
  kChassisChannel = 2,
  kQueryChannel = 3,
  kColorChannel = 4  // last: listed in status only when configured
};
constexpr int kNumInputChannels = 5;
static_assert(kNumInputChannels <= kMaxInputChannels);

struct EncodedMessage {
  const uint8_t* data;
  size_t size;
};

class OnboardProcess {
 public:
  // mode: status_t::MODE_LIVE or MODE_REPLAY. In replay, stage timings are
  // left out of status so that the same log gives byte-identical output.
  // model may be null: rigid predictions only (flagged as such).
  OnboardProcess(const Config& cfg, int8_t mode, std::FILE* log, const R2dModel* model = nullptr);

  // Starts the clock: the first status report is due at once.
  void start(int64_t now_utime);

  // Returns false when the channel is not an input of r2d (ignored, uncounted).
  // now: the time a reply is stamped with (0: the latest pose's).
  bool handle(const char* channel, const void* data, size_t len, int64_t now_utime = 0);

  // A pose query was answered (or refused with a reason): the reply to send.
  bool reply_pending() const { return reply_pending_; }
  EncodedMessage take_reply() {
    reply_pending_ = false;
    const EncodedBytes b = front_->reply();
    return EncodedMessage{b.data, b.size};
  }

  // The traversability region, at traversability.refresh_rate. In replay
  // mode it is computed in line (deterministic); in live mode on a worker
  // thread from a snapshot of the grid into a second service, swapped in
  // when done, so that inputs keep being handled meanwhile. A refresh that
  // overruns its period makes the next ones late: the periods that pass
  // before one can start are skipped and counted (status), and every map
  // says how old its inputs were when it was published.
  bool traversability_due(int64_t now_utime) const;
  EncodedMessage encode_traversability(int64_t now_utime);            // replay mode
  void start_traversability(int64_t now_utime);                       // live mode
  bool traversability_ready(int64_t now_utime, EncodedMessage* out);  // live mode
  int64_t refreshes() const { return refreshes_; }
  int64_t refreshes_skipped() const { return refreshes_skipped_; }
  const TraversabilityService& traversability() const { return *front_; }

  bool status_due(int64_t now_utime) const { return now_utime >= next_status_utime_; }
  // Encodes a report for time now and schedules the next one.
  EncodedMessage encode_status(int64_t now_utime, bool final_report);

  // The elevation map window around the rover, at map.publish_rate.
  bool map_due(int64_t now_utime) const {
    return map_period_us_ > 0 && frames_fused_ > 0 && now_utime >= next_map_utime_;
  }
  EncodedMessage encode_map(int64_t now_utime);
  const ElevationMapper& mapper() const { return mapper_; }
  // For ground-station tools that also want the frames' points.
  ElevationMapper& mapper_for_export() { return mapper_; }
  int64_t frames_fused() const { return frames_fused_; }
  int64_t frames_no_pose() const { return frames_no_pose_; }
  int64_t frames_superseded() const { return frames_superseded_; }
  // Frames that came sooner after the last fused one than map.max_fusion_rate allows.
  int64_t frames_rate_skipped() const { return frames_rate_skipped_; }
  int64_t frames_bad_image() const { return frames_bad_image_; }
  // Colour frames (channels.color): fused beside their depth frame, or not.
  bool has_color_channel() const { return !cfg_.channels.color.empty(); }
  int64_t color_frames_fused() const { return mapper_.colors_fused(); }
  int64_t color_frames_unpaired() const { return colors_unpaired_; }
  int64_t color_frames_unregistered() const { return colors_unregistered_; }
  int64_t color_frames_bad_image() const { return colors_bad_image_; }

  // The rover's own experience, when the model has its kernel and
  // experience.enabled (else null): the runners restore it at start-up and
  // save it at shutdown.
  RoverExperience* experience() { return experience_.get(); }

  const ChannelCounters& counters(InputChannel c) const { return counters_[c]; }
  const PerfCounter& ingest_perf() const { return ingest_perf_; }
  const Config& config() const { return cfg_; }
  size_t preallocated_bytes() const;

 private:
  int channel_index(const char* channel) const;
  Reason ingest(int ch, const void* data, size_t len);
  template <typename Sample>
  Reason validate(int ch, Reason decoded, const Sample& s);
  void on_depth(const DepthFrameView& f);
  void on_pose(const PoseSample& p);
  void on_color(const ColorFrameView& f);
  void fuse(const DepthFrameView& f);  // the depth frame, then any colour held for it
  void fuse_depth(const DepthFrameView& f);
  void fuse_color(const ColorFrameView& f);
  // A stream re-anchored after its clock stepped back: what was held or
  // gated in its old time order would otherwise wait for that time again.
  void restart_clock(int ch);

  // ingest, map, rigid, r2d, query, and color when colour is configured.
  static constexpr int kStages = 6;
  int stages_listed() const { return has_color_channel() ? kStages : kStages - 1; }
  int channels_listed() const {
    return has_color_channel() ? kNumInputChannels : kNumInputChannels - 1;
  }
  const Config& cfg_;
  const int8_t mode_;
  MessageDecoder decoder_;
  InputValidator validator_;
  std::array<ChannelCounters, kNumInputChannels> counters_{};
  RejectLog rejects_;
  // Stage statistics owned here, not by the two services (live, each holds
  // only the refreshes it made, and the worker writes the back one).
  PerfCounter ingest_perf_, map_perf_, rigid_perf_, r2d_perf_, query_perf_, color_perf_;
  void note_refresh();
  // In status order.
  std::array<PerfCounter*, kStages> stages() {
    return {&ingest_perf_, &map_perf_, &rigid_perf_, &r2d_perf_, &query_perf_, &color_perf_};
  }
  DepthFrameView last_depth_{};   // the message being handled, once decoded
  ChassisSample last_chassis_{};  // likewise
  ColorFrameView last_color_{};   // likewise
  // A pose message is decoded into pose_in_ and becomes last_pose_ only once
  // accepted: refreshes read last_pose_ at any time, so a rejected (NaN)
  // pose must never reach it.
  PoseSample pose_in_{};
  PoseSample last_pose_{};
  ElevationMapper mapper_;
  std::unique_ptr<RoverExperience> experience_;
  // front_ answers queries and reports; live, the worker refreshes its own
  // service and swaps it in.
  std::unique_ptr<TraversabilityService> front_;
  std::unique_ptr<RefreshWorker> worker_;
  bool pose_stale(int64_t now_utime) const;
  bool reply_pending_ = false;
  // A frame that arrived before the pose that follows it in time waits in
  // this one slot; a newer frame replaces it (counted as superseded).
  std::vector<uint8_t> pending_bytes_;
  DepthFrameView pending_{};
  bool has_pending_ = false;
  int64_t last_pose_utime_ = 0;
  // When the latest pose arrived, on the caller's clock (wall time live, log
  // time in replay): staleness must not depend on the sender's clock.
  int64_t last_pose_rx_utime_ = 0;
  int64_t frames_fused_ = 0, frames_no_pose_ = 0, frames_superseded_ = 0, frames_bad_image_ = 0;
  int64_t frames_rate_skipped_ = 0;
  // A colour frame that came before its depth frame was fused waits in
  // this one slot (a newer one replaces it, counted as unpaired).
  std::vector<uint8_t> color_pending_bytes_;
  ColorFrameView color_pending_{};
  bool has_color_pending_ = false;
  int64_t last_depth_done_utime_ = 0;  // the newest depth frame fused or given up on
  // Fused ones are the mapper's count.
  int64_t colors_unpaired_ = 0, colors_unregistered_ = 0, colors_bad_image_ = 0;
  int64_t fusion_gap_us_ = 0;  // least utime step from the last fused frame (0: every frame)
  int64_t refreshes_ = 0, refreshes_skipped_ = 0;
  elevation_map_t map_msg_;
  std::vector<uint8_t> map_buf_;
  int64_t next_map_utime_ = 0, map_period_us_ = 0, last_fused_utime_ = 0;
  int64_t rate_gate_utime_ = 0;  // the last fused frame's on the depth clock now (0: none)
  int64_t start_utime_ = 0;
  int64_t next_status_utime_ = 0;
  int64_t status_period_us_;
  status_t status_;
  std::vector<uint8_t> status_buf_;
};

// A replay's clock: the log's own time. The process starts at the first
// event, and the clock never runs back (an event older than the latest
// keeps it where it is), so schedules and staleness follow the log.
class ReplayClock {
 public:
  int64_t advance(OnboardProcess& proc, int64_t event_utime) {
    if (!started_) {
      proc.start(event_utime);
      started_ = true;
    }
    if (event_utime > now_) now_ = event_utime;
    return now_;
  }
  int64_t now() const { return now_; }

 private:
  bool started_ = false;
  int64_t now_ = 0;
};

}  // namespace r2d
