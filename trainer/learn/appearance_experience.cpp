#include "learn/appearance_experience.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/experience/experience_memory.hpp"
#include "core/experience/experience_residual.hpp"

namespace r2d {

namespace {

std::array<double, kExperienceOutputs> residual_of(const ExperienceRecord& r,
                                                   const StatePrediction& p, double threshold) {
  return experience_residual(r.experienced, p.r2d, r.rigid.gp.mean, p.p_deform, threshold);
}

// One log replayed into `mem`: f(s, weights) at every state with a
// prediction and appearance, weighed on what was taken in before it.
template <typename F>
void replay_log(const std::vector<ExperienceRecord>& recs,
                const std::vector<StatePrediction>& offline, const AppearanceReplayOptions& o,
                AppearanceMemory* mem, ExperienceReplayStats* st, F&& f) {
  const std::vector<double> d = path_distance(recs);
  double lx = 1e300, ly = 1e300, lyaw = 0;
  size_t next = 0;
  for (size_t s = 0; s < recs.size(); ++s) {
    while (next < s && d[next] <= d[s] - o.horizon) {
      const ExperienceRecord& r = recs[next];
      const bool spaced = std::hypot(r.x - lx, r.y - ly) >= o.spacing ||
                          std::fabs(std::remainder(r.yaw - lyaw, 2.0 * M_PI)) >= 0.05;
      if (offline[next].valid && r.rigid.appearance_valid && d[next] < o.take_until && spaced &&
          mem->add(r.rigid.appearance.data(), r.utime,
                   residual_of(r, offline[next], o.threshold))) {
        ++st->taken_in;
        lx = r.x;
        ly = r.y;
        lyaw = r.yaw;
      }
      ++next;
    }
    if (!offline[s].valid) continue;
    ++st->predicted;
    if (!recs[s].rigid.appearance_valid) continue;
    AppearanceWeights w;
    if (mem->weigh(recs[s].rigid.appearance.data(), &w) > 0) ++st->conditioned;
    f(s, w);
  }
}

}  // namespace

std::vector<StatePrediction> replay_with_appearance(const std::vector<ExperienceRecord>& recs,
                                                    const std::vector<StatePrediction>& offline,
                                                    const AppearanceKernel& kernel,
                                                    const AppearanceSpec& spec,
                                                    const AppearanceReplayOptions& o,
                                                    ExperienceReplayStats* stats) {
  ExperienceReplayStats st;
  std::vector<StatePrediction> out = offline;
  AppearanceMemory mem(kernel, spec);
  ExperienceCorrection c;
  replay_log(recs, offline, o, &mem, &st, [&](size_t s, const AppearanceWeights& w) {
    if (w.prototypes == 0) return;
    kernel.correct(w, &c);
    StatePrediction& p = out[s];
    apply_experience(c, p.r2d.data(), p.r2d_sd.data(), &p.p_deform);
  });
  if (stats) *stats = st;
  return out;
}

AppearanceKernel learn_appearance_kernel(const std::vector<ExperienceRecord>& recs,
                                         const std::vector<StatePrediction>& offline,
                                         const AppearanceSpec& spec,
                                         const AppearanceReplayOptions& o,
                                         AppearanceLearnReport* report) {
  AppearanceLearnReport rep;
  AppearanceKernel k;
  // Each descriptor's unit: its robust spread over the training states.
  std::vector<std::vector<double>> v(kAppearanceDescriptors);
  for (size_t i = 0; i < recs.size(); ++i) {
    if (!offline[i].valid || !recs[i].rigid.appearance_valid) continue;
    ++rep.states;
    for (int d = 0; d < kAppearanceDescriptors; ++d) v[d].push_back(recs[i].rigid.appearance[d]);
  }
  if (rep.states < 200)
    throw std::runtime_error("appearance experience: " + std::to_string(rep.states) +
                             " training states with appearance and a held-out prediction (200 "
                             "needed): do the training logs carry colour?");
  auto median = [](std::vector<double> x) {
    std::nth_element(x.begin(), x.begin() + static_cast<std::ptrdiff_t>(x.size() / 2), x.end());
    return x[x.size() / 2];
  };
  for (int d = 0; d < kAppearanceDescriptors; ++d) {
    const double m = median(v[d]);
    std::vector<double> dev(v[d].size());
    for (size_t i = 0; i < dev.size(); ++i) dev[i] = std::fabs(v[d][i] - m);
    k.scale[d] = std::max(1.4826 * median(dev), 1e-6);
  }
  // Every (length, prior count): each log replayed from an empty store, the
  // correction on each state against its residual. A length's score sums
  // over the outputs its best prior count's share of the squared residual
  // left (states without a prototype near keep all of theirs).
  const std::vector<double> lengths = {0.25, 0.35, 0.5, 0.7, 1.0, 1.4, 2.0};
  const std::vector<double> lambdas = {1, 3, 10, 30, 100, 300, 1000};
  rep.lengths_tried = lengths;
  struct Choice {
    double score = 1e300, length = 1;
    std::array<double, kExperienceOutputs> lambda{}, share{}, before{}, after{};
    long long conditioned = 0;
  } best;
  for (double L : lengths) {
    k.length = L;
    // Per output and prior count: sums of r^2, r c and c^2.
    std::vector<std::array<double, 3>> acc(kExperienceOutputs * lambdas.size(), {0, 0, 0});
    std::array<double, kExperienceOutputs> r2{};
    ExperienceReplayStats st;
    for_each_log(
        recs, offline,
        [&](const std::vector<ExperienceRecord>& run, const std::vector<StatePrediction>& off) {
          AppearanceMemory mem(k, spec);
          replay_log(run, off, o, &mem, &st, [&](size_t s, const AppearanceWeights& w) {
            const auto res = residual_of(run[s], off[s], o.threshold);
            for (int q = 0; q < kExperienceOutputs; ++q) {
              r2[q] += res[q] * res[q];
              if (w.prototypes == 0) continue;
              for (size_t li = 0; li < lambdas.size(); ++li) {
                const double c = w.sum[q] / (lambdas[li] + w.count);
                auto& a = acc[q * lambdas.size() + li];
                a[1] += res[q] * c;
                a[2] += c * c;
              }
            }
          });
        });
    Choice ch;
    ch.length = L;
    ch.score = 0;
    ch.conditioned = st.conditioned;
    for (int q = 0; q < kExperienceOutputs; ++q) {
      double left = r2[q];
      ch.lambda[q] = lambdas.back();
      ch.share[q] = 0;
      for (size_t li = 0; li < lambdas.size(); ++li) {
        const auto& a = acc[q * lambdas.size() + li];
        const double sh = a[2] > 0 ? std::clamp(a[1] / a[2], 0.0, 1.0) : 0.0;
        const double l = r2[q] - 2 * sh * a[1] + sh * sh * a[2];
        if (l < left) {
          left = l;
          ch.lambda[q] = lambdas[li];
          ch.share[q] = sh;
        }
      }
      ch.before[q] = r2[q];
      ch.after[q] = left;
      ch.score += r2[q] > 0 ? left / r2[q] : 1.0;
    }
    if (ch.score < best.score) best = ch;
  }
  k.length = best.length;
  k.prior_count = best.lambda;
  k.share = best.share;
  rep.conditioned = best.conditioned;
  for (int q = 0; q < kExperienceOutputs; ++q) {
    const double n = static_cast<double>(rep.states);
    rep.mse_before[q] = best.before[q] / n;
    rep.mse_after[q] = best.after[q] / n;
  }
  if (report) *report = rep;
  return k;
}

}  // namespace r2d
