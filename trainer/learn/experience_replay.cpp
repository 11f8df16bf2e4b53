#include "learn/experience_replay.hpp"

#include <cmath>

#include "core/experience/experience_residual.hpp"

namespace r2d {

std::vector<double> path_distance(const std::vector<ExperienceRecord>& recs) {
  // In steps of at least 5 cm: summed pose by pose, the localisation's
  // white noise (3 mm a pose against 2.4 mm of travel) would double it.
  std::vector<double> d(recs.size(), 0.0);
  double ax = recs.empty() ? 0 : recs[0].x, ay = recs.empty() ? 0 : recs[0].y;
  for (size_t i = 1; i < recs.size(); ++i) {
    const double step = std::hypot(recs[i].x - ax, recs[i].y - ay);
    d[i] = d[i - 1];
    if (step >= 0.05) {
      d[i] += step;
      ax = recs[i].x;
      ay = recs[i].y;
    }
  }
  return d;
}

std::vector<StatePrediction> replay_with_experience(const std::vector<ExperienceRecord>& recs,
                                                    const std::vector<StatePrediction>& offline,
                                                    const ExperienceKernel& kernel,
                                                    const ExperienceSpec& spec, double side,
                                                    double horizon, double threshold,
                                                    ExperienceReplayStats* stats) {
  ExperienceReplayStats st;
  std::vector<StatePrediction> out = offline;
  ExperienceMemory mem(kernel, spec, side);
  const std::vector<double> d = path_distance(recs);
  size_t next = 0;
  ExperienceCorrection c;
  for (size_t s = 0; s < recs.size(); ++s) {
    // Take in every state driven at least `horizon` before this one.
    while (next < s && d[next] <= d[s] - horizon) {
      const ExperienceRecord& r = recs[next];
      const StatePrediction& p = offline[next];
      if (p.valid) {
        const std::array<double, kExperienceOutputs> res =
            experience_residual(r.experienced, p.r2d, r.rigid.gp.mean, p.p_deform, threshold);
        mem.recenter(r.x, r.y);
        st.taken_in += mem.add(r.x, r.y, r.yaw, r.utime, res);
      }
      ++next;
    }
    if (!offline[s].valid) continue;
    ++st.predicted;
    const ExperienceRecord& r = recs[s];
    if (!mem.condition(r.x, r.y, r.yaw, &c)) continue;
    ++st.conditioned;
    StatePrediction& p = out[s];
    apply_experience(c, p.r2d.data(), p.r2d_sd.data(), &p.p_deform);
  }
  if (stats) *stats = st;
  return out;
}

}  // namespace r2d
