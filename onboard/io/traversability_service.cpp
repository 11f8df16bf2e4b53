#include "traversability_service.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "core/kinematics/tip_over.hpp"
#include "core/rocker_bogie.hpp"

namespace r2d {

namespace {

constexpr float kAngleScale = 1e-4f;  // rad per count: +-3.27 rad
constexpr float kStdScale = 1e-4f;
constexpr int16_t kUnknown = -32768;
constexpr size_t kQueryHeader = 8 + 8 + 8 + 4;  // hash, utime, request_id, nposes
constexpr size_t kQueryPoseBytes = 3 * 8;

int64_t be64(const uint8_t* p) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v = (v << 8) | p[i];
  return static_cast<int64_t>(v);
}
int32_t be32(const uint8_t* p) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v = (v << 8) | p[i];
  return static_cast<int32_t>(v);
}

int16_t quantise(float v, float scale, int16_t lo) {
  if (!std::isfinite(v)) return kUnknown;
  const float q = std::round(v / scale);
  return static_cast<int16_t>(std::clamp(q, static_cast<float>(lo), 32767.f));
}

void fill(config_estimate_t* e, const std::array<float, kNumAngles>& m,
          const std::array<float, kNumAngles>& s) {
  e->roll = m[0];
  e->pitch = m[1];
  e->bogie_left = m[2];
  e->bogie_right = m[3];
  e->roll_std = s[0];
  e->pitch_std = s[1];
  e->bogie_left_std = s[2];
  e->bogie_right_std = s[3];
}

}  // namespace

TraversabilityService::TraversabilityService(const Config& cfg, const R2dModel* model)
    : cfg_(cfg), region_(cfg, model ? model->rigid.params : default_kin_gp_ve_params(), model) {
  model_id_.reserve(32);
  if (model) model_id_ = model->id;
  has_model_ = model != nullptr;
  bounds_ = model ? model->bounds.for_com(cfg.rover.com_xyz) : R2dBounds::normal();
  level_ = std::max(0, bound_level(cfg.traversability.bound_confidence));
  const int8_t bounds = !bounds_.calibrated         ? traversability_map_t::BOUNDS_NORMAL
                        : bounds_.margin_calibrated ? traversability_map_t::BOUNDS_CALIBRATED
                                                    : traversability_map_t::BOUNDS_ANGLES;
  map_.bound_confidence = reply_.bound_confidence =
      static_cast<float>(kBoundConfidence[static_cast<size_t>(level_)]);
  map_.bounds = reply_.bounds = bounds;
  kind_ = cfg.traversability.bound_kind;
  map_.bound_kind = reply_.bound_kind = static_cast<int8_t>(kind_);
  const LimitsConfig& lim = cfg.limits;
  const float limits[kLimits] = {
      static_cast<float>(lim.max_tilt),      static_cast<float>(lim.max_bogie),
      static_cast<float>(lim.max_bogie),     static_cast<float>(lim.max_rocker),
      static_cast<float>(lim.min_clearance), static_cast<float>(lim.min_tip_margin)};
  std::copy(limits, limits + kLimits, map_.limits);
  std::copy(limits, limits + kLimits, reply_.limits);
  if (cfg.traversability.refresh_rate > 0)
    period_us_ = static_cast<int64_t>(std::llround(1e6 / cfg.traversability.refresh_rate));
  const int n = region_.pub_rows() * region_.pub_cols() * region_.pub_headings();
  map_.resolution = region_.pub_resolution();
  map_.rows = region_.pub_rows();
  map_.cols = region_.pub_cols();
  map_.nheadings = region_.pub_headings();
  map_.source = model ? traversability_map_t::SOURCE_R2D : traversability_map_t::SOURCE_RIGID;
  map_.angle_scale = kAngleScale;
  map_.std_scale = kStdScale;
  map_.model_id = model_id_;
  map_.color = traversability_map_t::COLOR_NONE;
  map_.color_share = 0;
  map_.nvalues = n;
  for (auto* v : {&map_.roll, &map_.pitch, &map_.bogie_left, &map_.bogie_right, &map_.roll_std,
                  &map_.pitch_std, &map_.bogie_left_std, &map_.bogie_right_std, &map_.roll_bound,
                  &map_.pitch_bound, &map_.bogie_left_bound, &map_.bogie_right_bound})
    v->assign(n, kUnknown);
  map_.p_deform.assign(n, 0);
  map_.tip_margin_lower.assign(n, kUnknown);
  map_.verdict.assign(n, traversability_map_t::VERDICT_UNKNOWN);
  map_.binding.assign(n, traversability_map_t::LIMIT_NONE);
  map_.slack.assign(n, 0);
  map_buf_.resize(static_cast<size_t>(map_.getEncodedSize()));
  // age and refreshes_skipped follow the fixed-size header fields: hash,
  // utime, origin_x, origin_y, resolution, rows, cols, nheadings, source,
  // stale.
  age_offset_ = 8 + 8 + 3 * 8 + 3 * 4 + 1 + 1;
  const int maxq = cfg.onboard.max_query_poses;
  query_.poses.reserve(maxq);
  reply_.reason.reserve(160);
  reply_.model_id.reserve(32);
  reply_.poses.resize(maxq);
  reply_.rigid.resize(maxq);
  reply_.deform.resize(maxq);
  reply_.p_deform.resize(maxq);
  reply_.pose_status.resize(maxq);
  reply_.pose_color.resize(maxq);
  reply_.tip_margin.resize(maxq);
  reply_.tip_margin_std.resize(maxq);
  reply_.bound.assign(maxq, std::vector<float>(kNumAngles, 0.f));
  reply_.tip_margin_lower.resize(maxq);
  reply_.rocker.resize(maxq);
  reply_.clearance.resize(maxq);
  reply_.verdict.resize(maxq);
  reply_.binding.resize(maxq);
  reply_.slack.resize(maxq);
  reply_.nposes = maxq;
  reply_.reason.assign(159, 'x');  // the longest reason, for the buffer size
  reply_.model_id.assign(31, 'x');
  reply_buf_.resize(static_cast<size_t>(reply_.getEncodedSize()));
  reply_.reason.clear();
}

