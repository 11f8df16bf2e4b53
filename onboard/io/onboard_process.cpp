#include "onboard_process.hpp"

#include <cinttypes>
#include <cmath>
#include <cstring>

namespace r2d {

OnboardProcess::OnboardProcess(const Config& cfg, int8_t mode, std::FILE* log)
    : cfg_(cfg),
      mode_(mode),
      decoder_(cfg.max_depth_bytes()),
      validator_(ValidationLimits{cfg.onboard.max_depth_width, cfg.onboard.max_depth_height,
                                  cfg.max_depth_bytes(), cfg.max_time_jump_us()}),
      rejects_(log),
      status_period_us_(static_cast<int64_t>(std::llround(cfg.onboard.status_period * 1e6))) {
  const std::string* names[kNumInputChannels] = {&cfg.channels.depth, &cfg.channels.pose,
                                                 &cfg.channels.chassis};
  ingest_perf_.name = "ingest";
  const double rates[kNumInputChannels] = {cfg.camera.rate, cfg.onboard.pose_rate,
                                           cfg.onboard.chassis_rate};
  for (int c = 0; c < kNumInputChannels; ++c) {
    counters_[c].nominal_period_us = static_cast<int64_t>(std::llround(1e6 / rates[c]));
  }
  // Everything status_t will ever hold is sized here, once.
  status_.mode = mode;
  status_.model_id = "";
  status_.nchannels = kNumInputChannels;
  status_.channels.resize(kNumInputChannels);
  for (int c = 0; c < kNumInputChannels; ++c) {
    status_.channels[c].channel = *names[c];
    rejects_.set_channel_name(c, names[c]->c_str());
  }
  status_.nstages = 1;
  status_.stage_name = {ingest_perf_.name};
  status_.stage_last_ms.assign(1, 0.f);
  status_.stage_max_ms.assign(1, 0.f);
  status_.stage_runs.assign(1, 0);
  status_buf_.resize(static_cast<size_t>(status_.getEncodedSize()));
  status_.heap_bytes = static_cast<int64_t>(preallocated_bytes());
}

size_t OnboardProcess::preallocated_bytes() const {
  return decoder_.reserved_bytes() + status_buf_.capacity() + sizeof(*this);
}

void OnboardProcess::start(int64_t now_utime) {
  start_utime_ = now_utime;
  next_status_utime_ = now_utime;
}

int OnboardProcess::channel_index(const char* channel) const {
  if (std::strcmp(channel, cfg_.channels.depth.c_str()) == 0) return kDepthChannel;
  if (std::strcmp(channel, cfg_.channels.pose.c_str()) == 0) return kPoseChannel;
  if (std::strcmp(channel, cfg_.channels.chassis.c_str()) == 0) return kChassisChannel;
  return -1;
}

bool OnboardProcess::handle(const char* channel, const void* data, size_t len) {
  const int ch = channel_index(channel);
  if (ch < 0) return false;
  ScopedTimer timer(ingest_perf_);
  const Reason r = ingest(ch, data, len);
  counters_[ch].count(r);
  if (r == Reason::kAccepted) return true;
  rejects_.note(ch, r, decoder_.detail());
  return true;
}

Reason OnboardProcess::ingest(int ch, const void* data, size_t len) {
  switch (ch) {
    case kDepthChannel: {
      DepthFrameView f;
      Reason r = decoder_.decode_depth(data, len, &f);
      if (r == Reason::kAccepted) r = validator_.check(f);
      if (r == Reason::kAccepted)
        counters_[ch].accepted_at(f.utime, validator_.limits().max_time_jump_us);
      return r;
    }
    case kPoseChannel: {
      PoseSample p;
      Reason r = decoder_.decode_pose(data, len, &p);
      if (r == Reason::kAccepted) r = validator_.check(p);
      if (r == Reason::kAccepted)
        counters_[ch].accepted_at(p.utime, validator_.limits().max_time_jump_us);
      return r;
    }
    default: {
      ChassisSample c;
      Reason r = decoder_.decode_chassis(data, len, &c);
      if (r == Reason::kAccepted) r = validator_.check(c);
      if (r == Reason::kAccepted)
        counters_[ch].accepted_at(c.utime, validator_.limits().max_time_jump_us);
      return r;
    }
  }
}

EncodedMessage OnboardProcess::encode_status(int64_t now_utime, bool final_report) {
  status_.utime = now_utime;
  status_.start_utime = start_utime_;
  status_.shutting_down = final_report ? 1 : 0;
  for (int c = 0; c < kNumInputChannels; ++c) {
    channel_stats_t& s = status_.channels[c];
    const ChannelCounters& k = counters_[c];
    s.received = k.received;
    s.accepted = k.accepted;
    std::memcpy(s.rejected, k.rejected.data(), sizeof s.rejected);
    s.last_utime = k.last_utime;
    s.missed = k.missed;
  }
  status_.queue_dropped = 0;  // inputs are handled as they arrive; no queue yet
  const bool timings = mode_ == status_t::MODE_LIVE;
  status_.stage_last_ms[0] = timings ? static_cast<float>(ingest_perf_.last_ms) : 0.f;
  status_.stage_max_ms[0] = timings ? static_cast<float>(ingest_perf_.max_ms) : 0.f;
  status_.stage_runs[0] = ingest_perf_.runs;
  ingest_perf_.reset_interval();
  rejects_.close_interval();

  const int n = status_.encode(status_buf_.data(), 0, static_cast<int>(status_buf_.size()));
  while (next_status_utime_ <= now_utime) next_status_utime_ += status_period_us_;
  return EncodedMessage{status_buf_.data(), n < 0 ? 0 : static_cast<size_t>(n)};
}

}  // namespace r2d
