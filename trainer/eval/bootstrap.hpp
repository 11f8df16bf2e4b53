// Block-bootstrap confidence intervals for per-state error statistics.
// Consecutive states of a traverse share their errors (the localisation's
// attitude error is correlated over seconds, neighbouring states stand on
// the same map cells), so states are resampled in blocks of consecutive
// time, never one by one: each replicate draws as many blocks as the
// sample has, with replacement, and recomputes the statistic on the states
// of the drawn blocks. Paired statistics (one method against another)
// resample both on the same blocks. Intervals are the 2.5 % and 97.5 %
// percentiles of the replicates; the same seed gives the same intervals.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace r2d {

// Block of each state: floor((utime - first utime of its log) / block), with
// the log index kept apart (block ids never mix logs).
std::vector<long long> time_blocks(const std::vector<int64_t>& utime,
                                   const std::vector<int>& log_index, double block_seconds);

struct Interval {
  double value = 0, lo = 0, hi = 0;  // the statistic on the sample, and its interval
};

struct BootstrapOptions {
  int replicates = 1000;
  unsigned seed = 1;
};

// RMS of e over the states, with its interval. e: one error per state,
// block: each state's block (any ids). NAN everywhere when e is empty.
Interval bootstrap_rms(const std::vector<double>& e, const std::vector<long long>& block,
                       const BootstrapOptions& o);

// RMS(a) / RMS(b) on the same states, both resampled on the same blocks.
Interval bootstrap_rms_ratio(const std::vector<double>& a, const std::vector<double>& b,
                             const std::vector<long long>& block, const BootstrapOptions& o);

// The mean of x over the states (a rate, for x in {0, 1}), with its
// interval. NAN everywhere when x is empty.
Interval bootstrap_mean(const std::vector<double>& x, const std::vector<long long>& block,
                        const BootstrapOptions& o);

// ROC AUC of score against label (ties half), resampled in blocks; NAN
// when a replicate lacks a class is skipped (the interval then rests on
// the replicates that have both).
Interval bootstrap_auc(const std::vector<double>& score, const std::vector<int>& label,
                       const std::vector<long long>& block, const BootstrapOptions& o);

// The number of distinct blocks (what the intervals rest on).
size_t count_blocks(const std::vector<long long>& block);

}  // namespace r2d
