// A planner's pose query as r2d-onboard handles it, against a process that
// has mapped a few seconds of the synthetic flat yard and published a
// traversability region with a small real R2D-TTE model, so lookups run.
#include <cmath>
#include <memory>
#include <r2d/pose_reply_t.hpp>

#include "fuzz_support.hpp"
#include "io/log_reader.hpp"
#include "io/onboard_process.hpp"
#include "support/small_model.hpp"
#include "synth_log.hpp"

namespace {

struct Primed {
  r2d::R2dModel model = r2d::test::small_model(3, r2d::fuzz::config());
  std::unique_ptr<r2d::OnboardProcess> proc;
  int64_t now = 0;
  Primed() {
    const r2d::Config& cfg = r2d::fuzz::config();
    proc = std::make_unique<r2d::OnboardProcess>(cfg, r2d::status_t::MODE_REPLAY, nullptr, &model);
    r2d::SynthOptions o;
    o.duration_s = 4;
    const std::string log = r2d::fuzz::scratch("query-prime.log");
    r2d::write_synthetic_log(cfg, o, log, true);
    r2d::LogReader in(log);
    r2d::LogEvent ev;
    bool started = false;
    while (in.next(&ev)) {
      if (!started) proc->start(ev.timestamp), started = true;
      now = ev.timestamp;
      if (proc->traversability_due(now)) proc->encode_traversability(now);
      proc->handle(ev.channel, ev.data, ev.size, now);
    }
    proc->encode_traversability(now + 1'000'000);
    std::remove(log.c_str());
    R2D_FUZZ_CHECK(proc->traversability().region().valid());
  }
};

bool ok_sd(double v) { return std::isnan(v) || v >= 0; }

bool ok(const r2d::config_estimate_t& e) {
  return ok_sd(e.roll_std) && ok_sd(e.pitch_std) && ok_sd(e.bogie_left_std) &&
         ok_sd(e.bogie_right_std);
}

}  // namespace

R2D_FUZZ_TARGET(pose_query) {
  static Primed p;
  const r2d::Config& cfg = r2d::fuzz::config();
  const auto before = p.proc->counters(r2d::kQueryChannel);
  p.proc->handle(cfg.channels.query.c_str(), data, size, p.now);
  const auto after = p.proc->counters(r2d::kQueryChannel);
  R2D_FUZZ_CHECK(after.received == before.received + 1);
  if (!p.proc->reply_pending()) return 0;
  const r2d::EncodedMessage m = p.proc->take_reply();
  r2d::pose_reply_t r;
  R2D_FUZZ_CHECK(r.decode(m.data, 0, static_cast<int>(m.size)) == static_cast<int>(m.size));
  R2D_FUZZ_CHECK(r.nposes >= 0 && r.nposes <= cfg.onboard.max_query_poses);
  if (r.status != r2d::pose_reply_t::STATUS_OK) {
    R2D_FUZZ_CHECK(r.nposes == 0 && !r.reason.empty());
    return 0;
  }
  for (int i = 0; i < r.nposes; ++i) {
    const float pd = r.p_deform[i];
    R2D_FUZZ_CHECK(std::isnan(pd) || (pd >= 0 && pd <= 1));
    R2D_FUZZ_CHECK(ok(r.rigid[i]) && ok(r.deform[i]));
    // A bound is a half-width; the margin's lower bound is not above it.
    for (int a = 0; a < 4; ++a) R2D_FUZZ_CHECK(ok_sd(r.bound[i][a]));
    R2D_FUZZ_CHECK(!(r.tip_margin_lower[i] > r.tip_margin[i]));
  }
  if (r.nposes > 0) ++r2d::fuzz::inputs_accepted;
  return 0;
}