size_t TraversabilityService::bytes() const {
  return region_.bytes() + map_buf_.capacity() + reply_buf_.capacity() +
         static_cast<size_t>(map_.nvalues) * (14 * sizeof(int16_t) + 3) +
         static_cast<size_t>(cfg_.onboard.max_query_poses) *
             (2 * sizeof(query_pose_t) + 2 * sizeof(config_estimate_t) +
              (7 + kNumAngles) * sizeof(float) + 4 + sizeof(std::vector<float>));
}

double TraversabilityService::multiplier(const NodeEstimate& e, int quantity) const {
  // Kin-GP-VE's multipliers where the answer is Kin-GP-VE's.
  const bool rigid_only = !has_model_ || e.status == kNodeRigidOnly;
  return bounds_.multiplier(kind_, level_, rigid_only, e.p_deform, quantity);
}

std::array<float, kNumAngles> TraversabilityService::half_widths(const NodeEstimate& e) const {
  std::array<float, kNumAngles> h{};
  for (int a = 0; a < kNumAngles; ++a) h[a] = static_cast<float>(multiplier(e, a)) * e.deform_sd[a];
  return h;
}

TraversabilityService::Hazard TraversabilityService::hazard_of(const NodeEstimate& e,
                                                               const PoseGeometry& g) const {
  Hazard h;
  h.tip =
      tip_over_estimate(cfg_.rover, {e.deform[0], e.deform[1], e.deform[2], e.deform[3]},
                        {e.deform_sd[0], e.deform_sd[1], e.deform_sd[2], e.deform_sd[3]}, g.rocker);
  h.tip_lower = h.tip.margin.angle - multiplier(e, kBoundMargin) * h.tip.sd;
  h.half = half_widths(e);
  // Stale or unknown ground is not judged: the planner must not take an
  // old answer for a safe one.
  if (e.status == kNodeUnknown || e.status == kNodeStale) return h;
  PoseBounds b;
  for (int a = 0; a < kNumAngles; ++a) {
    b.angle[a] = e.deform[a];
    b.half[a] = h.half[a];
  }
  b.rocker = g.rocker;
  b.clearance = g.clearance;
  b.tip_margin_lower = h.tip_lower;
  h.verdict = judge(cfg_.limits, b);
  return h;
}

namespace {

void put_be32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<uint8_t>(v >> (24 - 8 * i));
}
void put_be64(uint8_t* p, uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<uint8_t>(v >> (56 - 8 * i));
}

}  // namespace

EncodedBytes TraversabilityService::stamp(int64_t publish_utime, int64_t refreshes_skipped) {
  if (map_size_ == 0) return {map_buf_.data(), 0};
  map_.age = age_at(publish_utime);
  map_.refreshes_skipped = refreshes_skipped;
  uint32_t bits;
  std::memcpy(&bits, &map_.age, sizeof bits);
  put_be32(map_buf_.data() + age_offset_, bits);
  put_be64(map_buf_.data() + age_offset_ + 4, static_cast<uint64_t>(refreshes_skipped));
  return {map_buf_.data(), map_size_};
}

