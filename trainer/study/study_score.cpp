#include "study/study_score.hpp"

#include <algorithm>
#include <cmath>
#include <r2d/wheel_truth_t.hpp>
#include <unordered_map>

#include "eval/r2d_eval.hpp"
#include "eval/rigid_eval.hpp"

namespace r2d {

namespace {

constexpr double kDeg = 180.0 / M_PI;
const char* const kMaterial[5] = {"bedrock", "compact_soil", "loose_sand", "stable_rock",
                                  "unstable_rock"};
// Softer first: how ties between materials are broken.
constexpr int kSofter[5] = {4, 2, 1, 3, 0};

}  // namespace

const char* target_name(Target t) {
  return t == Target::kTruth ? "noise-free truth" : "experienced";
}

const char* split_family_name(int family) {
  switch (family) {
    case 0: return "all";
    case 1: return "ground";
    case 2: return "material";
    case 3: return "last seen from";
    default: return "driven before";
  }
}

int split_count(int family) {
  switch (family) {
    case 0: return 1;
    case 1: return 2;
    case 2: return 5;
    case 3: return 4;
    default: return 2;
  }
}

std::string split_name(int family, int index) {
  switch (family) {
    case 0: return "all";
    case 1: return index == 0 ? "rigid" : "deformable";
    case 2: return index >= 0 && index < 5 ? kMaterial[index] : "?";
    case 3: {
      static const char* const bins[4] = {"0-1 m", "1-2 m", "2-4 m", ">4 m"};
      return index >= 0 && index < 4 ? bins[index] : "?";
    }
    default: return index == 0 ? "new ground" : "re-driven";
  }
}

std::vector<int> driven_before(const std::vector<ExperienceRecord>& recs,
                               const std::vector<size_t>& idx) {
  // A spatial hash of every state by 0.15 m cell.
  constexpr double kCell = 0.15;
  constexpr int64_t kGap = 6'000'000;  // us
  std::unordered_map<int64_t, std::vector<size_t>> cells;
  // Unsigned: a cell left of or below the origin shifts its sign bit (a
  // signed left shift of a negative value is undefined).
  auto key = [](double x, double y) {
    const auto cx = static_cast<uint64_t>(static_cast<int64_t>(std::floor(x / kCell)));
    const auto cy = static_cast<uint64_t>(static_cast<int64_t>(std::floor(y / kCell)));
    return static_cast<int64_t>((cx << 32) ^ (cy & 0xffffffffu));
  };
  for (size_t i = 0; i < recs.size(); ++i) cells[key(recs[i].x, recs[i].y)].push_back(i);
  std::vector<int> out(idx.size(), 0);
  for (size_t k = 0; k < idx.size(); ++k) {
    const ExperienceRecord& r = recs[idx[k]];
    for (int dy = -1; dy <= 1 && !out[k]; ++dy) {
      for (int dx = -1; dx <= 1 && !out[k]; ++dx) {
        const auto it = cells.find(key(r.x + dx * kCell, r.y + dy * kCell));
        if (it == cells.end()) continue;
        for (size_t j : it->second) {
          const ExperienceRecord& q = recs[j];
          if (q.log_index == r.log_index && q.utime < r.utime - kGap &&
              std::hypot(q.x - r.x, q.y - r.y) < kCell) {
            out[k] = 1;
            break;
          }
        }
      }
    }
  }
  return out;
}

StateSplit split_of(const ExperienceRecord& r, bool by_truth, double threshold) {
  StateSplit s;
  s.ground = (by_truth ? truth_label(r, threshold) : paper_label(r, threshold)) ? 1 : 0;
  if (r.has_truth) {
    int count[5] = {0, 0, 0, 0, 0};
    for (int w = 0; w < 6; ++w)
      if (r.material[w] >= 0 && r.material[w] < 5) ++count[r.material[w]];
    if (count[wheel_truth_t::MATERIAL_UNSTABLE_ROCK] > 0) {
      s.material = wheel_truth_t::MATERIAL_UNSTABLE_ROCK;
    } else {
      int best = -1;
      for (int m : kSofter)
        if (best < 0 || count[m] > count[best]) best = m;
      s.material = best;
    }
  }
  if (std::isfinite(r.seen_distance))
    s.seen = r.seen_distance < 1 ? 0 : r.seen_distance < 2 ? 1 : r.seen_distance < 4 ? 2 : 3;
  return s;
}

namespace {

// The bounds of one method on the states ks (of idx) of one cell; q: an
// angle (two-sided) or kBoundMargin (one-sided: err = predicted - truth).
void score_bounds(const MethodPredictions& m, const std::vector<size_t>& idx,
                  const std::vector<size_t>& ks, const std::vector<double>& err_deg,
                  const std::vector<long long>& blocks, int q, const BootstrapOptions& boot,
                  ScoreCell* c) {
  auto sd = [&](size_t i) { return q == kBoundMargin ? m.margin_sd[i] : m.sd[i][q]; };
  c->has_bounds = true;
  double two = 0;
  for (size_t j = 0; j < ks.size(); ++j) two += 2 * sd(idx[ks[j]]) * kDeg;
  c->two_sd = two / static_cast<double>(ks.size());
  for (int kind = 0; kind < kBoundKinds; ++kind) {
    for (int l = 0; l < kBoundLevels; ++l) {
      std::vector<double> out(ks.size());
      double hw = 0;
      for (size_t j = 0; j < ks.size(); ++j) {
        const size_t i = idx[ks[j]];
        const double p = m.p_deform.empty() ? 0 : m.p_deform[i];
        const double h =
            m.bounds->multiplier(static_cast<BoundKind>(kind), l, m.rigid_bounds, p, q) * sd(i) *
            kDeg;
        hw += h;
        out[j] = (q == kBoundMargin ? err_deg[j] : std::fabs(err_deg[j])) > h ? 1 : 0;
      }
      c->half_width[kind][l] = hw / static_cast<double>(ks.size());
      c->outside[kind][l] = bootstrap_mean(out, blocks, boot);
    }
  }
}

}  // namespace

LogScore score_log(const std::string& name, const std::vector<ExperienceRecord>& recs,
                   const std::vector<uint8_t>& valid, const std::vector<MethodPredictions>& methods,
                   const ScoreOptions& o, const std::vector<double>& exp_margin) {
  LogScore out;
  out.log = name;
  out.states = static_cast<long long>(recs.size());
  out.has_truth = !recs.empty() &&
                  std::all_of(recs.begin(), recs.end(), [](const auto& r) { return r.has_truth; });
  std::vector<size_t> idx;
  for (size_t i = 0; i < recs.size(); ++i)
    if (valid[i]) idx.push_back(i);
  out.scored = static_cast<long long>(idx.size());
  std::vector<int64_t> ut;
  std::vector<int> li;
  std::vector<StateSplit> sp;
  for (size_t i : idx) {
    ut.push_back(recs[i].utime);
    li.push_back(recs[i].log_index);
    sp.push_back(split_of(recs[i], out.has_truth, o.threshold));
  }
  const std::vector<long long> blocks = time_blocks(ut, li, o.block_seconds);
  out.blocks = count_blocks(blocks);
  const std::vector<int> redriven = driven_before(recs, idx);
  auto member = [&](size_t k, int family, int split) {
    switch (family) {
      case 0: return true;
      case 1: return sp[k].ground == split;
      case 2: return sp[k].material == split;
      case 3: return sp[k].seen == split;
      default: return redriven[k] == split;
    }
  };
  // The states (positions in idx) of one split, their blocks, and how many
  // blocks there are.
  auto states_of = [&](int family, int split, std::vector<size_t>* ks, std::vector<long long>* b) {
    for (size_t k = 0; k < idx.size(); ++k)
      if (member(k, family, split)) ks->push_back(k);
    b->resize(ks->size());
    for (size_t j = 0; j < ks->size(); ++j) (*b)[j] = blocks[(*ks)[j]];
    return count_blocks(*b);
  };
  for (int t = 0; t < 2; ++t) {
    const Target target = static_cast<Target>(t);
    if (target == Target::kTruth && !out.has_truth) continue;
    for (int family = 0; family < kSplitFamilies; ++family) {
      if (family == 2 && !out.has_truth) continue;
      for (int split = 0; split < split_count(family); ++split) {
        std::vector<size_t> ks;
        std::vector<long long> b;
        const size_t nb = states_of(family, split, &ks, &b);
        if (ks.empty()) continue;
        for (int a = 0; a < kNumAngles; ++a) {
          // Errors of every method on these states.
          std::vector<std::vector<double>> err(methods.size(), std::vector<double>(ks.size()));
          for (size_t j = 0; j < ks.size(); ++j) {
            const ExperienceRecord& r = recs[idx[ks[j]]];
            const double y = target == Target::kTruth ? r.truth_deformed[a] : r.experienced[a];
            for (size_t m = 0; m < methods.size(); ++m)
              err[m][j] = (methods[m].mean[idx[ks[j]]][a] - y) * kDeg;
          }
          for (size_t m = 0; m < methods.size(); ++m) {
            ScoreCell c;
            c.method = methods[m].name;
            c.family = family;
            c.split = split;
            c.angle = a;
            c.target = target;
            c.n = static_cast<long long>(ks.size());
            c.blocks = nb;
            c.rmse = bootstrap_rms(err[m], b, o.boot);
            std::vector<double> ae(err[m].size());
            for (size_t j = 0; j < ae.size(); ++j) ae[j] = std::fabs(err[m][j]);
            c.p95 = percentile95(ae);
            const Interval none{NAN, NAN, NAN};
            c.vs_dem = m == 0 ? none : bootstrap_rms_ratio(err[m], err[0], b, o.boot);
            c.vs_kin = m == 1 ? none : bootstrap_rms_ratio(err[m], err[1], b, o.boot);
            if (!methods[m].sd.empty()) {
              long long in1 = 0, in2 = 0;
              for (size_t j = 0; j < ks.size(); ++j) {
                const double sd = methods[m].sd[idx[ks[j]]][a] * kDeg;
                in1 += std::fabs(err[m][j]) <= sd;
                in2 += std::fabs(err[m][j]) <= 2 * sd;
              }
              c.cover1 = static_cast<double>(in1) / static_cast<double>(ks.size());
              c.cover2 = static_cast<double>(in2) / static_cast<double>(ks.size());
            }
            if (methods[m].bounds != nullptr && !methods[m].sd.empty())
              score_bounds(methods[m], idx, ks, err[m], b, a, o.boot, &c);
            out.cells.push_back(c);
          }
        }
      }
    }
  }
  // The tip-over margin: all states and the ground splits.
  if (!exp_margin.empty()) {
    for (int family = 0; family < 2; ++family) {
      for (int split = 0; split < split_count(family); ++split) {
        std::vector<size_t> ks;
        std::vector<long long> b;
        const size_t nb = states_of(family, split, &ks, &b);
        if (ks.empty()) continue;
        std::vector<std::vector<double>> err(methods.size());
        for (size_t m = 0; m < methods.size(); ++m) {
          if (methods[m].margin.empty()) continue;
          for (size_t k : ks)
            err[m].push_back((methods[m].margin[idx[k]] - exp_margin[idx[k]]) * kDeg);
        }
        for (size_t m = 0; m < methods.size(); ++m) {
          if (err[m].empty()) continue;
          ScoreCell c;
          c.method = methods[m].name;
          c.family = family;
          c.split = split;
          c.angle = kBoundMargin;
          c.target = Target::kExperienced;
          c.n = static_cast<long long>(ks.size());
          c.blocks = nb;
          c.rmse = bootstrap_rms(err[m], b, o.boot);
          const Interval none{NAN, NAN, NAN};
          c.vs_dem =
              m == 0 || err[0].empty() ? none : bootstrap_rms_ratio(err[m], err[0], b, o.boot);
          c.vs_kin =
              m == 1 || err[1].empty() ? none : bootstrap_rms_ratio(err[m], err[1], b, o.boot);
          if (methods[m].bounds != nullptr && !methods[m].margin_sd.empty())
            score_bounds(methods[m], idx, ks, err[m], b, kBoundMargin, o.boot, &c);
          out.margin_cells.push_back(c);
        }
      }
    }
  }
  // The deformation probability.
  BootstrapOptions ab = o.boot;
  ab.replicates = o.auc_replicates;
  for (const MethodPredictions& m : methods) {
    if (m.p_deform.empty()) continue;
    for (int truth = 1; truth >= 0; --truth) {
      if (truth && !out.has_truth) continue;
      DeformScore d;
      d.method = m.name;
      d.against_truth = truth != 0;
      std::vector<double> s(idx.size());
      std::vector<int> l(idx.size());
      double bs = 0, base = 0;
      for (size_t k = 0; k < idx.size(); ++k) {
        const ExperienceRecord& r = recs[idx[k]];
        s[k] = m.p_deform[idx[k]];
        l[k] = truth ? truth_label(r, o.threshold) : paper_label(r, o.threshold);
        bs += (s[k] - l[k]) * (s[k] - l[k]);
        base += l[k];
        d.positives += l[k];
      }
      const double n = static_cast<double>(idx.size());
      d.negatives = static_cast<long long>(idx.size()) - d.positives;
      if (n > 0) {
        base /= n;
        d.brier = bs / n;
        d.brier_base = base * (1 - base);
      }
      d.auc = bootstrap_auc(s, l, blocks, ab);
      for (int bin = 0; bin < 10; ++bin) {
        ReliabilityBin rb;
        rb.lo = bin / 10.0;
        rb.hi = (bin + 1) / 10.0;
        double ps = 0, ls = 0;
        for (size_t k = 0; k < idx.size(); ++k) {
          if (s[k] < rb.lo || (s[k] >= rb.hi && bin < 9)) continue;
          ++rb.n;
          ps += s[k];
          ls += l[k];
        }
        if (rb.n > 0) {
          rb.mean_p = ps / static_cast<double>(rb.n);
          rb.observed = ls / static_cast<double>(rb.n);
        }
        d.bins.push_back(rb);
      }
      out.deform.push_back(d);
    }
  }
  return out;
}

const ScoreCell* find_cell(const LogScore& s, const std::string& method, int family, int split,
                           int angle, Target target) {
  for (const ScoreCell& c : s.cells)
    if (c.method == method && c.family == family && c.split == split && c.angle == angle &&
        c.target == target)
      return &c;
  return nullptr;
}

const ScoreCell* find_margin_cell(const LogScore& s, const std::string& method, int family,
                                  int split) {
  for (const ScoreCell& c : s.margin_cells)
    if (c.method == method && c.family == family && c.split == split) return &c;
  return nullptr;
}

}  // namespace r2d
