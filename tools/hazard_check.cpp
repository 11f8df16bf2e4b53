#include "hazard_check.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <r2d/pose_query_t.hpp>
#include <r2d/pose_reply_t.hpp>
#include <r2d/sim_truth_t.hpp>
#include <r2d/status_t.hpp>
#include <stdexcept>

#include "core/kinematics/tip_over.hpp"
#include "core/verdict.hpp"
#include "io/log_reader.hpp"
#include "io/onboard_process.hpp"

namespace r2d {

namespace {

struct TruthState {
  int64_t utime;
  double x, y, heading;
  double s;                      // m along the true path
  double margin;                 // rad
  std::array<double, 4> angles;  // roll, pitch, bogie left, bogie right
  std::array<bool, 5> broken;
  bool any_broken;
};

// The truth's configuration against the limits a verdict checks (the
// clearance aside: the truth does not carry it).
std::vector<TruthState> read_truth(const Config& cfg, const std::string& log) {
  LogReader in(log, static_cast<size_t>(cfg.max_image_bytes()) + 4096);
  std::vector<TruthState> out;
  LogEvent ev;
  const LimitsConfig& lim = cfg.limits;
  while (in.next(&ev)) {
    if (cfg.channels.truth != ev.channel) continue;
    sim_truth_t t;
    if (t.decode(ev.data, 0, static_cast<int>(ev.size)) != static_cast<int>(ev.size)) continue;
    TruthState s{};
    s.utime = t.utime;
    s.x = t.position[0];
    s.y = t.position[1];
    s.heading = t.heading;
    s.s = out.empty() ? 0.0 : out.back().s + std::hypot(s.x - out.back().x, s.y - out.back().y);
    s.angles = {t.roll, t.pitch, t.bogie_left, t.bogie_right};
    const double rocker = 0.5 * t.rocker_diff;
    s.margin = tip_over_estimate(cfg.rover, {t.roll, t.pitch, t.bogie_left, t.bogie_right},
                                 {0, 0, 0, 0}, rocker)
                   .margin.angle;
    s.broken = {worst_tilt(t.roll, t.pitch, 0, 0) > lim.max_tilt,
                std::fabs(t.bogie_left) > lim.max_bogie, std::fabs(t.bogie_right) > lim.max_bogie,
                std::fabs(rocker) > lim.max_rocker, s.margin < lim.min_tip_margin};
    s.any_broken = std::find(s.broken.begin(), s.broken.end(), true) != s.broken.end();
    out.push_back(s);
  }
  if (in.ended_early()) throw std::runtime_error(log + ": " + in.error());
  if (out.empty()) throw std::runtime_error(log + ": no simulator truth on " + cfg.channels.truth);
  return out;
}

struct Answer {
  long long refresh;
  size_t truth;
  double ahead;  // m short of the pose along the path when answered
  bool known;
  double margin, sd, lower;
  std::array<double, 4> angles;  // the answer's (R2D-TTE's, or Kin-GP-VE's without a model)
  std::array<double, 4> angle_sd;
  std::array<double, 4> half;  // the bound's half-width
  int8_t verdict;
};

// Asks the process, as a planner would, about the poses of the true path
// within `horizon` ahead of state k (`spacing` apart), and keeps each answer
// with how far ahead of the rover it was given.
class Questions {
 public:
  Questions(const Config& cfg, const std::vector<TruthState>& truth, const HazardCheckOptions& opt)
      : cfg_(cfg), truth_(truth), opt_(opt) {}