EncodedBytes TraversabilityService::refresh(const ElevationGrid& grid, const PoseSample& pose,
                                            int64_t now, bool stale, const std::atomic<bool>* abort,
                                            ExperienceMemory* experience, int64_t inputs_rx_utime,
                                            const ColorGrid* color,
                                            const AppearanceMemory* appearance, bool map_colored) {
  map_size_ = 0;
  const Attitude att = attitude_from_quaternion(pose.orientation[0], pose.orientation[1],
                                                pose.orientation[2], pose.orientation[3]);
  if (!region_.refresh(grid, pose.position[0], pose.position[1], att.yaw, pose.utime, stale, abort,
                       experience, color, appearance))
    return {map_buf_.data(), 0};
  inputs_rx_ = inputs_rx_utime >= 0 ? inputs_rx_utime : now;
  map_.utime = pose.utime;
  map_.age = age_at(now);
  map_.stale = stale ? 1 : 0;
  // No colour in the map (no stream, or nothing fused yet) says none, so
  // that a depth-only rover's maps are what they are without the channel.
  map_.color = !map_colored           ? traversability_map_t::COLOR_NONE
               : region_.color_used() ? traversability_map_t::COLOR_USED
                                      : traversability_map_t::COLOR_MAPPED;
  long long known = 0, colored = 0;
  // Node centres, so that a reader needs no cell size.
  map_.origin_x = region_.pub_origin_x() + 0.5 * cfg_.map.resolution;
  map_.origin_y = region_.pub_origin_y() + 0.5 * cfg_.map.resolution;
  size_t k = 0;
  for (int h = 0; h < region_.pub_headings(); ++h) {
    for (int r = 0; r < region_.pub_rows(); ++r) {
      for (int c = 0; c < region_.pub_cols(); ++c, ++k) {
        const NodeEstimate& e = region_.at(h, r, c);
        known += e.status != kNodeUnknown;
        colored += e.color;
        if (e.status == kNodeUnknown) {
          map_.roll[k] = map_.pitch[k] = map_.bogie_left[k] = map_.bogie_right[k] = kUnknown;
          map_.roll_std[k] = map_.pitch_std[k] = map_.bogie_left_std[k] = map_.bogie_right_std[k] =
              kUnknown;
          map_.roll_bound[k] = map_.pitch_bound[k] = map_.bogie_left_bound[k] =
              map_.bogie_right_bound[k] = kUnknown;
          map_.p_deform[k] = 0;
          map_.tip_margin_lower[k] = kUnknown;
          map_.verdict[k] = traversability_map_t::VERDICT_UNKNOWN;
          map_.binding[k] = traversability_map_t::LIMIT_NONE;
          map_.slack[k] = 0;
          continue;
        }
        map_.roll[k] = quantise(e.deform[0], kAngleScale, -32767);
        map_.pitch[k] = quantise(e.deform[1], kAngleScale, -32767);
        map_.bogie_left[k] = quantise(e.deform[2], kAngleScale, -32767);
        map_.bogie_right[k] = quantise(e.deform[3], kAngleScale, -32767);
        map_.roll_std[k] = quantise(e.deform_sd[0], kStdScale, 0);
        map_.pitch_std[k] = quantise(e.deform_sd[1], kStdScale, 0);
        map_.bogie_left_std[k] = quantise(e.deform_sd[2], kStdScale, 0);
        map_.bogie_right_std[k] = quantise(e.deform_sd[3], kStdScale, 0);
        map_.p_deform[k] =
            static_cast<uint8_t>(std::lround(std::clamp(e.p_deform, 0.f, 1.f) * 255.f));
        const Hazard hz = hazard_of(e, region_.node_geometry(h, r, c));
        map_.roll_bound[k] = quantise(hz.half[0], kStdScale, 0);
        map_.pitch_bound[k] = quantise(hz.half[1], kStdScale, 0);
        map_.bogie_left_bound[k] = quantise(hz.half[2], kStdScale, 0);
        map_.bogie_right_bound[k] = quantise(hz.half[3], kStdScale, 0);
        map_.tip_margin_lower[k] = quantise(static_cast<float>(hz.tip_lower), kAngleScale, -32767);
        map_.verdict[k] = static_cast<int8_t>(hz.verdict.verdict);
        map_.binding[k] = static_cast<int8_t>(hz.verdict.binding);
        map_.slack[k] = quantise(static_cast<float>(hz.verdict.slack), 1e-3f, -32767);
      }
    }
  }
  map_.color_share =
      known > 0 ? static_cast<float>(static_cast<double>(colored) / static_cast<double>(known))
                : 0.f;
  schedule_next(now);
  const int n = map_.encode(map_buf_.data(), 0, static_cast<int>(map_buf_.size()));
  map_size_ = n < 0 ? 0 : static_cast<size_t>(n);
  return {map_buf_.data(), map_size_};
}

