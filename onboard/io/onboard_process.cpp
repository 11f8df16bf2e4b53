#include "onboard_process.hpp"

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstring>
#include <limits>

namespace r2d {

OnboardProcess::OnboardProcess(const Config& cfg, int8_t mode, std::FILE* log,
                               const R2dModel* model)
    : cfg_(cfg),
      mode_(mode),
      decoder_(cfg.max_depth_bytes(), cfg.channels.color.empty() ? 0 : cfg.max_color_bytes()),
      validator_(ValidationLimits{cfg.onboard.max_depth_width, cfg.onboard.max_depth_height,
                                  cfg.max_depth_bytes(), cfg.max_time_jump_us(),
                                  cfg.max_color_bytes(), cfg.onboard.reanchor_after}),
      rejects_(log),
      mapper_(cfg),
      experience_(RoverExperience::create(cfg, model, mode == status_t::MODE_LIVE)),
      front_(std::make_unique<TraversabilityService>(cfg, model)),
      status_period_us_(static_cast<int64_t>(std::llround(cfg.onboard.status_period * 1e6))) {
  const std::string* names[kNumInputChannels] = {&cfg.channels.depth, &cfg.channels.pose,
                                                 &cfg.channels.chassis, &cfg.channels.query,
                                                 &cfg.channels.color};
  ingest_perf_.name = "ingest";
  // Colour comes with every depth frame, at the camera's rate.
  const double rates[kNumInputChannels] = {cfg.camera.rate, cfg.onboard.pose_rate,
                                           cfg.onboard.chassis_rate, 0.0, cfg.camera.rate};
  for (int c = 0; c < kNumInputChannels; ++c) {
    // Queries come when a planner asks: no nominal rate, no loss estimate.
    counters_[c].nominal_period_us =
        rates[c] > 0 ? static_cast<int64_t>(std::llround(1e6 / rates[c])) : 0;
  }
  // Everything status_t will ever hold is sized here, once.
  status_.mode = mode;
  status_.model_id = front_->model_id();
  status_.experience_states = 0;
  status_.experience_sites = 0;
  status_.experience_age = 0.f;
  status_.experience_conditioned = 0.f;
  status_.nchannels = channels_listed();
  status_.channels.resize(static_cast<size_t>(channels_listed()));
  for (int c = 0; c < channels_listed(); ++c) {
    status_.channels[c].channel = *names[c];
    rejects_.set_channel_name(c, names[c]->c_str());
  }
  map_perf_.name = "map";
  rigid_perf_.name = "rigid";
  r2d_perf_.name = "r2d";
  query_perf_.name = "query";
  color_perf_.name = "color";
  status_.nstages = stages_listed();
  status_.stage_name.clear();
  for (int k = 0; k < stages_listed(); ++k) status_.stage_name.push_back(stages()[k]->name);
  status_.stage_last_ms.assign(static_cast<size_t>(stages_listed()), 0.f);
  status_.stage_max_ms.assign(static_cast<size_t>(stages_listed()), 0.f);
  status_.stage_runs.assign(static_cast<size_t>(stages_listed()), 0);
  status_.stage_interval_runs.assign(static_cast<size_t>(stages_listed()), 0);
  status_.stage_worst_ms.assign(static_cast<size_t>(stages_listed()), 0.f);
  pending_bytes_.resize(static_cast<size_t>(cfg.max_depth_bytes()));
  if (has_color_channel()) color_pending_bytes_.resize(static_cast<size_t>(cfg.max_color_bytes()));
  if (cfg.map.max_fusion_rate > 0) {
    // Half a camera period of slack, so that frames jittering about the
    // fusion period are not skipped in runs (a 30 Hz camera fused at 10 Hz
    // gives every third frame, not every fourth).
    const double period = 1.0 / cfg.map.max_fusion_rate;
    const double slack = std::min(0.5 / cfg.camera.rate, 0.5 * period);
    fusion_gap_us_ = static_cast<int64_t>(std::llround((period - slack) * 1e6));
  }
  // The published map window: every array sized once.
  const int w = cfg.map.publish_cells;
  map_msg_.resolution = cfg.map.resolution;
  map_msg_.rows = map_msg_.cols = w;
  map_msg_.ncells = w * w;
  map_msg_.height.assign(static_cast<size_t>(w) * w, 0.f);
  map_msg_.height_std.assign(static_cast<size_t>(w) * w, 0.f);
  map_msg_.count.assign(static_cast<size_t>(w) * w, 0);
  map_msg_.ncolor = 0;  // the generated type leaves its fields uninitialised
  if (has_color_channel()) {
    // Sized for colour everywhere; ncolor says whether a map holds it.
    const size_t n = static_cast<size_t>(w) * w;
    map_msg_.ncolor = w * w;
    for (std::vector<uint8_t>* v : {&map_msg_.chroma_r, &map_msg_.chroma_g, &map_msg_.intensity,
                                    &map_msg_.intensity_norm, &map_msg_.texture})
      v->assign(n, 0);
    map_msg_.color_count.assign(n, 0);
  }
  map_buf_.resize(static_cast<size_t>(map_msg_.getEncodedSize()));
  map_msg_.ncolor = 0;  // until a colour frame is fused
  if (cfg.map.publish_rate > 0) {
    map_period_us_ = static_cast<int64_t>(std::llround(1e6 / cfg.map.publish_rate));
  }
  status_buf_.resize(static_cast<size_t>(status_.getEncodedSize()));
  // At start-up, not on the first refresh.
  if (mode == status_t::MODE_LIVE) worker_ = std::make_unique<RefreshWorker>(cfg, model);
  status_.heap_bytes = static_cast<int64_t>(preallocated_bytes());
}

size_t OnboardProcess::preallocated_bytes() const {
  return decoder_.reserved_bytes() + status_buf_.capacity() + sizeof(*this) + mapper_.bytes() +
         front_->bytes() + (worker_ ? worker_->bytes() : 0) + pending_bytes_.capacity() +
         map_buf_.capacity() + (experience_ ? experience_->bytes() : 0) +
         map_msg_.height.capacity() * (2 * sizeof(float) + sizeof(int16_t)) +
         color_pending_bytes_.capacity() +
         map_msg_.chroma_r.capacity() * (5 * sizeof(uint8_t) + sizeof(int16_t));
}

void OnboardProcess::start(int64_t now_utime) {
  start_utime_ = now_utime;
  next_status_utime_ = now_utime;
  next_map_utime_ = now_utime;
}

void OnboardProcess::on_pose(const PoseSample& p) {
  mapper_.add_pose(p);
  last_pose_utime_ = p.utime;
  if (has_pending_ && pending_.utime <= p.utime) {
    has_pending_ = false;
    fuse(pending_);
  }
}

void OnboardProcess::on_depth(const DepthFrameView& f) {
  if (f.utime > last_pose_utime_) {
    // The pose after this frame is still on its way: hold the frame.
    if (has_pending_) ++frames_superseded_;
    std::memcpy(pending_bytes_.data(), f.data, f.nbytes);
    pending_ = f;
    pending_.data = pending_bytes_.data();
    has_pending_ = true;
    return;
  }
  fuse(f);
}

void OnboardProcess::fuse(const DepthFrameView& f) {
  fuse_depth(f);
  // Depth frames up to f.utime are done with: the colour that came first
  // goes beside its frame now, or never will.
  last_depth_done_utime_ = std::max(last_depth_done_utime_, f.utime);
  if (has_color_pending_ && color_pending_.utime <= last_depth_done_utime_) {
    has_color_pending_ = false;
    if (color_pending_.utime == mapper_.last_fused_utime()) {
      fuse_color(color_pending_);
    } else {
      ++colors_unpaired_;
    }
  }
}

void OnboardProcess::fuse_depth(const DepthFrameView& f) {
  // Before the image is decoded: a skipped frame costs nothing. Only a fused
  // frame restarts the clock, so a refused one never delays the next.
  if (fusion_gap_us_ > 0 && rate_gate_utime_ > 0 && f.utime - rate_gate_utime_ < fusion_gap_us_) {
    ++frames_rate_skipped_;
    return;
  }
  ScopedTimer timer(map_perf_);
  switch (mapper_.add_frame(f)) {
    case FrameResult::kFused:
      ++frames_fused_;
      last_fused_utime_ = rate_gate_utime_ = f.utime;
      break;
    case FrameResult::kNoPose: ++frames_no_pose_; break;
    case FrameResult::kBadImage: ++frames_bad_image_; break;
  }
}

void OnboardProcess::restart_clock(int ch) {
  switch (ch) {
    case kPoseChannel:
      mapper_.clear_poses();
      last_pose_utime_ = 0;
      // A frame held for a pose of the old clock will never have one.
      if (has_pending_) ++frames_no_pose_;
      has_pending_ = false;
      if (experience_) experience_->clock_stepped_back();
      break;
    case kDepthChannel:
      if (has_pending_) ++frames_superseded_;  // by the new clock's frames
      has_pending_ = false;
      rate_gate_utime_ = 0;
      last_depth_done_utime_ = 0;
      break;
    case kColorChannel:
      if (has_color_pending_) ++colors_unpaired_;
      has_color_pending_ = false;
      break;
    case kChassisChannel:
      if (experience_) experience_->clock_stepped_back();
      break;
    default: break;
  }
}

void OnboardProcess::on_color(const ColorFrameView& f) {
  if (f.utime == mapper_.last_fused_utime()) return fuse_color(f);
  if (f.utime <= last_depth_done_utime_) {
    // Its depth frame was skipped or refused (or never came): nothing to go beside.
    ++colors_unpaired_;
    return;
  }
  // Its depth frame is still to come (or to be fused): hold the colour.
  if (has_color_pending_) ++colors_unpaired_;
  std::memcpy(color_pending_bytes_.data(), f.data, f.nbytes);
  color_pending_ = f;
  color_pending_.data = color_pending_bytes_.data();
  has_color_pending_ = true;
}

void OnboardProcess::fuse_color(const ColorFrameView& f) {
  ScopedTimer timer(color_perf_);
  switch (mapper_.add_color(f)) {
    case ColorResult::kFused: break;  // counted by the mapper
    case ColorResult::kNoDepth: ++colors_unpaired_; break;
    case ColorResult::kNotRegistered: ++colors_unregistered_; break;
    case ColorResult::kBadImage: ++colors_bad_image_; break;
  }
}

EncodedMessage OnboardProcess::encode_map(int64_t now_utime) {
  const ElevationGrid& g = mapper_.grid();
  const int w = cfg_.map.publish_cells;
  const int64_t gx0 = g.origin_gx() + (g.size() - w) / 2, gy0 = g.origin_gy() + (g.size() - w) / 2;
  map_msg_.utime = last_fused_utime_;
  map_msg_.origin_x = static_cast<double>(gx0) * g.resolution();
  map_msg_.origin_y = static_cast<double>(gy0) * g.resolution();
  for (int r = 0; r < w; ++r) {
    for (int c = 0; c < w; ++c) {
      const size_t i = g.index(gx0 + c, gy0 + r);
      const size_t o = static_cast<size_t>(r) * w + c;
      const bool known = g.known(i);
      map_msg_.height[o] = known ? g.height(i) : std::numeric_limits<float>::quiet_NaN();
      map_msg_.height_std[o] =
          known ? std::sqrt(g.variance(i)) : std::numeric_limits<float>::quiet_NaN();
      map_msg_.count[o] = static_cast<int16_t>(std::min<int>(g.count(i), 32767));
    }
  }
  const ColorGrid* color = mapper_.color();
  map_msg_.ncolor = color != nullptr && mapper_.has_color() ? w * w : 0;
  if (map_msg_.ncolor > 0) {
    const auto byte = [](float v, float scale) {
      return static_cast<uint8_t>(std::lround(std::clamp(v * scale, 0.f, 255.f)));
    };
    for (int r = 0; r < w; ++r) {
      for (int c = 0; c < w; ++c) {
        const ColorCell& k = color->cell(g.index(gx0 + c, gy0 + r));
        const size_t o = static_cast<size_t>(r) * w + c;
        map_msg_.chroma_r[o] = byte(k.r, 255.f);
        map_msg_.chroma_g[o] = byte(k.g, 255.f);
        map_msg_.intensity[o] = byte(k.i, 255.f);
        map_msg_.intensity_norm[o] = byte(k.e, 64.f);
        map_msg_.texture[o] = byte(k.texture(), 255.f);
        map_msg_.color_count[o] = static_cast<int16_t>(k.count);
      }
    }
  }
  while (next_map_utime_ <= now_utime) next_map_utime_ += map_period_us_;
  const int n = map_msg_.encode(map_buf_.data(), 0, static_cast<int>(map_buf_.size()));
  return EncodedMessage{map_buf_.data(), n < 0 ? 0 : static_cast<size_t>(n)};
}

int OnboardProcess::channel_index(const char* channel) const {
  if (std::strcmp(channel, cfg_.channels.depth.c_str()) == 0) return kDepthChannel;
  if (std::strcmp(channel, cfg_.channels.pose.c_str()) == 0) return kPoseChannel;
  if (std::strcmp(channel, cfg_.channels.chassis.c_str()) == 0) return kChassisChannel;
  if (std::strcmp(channel, cfg_.channels.query.c_str()) == 0) return kQueryChannel;
  if (has_color_channel() && std::strcmp(channel, cfg_.channels.color.c_str()) == 0)
    return kColorChannel;
  return -1;
}

bool OnboardProcess::pose_stale(int64_t now_utime) const {
  return static_cast<double>(now_utime - last_pose_rx_utime_) * 1e-6 >
         cfg_.traversability.max_pose_age;
}

bool OnboardProcess::traversability_due(int64_t now_utime) const {
  if (frames_fused_ == 0 || !front_->due(now_utime)) return false;
  return !worker_ || worker_->idle();
}

void OnboardProcess::note_refresh() {
  rigid_perf_.record(front_->region().last_stats().rigid_ms());
  r2d_perf_.record(front_->region().last_stats().r2d_ms());
}

EncodedMessage OnboardProcess::encode_traversability(int64_t now_utime) {
  refreshes_skipped_ += front_->periods_overdue(now_utime);
  EncodedBytes b = front_->refresh(
      mapper_.grid(), last_pose_, now_utime, pose_stale(now_utime), nullptr,
      experience_ ? &experience_->memory() : nullptr, last_pose_rx_utime_, mapper_.color(),
      experience_ ? experience_->appearance() : nullptr, mapper_.has_color());
  note_refresh();
  if (b.size > 0) {
    ++refreshes_;
    b = front_->stamp(now_utime, refreshes_skipped_);
  }
  return EncodedMessage{b.data, b.size};
}

void OnboardProcess::start_traversability(int64_t now_utime) {
  if (!worker_ || !worker_->idle()) return;
  // Periods that passed while the previous refresh ran: skipped, counted.
  refreshes_skipped_ += front_->periods_overdue(now_utime);
  worker_->start(mapper_.grid(), last_pose_, now_utime, pose_stale(now_utime),
                 experience_ ? experience_->snapshot() : nullptr, last_pose_rx_utime_,
                 mapper_.color(), experience_ ? experience_->appearance_snapshot() : nullptr,
                 mapper_.has_color());
  front_->schedule_next(now_utime);  // the front keeps the clock
}

bool OnboardProcess::traversability_ready(int64_t now_utime, EncodedMessage* out) {
  EncodedBytes b{nullptr, 0};
  if (!worker_ || !worker_->finish(&front_, &b)) return false;
  note_refresh();
  if (b.size > 0) {
    ++refreshes_;
    b = front_->stamp(now_utime, refreshes_skipped_);
  }
  *out = EncodedMessage{b.data, b.size};
  return true;
}

bool OnboardProcess::handle(const char* channel, const void* data, size_t len, int64_t now_utime) {
  const int ch = channel_index(channel);
  if (ch < 0) return false;
  if (ch == kQueryChannel) {
    bool reply = false;
    Reason r;
    {
      ScopedTimer timer(query_perf_);
      r = front_->handle_query(data, len, now_utime > 0 ? now_utime : last_pose_utime_, &reply);
    }
    counters_[ch].count(r);
    if (r != Reason::kAccepted) rejects_.note(ch, r, front_->detail());
    reply_pending_ = reply;
    return true;
  }
  Reason r;
  {
    ScopedTimer timer(ingest_perf_);  // decode + validate; mapping is its own stage
    r = ingest(ch, data, len);
  }
  counters_[ch].count(r);
  if (r != Reason::kAccepted) {
    rejects_.note(ch, r, decoder_.detail());
    return true;
  }
  if (ch == kDepthChannel) on_depth(last_depth_);
  if (ch == kColorChannel) on_color(last_color_);
  if (ch == kPoseChannel) {
    last_pose_ = pose_in_;
    last_pose_rx_utime_ = now_utime > 0 ? now_utime : last_pose_.utime;
    on_pose(last_pose_);
    if (experience_) experience_->on_pose(last_pose_, mapper_.grid(), mapper_.color());
  }
  if (ch == kChassisChannel && experience_)
    experience_->on_chassis(last_chassis_, mapper_.grid(), mapper_.color());
  return true;
}

template <typename Sample>
Reason OnboardProcess::validate(int ch, Reason decoded, const Sample& s) {
  const Reason r = decoded == Reason::kAccepted ? validator_.check(s) : decoded;
  if (r != Reason::kAccepted) return r;
  if (validator_.reanchored()) {
    ++counters_[ch].reanchored;
    rejects_.note_reanchored(ch, counters_[ch].last_utime - s.utime,
                             validator_.limits().reanchor_after);
    restart_clock(ch);
  }
  counters_[ch].accepted_at(s.utime, validator_.limits().max_time_jump_us);
  return r;
}

Reason OnboardProcess::ingest(int ch, const void* data, size_t len) {
  switch (ch) {
    case kDepthChannel:
      return validate(ch, decoder_.decode_depth(data, len, &last_depth_), last_depth_);
    case kPoseChannel: return validate(ch, decoder_.decode_pose(data, len, &pose_in_), pose_in_);
    case kColorChannel:
      return validate(ch, decoder_.decode_color(data, len, &last_color_), last_color_);
    default: return validate(ch, decoder_.decode_chassis(data, len, &last_chassis_), last_chassis_);
  }
}

EncodedMessage OnboardProcess::encode_status(int64_t now_utime, bool final_report) {
  status_.utime = now_utime;
  status_.start_utime = start_utime_;
  status_.shutting_down = final_report ? 1 : 0;
  for (int c = 0; c < channels_listed(); ++c) {
    channel_stats_t& s = status_.channels[c];
    const ChannelCounters& k = counters_[c];
    s.received = k.received;
    s.accepted = k.accepted;
    std::memcpy(s.rejected, k.rejected.data(), sizeof s.rejected);
    s.last_utime = k.last_utime;
    s.missed = k.missed;
    s.reanchored = k.reanchored;
  }
  status_.queue_dropped = 0;  // inputs are handled as they arrive; no queue yet
  const bool timings = mode_ == status_t::MODE_LIVE;
  const auto stage = stages();
  for (int k = 0; k < stages_listed(); ++k) {
    status_.stage_last_ms[k] = timings ? static_cast<float>(stage[k]->last_ms) : 0.f;
    status_.stage_max_ms[k] = timings ? static_cast<float>(stage[k]->max_ms) : 0.f;
    status_.stage_runs[k] = stage[k]->runs;
    status_.stage_interval_runs[k] = stage[k]->interval_runs;
    status_.stage_worst_ms[k] = timings ? static_cast<float>(stage[k]->worst_ms) : 0.f;
  }
  status_.frames_fused = frames_fused_;
  status_.frames_no_pose = frames_no_pose_;
  status_.frames_superseded = frames_superseded_;
  status_.frames_bad_image = frames_bad_image_;
  status_.frames_rate_skipped = frames_rate_skipped_;
  const RegistrationCounters& reg = mapper_.registration();
  status_.frames_aligned = reg.by_verdict[static_cast<int>(AlignVerdict::kAligned)];
  status_.frames_align_refused = reg.tried - status_.frames_aligned -
                                 reg.by_verdict[static_cast<int>(AlignVerdict::kPoseExact)];
  status_.align_dz = static_cast<float>(reg.last_aligned.offset[0]);
  status_.align_tilt_x = static_cast<float>(reg.last_aligned.offset[1]);
  status_.align_tilt_y = static_cast<float>(reg.last_aligned.offset[2]);
  status_.map_cells_known = static_cast<int64_t>(mapper_.grid().cells_known());
  status_.color_frames_fused = mapper_.colors_fused();
  status_.color_frames_unpaired = colors_unpaired_;
  status_.color_frames_unregistered = colors_unregistered_;
  status_.color_frames_bad_image = colors_bad_image_;
  status_.map_cells_colored =
      mapper_.color() ? static_cast<int64_t>(mapper_.color()->cells_known()) : 0;
  status_.refreshes = refreshes_;
  status_.refreshes_skipped = refreshes_skipped_;
  status_.map_age = front_->age_at(now_utime);
  if (experience_) {
    const ExperienceReport e = experience_->report(last_pose_utime_);
    status_.experience_states = e.states;
    status_.experience_sites = e.sites;
    status_.experience_age = e.age;
    status_.experience_conditioned = front_->region().last_stats().conditioned_share();
  }
  for (PerfCounter* c : stage) c->reset_interval();
  rejects_.close_interval();

  const int n = status_.encode(status_buf_.data(), 0, static_cast<int>(status_buf_.size()));
  while (next_status_utime_ <= now_utime) next_status_utime_ += status_period_us_;
  return EncodedMessage{status_buf_.data(), n < 0 ? 0 : static_cast<size_t>(n)};
}

}  // namespace r2d