  void ask(OnboardProcess& proc, size_t k, int64_t now, long long refresh) {
    choose_poses(k);
    if (asked_.empty()) return;
    q_.utime = now;
    q_.request_id = refresh;
    buf_.resize(static_cast<size_t>(q_.getEncodedSize()));
    q_.encode(buf_.data(), 0, static_cast<int>(buf_.size()));
    proc.handle(cfg_.channels.query.c_str(), buf_.data(), buf_.size(), now);
    const bool replied = proc.reply_pending();
    const EncodedMessage m = replied ? proc.take_reply() : EncodedMessage{nullptr, 0};
    if (!replied ||
        reply_.decode(m.data, 0, static_cast<int>(m.size)) != static_cast<int>(m.size) ||
        reply_.status != pose_reply_t::STATUS_OK || reply_.nposes != q_.nposes) {
      ++refused;
      return;
    }
    for (size_t j = 0; j < asked_.size(); ++j) {
      const config_estimate_t& c = reply_.deform[j];
      answers.push_back(
          Answer{refresh,
                 asked_[j],
                 truth_[asked_[j]].s - truth_[k].s,
                 reply_.verdict[j] != pose_reply_t::VERDICT_UNKNOWN,
                 reply_.tip_margin[j],
                 reply_.tip_margin_std[j],
                 reply_.tip_margin_lower[j],
                 {c.roll, c.pitch, c.bogie_left, c.bogie_right},
                 {c.roll_std, c.pitch_std, c.bogie_left_std, c.bogie_right_std},
                 {reply_.bound[j][0], reply_.bound[j][1], reply_.bound[j][2], reply_.bound[j][3]},
                 reply_.verdict[j]});
    }
  }

  std::vector<Answer> answers;
  long long refused = 0;  // queries without an answer (no reply, or not STATUS_OK)

 private:
  void choose_poses(size_t k) {
    q_.poses.clear();
    asked_.clear();
    double last = -1e9;
    for (size_t i = k + 1; i < truth_.size(); ++i) {
      if (static_cast<int>(asked_.size()) >= cfg_.onboard.max_query_poses) break;
      const double d = truth_[i].s - truth_[k].s;
      if (d > opt_.horizon) break;
      if (d - last < opt_.spacing) continue;
      last = d;
      q_.poses.push_back(query_pose_t{truth_[i].x, truth_[i].y, truth_[i].heading});
      asked_.push_back(i);
    }
    q_.nposes = static_cast<int32_t>(q_.poses.size());
  }