void TraversabilityService::encode_reply(int64_t now, int64_t request_id, int8_t status,
                                         const char* reason, int n) {
  reply_.utime = now;
  reply_.request_id = request_id;
  reply_.status = status;
  reply_.reason.assign(reason, std::min<size_t>(std::strlen(reason), 159));
  reply_.model_id.assign(model_id_);
  reply_.map_utime = region_.valid() ? region_.utime() : 0;
  reply_.map_age = age_at(now);
  reply_.color = map_.color;  // the map the answers come from (COLOR_NONE before any)
  // The vectors keep their capacity; nposes says how much of them is sent.
  reply_.nposes = n;
  const int sz = reply_.encode(reply_buf_.data(), 0, static_cast<int>(reply_buf_.size()));
  reply_size_ = sz < 0 ? 0 : static_cast<size_t>(sz);
}

Reason TraversabilityService::handle_query(const void* data, size_t len, int64_t now, bool* reply) {
  *reply = false;
  detail_[0] = '\0';
  const auto* b = static_cast<const uint8_t*>(data);
  if (len < kQueryHeader || be64(b) != pose_query_t::getHash()) {
    std::snprintf(detail_, sizeof detail_, "%zu bytes, not a pose_query_t", len);
    return Reason::kDecodeFailed;
  }
  const int64_t request_id = be64(b + 16);
  const int32_t n = be32(b + 24);
  const int maxq = cfg_.onboard.max_query_poses;
  if (n < 0 || n > maxq) {
    std::snprintf(detail_, sizeof detail_, "%d poses, at most %d are answered", n, maxq);
    encode_reply(now, request_id, pose_reply_t::STATUS_TOO_MANY, detail_, 0);
    *reply = true;
    return Reason::kTooLarge;
  }
  if (len != kQueryHeader + static_cast<size_t>(n) * kQueryPoseBytes ||
      query_.decode(data, 0, static_cast<int>(len)) < 0) {
    std::snprintf(detail_, sizeof detail_, "%zu bytes, %d poses need %zu", len, n,
                  kQueryHeader + static_cast<size_t>(n) * kQueryPoseBytes);
    return Reason::kSizeMismatch;
  }
  for (int i = 0; i < n; ++i) {
    const query_pose_t& q = query_.poses[i];
    if (!std::isfinite(q.x) || !std::isfinite(q.y) || !std::isfinite(q.heading)) {
      std::snprintf(detail_, sizeof detail_, "pose %d is not finite", i);
      encode_reply(now, request_id, pose_reply_t::STATUS_BAD_POSE, detail_, 0);
      *reply = true;
      return Reason::kNonFinite;
    }
  }
  if (!region_.valid()) {
    encode_reply(now, request_id, pose_reply_t::STATUS_NO_MAP,
                 "no traversability region computed yet", 0);
    *reply = true;
    return Reason::kAccepted;
  }
  NodeEstimate e;
  for (int i = 0; i < n; ++i) {
    const query_pose_t& q = query_.poses[i];
    reply_.poses[i] = q;
    PoseGeometry geom;
    const bool known = region_.interpolate(q.x, q.y, q.heading, &e, &geom);
    fill(&reply_.rigid[i], e.rigid, e.rigid_sd);
    fill(&reply_.deform[i], e.deform, e.deform_sd);
    reply_.p_deform[i] = e.p_deform;
    reply_.pose_status[i] = static_cast<int8_t>(e.status);
    reply_.pose_color[i] = static_cast<int8_t>(e.color);
    reply_.tip_margin[i] = 0.f;  // unknown
    reply_.tip_margin_std[i] = 0.f;
    reply_.tip_margin_lower[i] = 0.f;
    reply_.rocker[i] = reply_.clearance[i] = 0.f;
    reply_.verdict[i] = pose_reply_t::VERDICT_UNKNOWN;
    reply_.binding[i] = pose_reply_t::LIMIT_NONE;
    reply_.slack[i] = 0.f;
    std::vector<float>& bound = reply_.bound[i];
    std::fill(bound.begin(), bound.end(), 0.f);
    if (!known) continue;
    const Hazard hz = hazard_of(e, geom);
    reply_.tip_margin[i] = static_cast<float>(hz.tip.margin.angle);
    reply_.tip_margin_std[i] = static_cast<float>(hz.tip.sd);
    reply_.tip_margin_lower[i] = static_cast<float>(hz.tip_lower);
    std::copy(hz.half.begin(), hz.half.end(), bound.begin());
    reply_.rocker[i] = static_cast<float>(geom.rocker);
    reply_.clearance[i] = static_cast<float>(geom.clearance);
    reply_.verdict[i] = static_cast<int8_t>(hz.verdict.verdict);
    reply_.binding[i] = static_cast<int8_t>(hz.verdict.binding);
    reply_.slack[i] = static_cast<float>(hz.verdict.slack);
  }
  encode_reply(now, request_id, pose_reply_t::STATUS_OK, "", n);
  *reply = true;
  return Reason::kAccepted;
}

}  // namespace r2d
