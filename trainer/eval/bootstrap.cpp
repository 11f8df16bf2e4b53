#include "eval/bootstrap.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <random>

#include "eval/r2d_eval.hpp"

namespace r2d {

namespace {

// States grouped by block, in order of first appearance.
std::vector<std::vector<size_t>> group(const std::vector<long long>& block) {
  std::map<long long, size_t> id;
  std::vector<std::vector<size_t>> g;
  for (size_t i = 0; i < block.size(); ++i) {
    auto it = id.find(block[i]);
    if (it == id.end()) {
      it = id.emplace(block[i], g.size()).first;
      g.emplace_back();
    }
    g[it->second].push_back(i);
  }
  return g;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double k = p * static_cast<double>(v.size() - 1);
  const size_t i = static_cast<size_t>(std::floor(k));
  const size_t j = std::min(v.size() - 1, i + 1);
  return v[i] + (k - static_cast<double>(i)) * (v[j] - v[i]);
}

// Replicates of a statistic computed from per-block sums: stat(sum over
// drawn blocks of each column).
template <typename Stat>
Interval from_block_sums(const std::vector<std::vector<double>>& sums, const BootstrapOptions& o,
                         Stat stat) {
  Interval out;
  const size_t nb = sums.size();
  if (nb == 0) return {NAN, NAN, NAN};
  const size_t cols = sums[0].size();
  std::vector<double> total(cols, 0.0);
  for (const auto& s : sums)
    for (size_t c = 0; c < cols; ++c) total[c] += s[c];
  out.value = stat(total);
  std::mt19937_64 rng(o.seed);
  std::uniform_int_distribution<size_t> pick(0, nb - 1);
  std::vector<double> reps;
  reps.reserve(o.replicates);
  for (int r = 0; r < o.replicates; ++r) {
    std::fill(total.begin(), total.end(), 0.0);
    for (size_t k = 0; k < nb; ++k) {
      const auto& s = sums[pick(rng)];
      for (size_t c = 0; c < cols; ++c) total[c] += s[c];
    }
    const double v = stat(total);
    if (std::isfinite(v)) reps.push_back(v);
  }
  out.lo = percentile(reps, 0.025);
  out.hi = percentile(reps, 0.975);
  return out;
}

}  // namespace

std::vector<long long> time_blocks(const std::vector<int64_t>& utime,
                                   const std::vector<int>& log_index, double block_seconds) {
  std::map<int, int64_t> first;
  for (size_t i = 0; i < utime.size(); ++i) {
    auto it = first.find(log_index[i]);
    if (it == first.end() || utime[i] < it->second) first[log_index[i]] = utime[i];
  }
  std::vector<long long> b(utime.size());
  const double us = block_seconds * 1e6;
  for (size_t i = 0; i < utime.size(); ++i) {
    const auto k = static_cast<long long>(
        std::floor(static_cast<double>(utime[i] - first[log_index[i]]) / us));
    b[i] = static_cast<long long>(log_index[i]) * 1'000'000'000LL + k;
  }
  return b;
}

size_t count_blocks(const std::vector<long long>& block) { return group(block).size(); }

Interval bootstrap_rms(const std::vector<double>& e, const std::vector<long long>& block,
                       const BootstrapOptions& o) {
  const auto g = group(block);
  std::vector<std::vector<double>> sums(g.size(), std::vector<double>(2, 0.0));
  for (size_t k = 0; k < g.size(); ++k) {
    for (size_t i : g[k]) {
      sums[k][0] += e[i] * e[i];
      sums[k][1] += 1;
    }
  }
  return from_block_sums(sums, o, [](const std::vector<double>& t) {
    return t[1] > 0 ? std::sqrt(t[0] / t[1]) : NAN;
  });
}

Interval bootstrap_rms_ratio(const std::vector<double>& a, const std::vector<double>& b,
                             const std::vector<long long>& block, const BootstrapOptions& o) {
  const auto g = group(block);
  std::vector<std::vector<double>> sums(g.size(), std::vector<double>(2, 0.0));
  for (size_t k = 0; k < g.size(); ++k) {
    for (size_t i : g[k]) {
      sums[k][0] += a[i] * a[i];
      sums[k][1] += b[i] * b[i];
    }
  }
  return from_block_sums(sums, o, [](const std::vector<double>& t) {
    return t[1] > 0 ? std::sqrt(t[0] / t[1]) : NAN;
  });
}

Interval bootstrap_mean(const std::vector<double>& x, const std::vector<long long>& block,
                        const BootstrapOptions& o) {
  const auto g = group(block);
  std::vector<std::vector<double>> sums(g.size(), std::vector<double>(2, 0.0));
  for (size_t k = 0; k < g.size(); ++k) {
    for (size_t i : g[k]) {
      sums[k][0] += x[i];
      sums[k][1] += 1;
    }
  }
  return from_block_sums(sums, o,
                         [](const std::vector<double>& t) { return t[1] > 0 ? t[0] / t[1] : NAN; });
}

Interval bootstrap_auc(const std::vector<double>& score, const std::vector<int>& label,
                       const std::vector<long long>& block, const BootstrapOptions& o) {
  Interval out;
  out.value = roc_auc(score, label);
  const auto g = group(block);
  if (g.empty()) return {NAN, NAN, NAN};
  std::mt19937_64 rng(o.seed);
  std::uniform_int_distribution<size_t> pick(0, g.size() - 1);
  std::vector<double> reps, s;
  std::vector<int> l;
  for (int r = 0; r < o.replicates; ++r) {
    s.clear();
    l.clear();
    for (size_t k = 0; k < g.size(); ++k) {
      for (size_t i : g[pick(rng)]) {
        s.push_back(score[i]);
        l.push_back(label[i]);
      }
    }
    const double v = roc_auc(s, l);
    if (std::isfinite(v)) reps.push_back(v);
  }
  out.lo = percentile(reps, 0.025);
  out.hi = percentile(reps, 0.975);
  return out;
}

}  // namespace r2d