  const Config& cfg_;
  const std::vector<TruthState>& truth_;
  const HazardCheckOptions opt_;
  pose_query_t q_;
  pose_reply_t reply_;
  std::vector<size_t> asked_;
  std::vector<uint8_t> buf_;
};

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

void summarise(const std::vector<TruthState>& truth, const std::vector<Answer>& answers,
               HazardCheck* r) {
  r->truth_states = static_cast<long long>(truth.size());
  r->path_length = truth.back().s;
  r->worst_truth_margin = INFINITY;
  for (size_t i = 0; i < truth.size(); ++i) {
    const TruthState& t = truth[i];
    r->worst_truth_margin = std::min(r->worst_truth_margin, t.margin);
    if (!t.any_broken) continue;
    ++r->broken_states;
    for (int l = 0; l < 5; ++l) r->broken_by[l] += t.broken[l];
    if (r->first_broken < 0) {
      r->first_broken = static_cast<long long>(i);
      r->first_broken_at = t.s;
    }
  }
  std::array<double, HazardCheck::kBins> se{}, bias{}, sd{}, below{};
  std::array<std::array<double, 4>, HazardCheck::kBins> angle_se{}, angle_bias{}, angle_sd{},
      outside{};
  // Per broken state: how far ahead its first (farthest) unsafe answer came.
  std::vector<double> first_unsafe(truth.size(), -1);
  for (const Answer& a : answers) {
    ++r->answers;
    const int b = std::min(HazardCheck::kBins - 1, static_cast<int>(a.ahead));
    HazardCheck::Bin& bin = r->bins[b];
    ++bin.answers;
    const TruthState& t = truth[a.truth];
    const bool unsafe = a.verdict == pose_reply_t::VERDICT_UNSAFE;
    if (t.any_broken) {
      if (unsafe) first_unsafe[a.truth] = std::max(first_unsafe[a.truth], a.ahead);
      r->safe_on_broken += a.verdict == pose_reply_t::VERDICT_SAFE;
    }
    if (!a.known) continue;
    ++bin.known;
    const double e = a.margin - t.margin;
    se[b] += e * e;
    bias[b] += e;
    sd[b] += a.sd;
    below[b] += t.margin < a.lower;
    for (int q = 0; q < 4; ++q) {
      const double ea = a.angles[q] - t.angles[q];
      angle_se[b][q] += ea * ea;
      angle_bias[b][q] += ea;
      angle_sd[b][q] += a.angle_sd[q];
      outside[b][q] += std::fabs(ea) > a.half[q];
    }
    if (t.any_broken) {
      ++bin.truth_broken;
      bin.safe_on_broken += a.verdict == pose_reply_t::VERDICT_SAFE;
    } else {
      ++bin.truth_held;
      bin.unsafe_on_held += unsafe;
    }
  }
  for (int b = 0; b < HazardCheck::kBins; ++b) {
    HazardCheck::Bin& bin = r->bins[b];
    if (bin.known == 0) continue;
    const double n = static_cast<double>(bin.known);
    bin.margin_rmse = std::sqrt(se[b] / n);
    bin.margin_bias = bias[b] / n;
    bin.margin_sd = sd[b] / n;
    bin.below_lower = below[b] / n;
    for (int q = 0; q < 4; ++q) {
      bin.angle_rmse[q] = std::sqrt(angle_se[b][q] / n);
      bin.angle_bias[q] = angle_bias[b][q] / n;
      bin.angle_sd[q] = angle_sd[b][q] / n;
      bin.outside_bound[q] = outside[b][q] / n;
    }
  }
  std::vector<double> firsts;
  for (size_t i = 0; i < truth.size(); ++i)
    if (truth[i].any_broken && first_unsafe[i] >= 0) firsts.push_back(first_unsafe[i]);
  r->median_first_unsafe_ahead = median(firsts);
  r->first_unsafe_ahead = r->always_unsafe_ahead = NAN;
  if (r->first_broken < 0) return;
  // The first stretch of path where a limit broke: its broken states within
  // kWindow of the first. Per refresh that asked about it from short of it:
  // how far short, and whether any answer there said unsafe (a planner
  // would not enter it).
  const double kWindow = 0.25;  // m
  const double start = r->first_broken_at;
  std::map<long long, std::pair<double, bool>> per_refresh;
  for (const Answer& a : answers) {
    const TruthState& t = truth[a.truth];
    if (!t.any_broken || t.s < start || t.s >= start + kWindow) continue;
    const double short_of = start - (t.s - a.ahead);
    if (short_of <= 0) continue;
    ++r->answers_on_first;
    auto& e = per_refresh.emplace(a.refresh, std::make_pair(short_of, false)).first->second;
    e.second = e.second || a.verdict == pose_reply_t::VERDICT_UNSAFE;
  }
  std::vector<std::pair<double, bool>> by_distance;
  for (const auto& [refresh, e] : per_refresh) {
    by_distance.push_back(e);
    if (e.second && !(r->first_unsafe_ahead >= e.first)) r->first_unsafe_ahead = e.first;
  }
  std::sort(by_distance.begin(), by_distance.end());
  for (const auto& [short_of, unsafe] : by_distance) {
    if (!unsafe) break;
    r->always_unsafe_ahead = short_of;
  }
}

}  // namespace

HazardCheck check_hazards(const Config& cfg, const R2dModel* model, const std::string& log,
                          const HazardCheckOptions& opt) {
  const std::vector<TruthState> truth = read_truth(cfg, log);
  LogReader in(log, static_cast<size_t>(cfg.max_image_bytes()) + 4096);
  OnboardProcess proc(cfg, status_t::MODE_REPLAY, nullptr, model);
  Questions questions(cfg, truth, opt);
  HazardCheck r;
  size_t k = 0;  // the truth state at or before now
  ReplayClock clock;
  LogEvent ev;
  while (in.next(&ev)) {
    const int64_t now = clock.advance(proc, ev.timestamp);
    if (proc.traversability_due(now)) {
      proc.encode_traversability(now);
      ++r.refreshes;
      while (k + 1 < truth.size() && truth[k + 1].utime <= now) ++k;
      questions.ask(proc, k, now, r.refreshes);
    }
    proc.handle(ev.channel, ev.data, ev.size, now);
    if (proc.reply_pending()) proc.take_reply();
  }
  if (in.ended_early()) throw std::runtime_error(log + ": " + in.error());
  r.queries_refused = questions.refused;
  summarise(truth, questions.answers, &r);
  return r;
}

}  // namespace r2d
