#include "dataset.hpp"

#include <cmath>
#include <map>

#include "core/r2d_tte.hpp"

namespace r2d {

bool deformation_label(const ExperienceRecord& r, double threshold) {
  return max_abs_diff(r.rigid.gp.mean, r.experienced) > threshold;
}

R2dDataset build_dataset(const std::vector<ExperienceRecord>& recs, double threshold) {
  R2dDataset ds;
  std::map<std::array<double, kR2dInputs>, size_t> seen;
  std::vector<std::array<double, kR2dInputs>> X;
  std::vector<std::array<double, kR2dOutputs>> Y;
  std::vector<double> count;
  double att_var = 0;
  for (const ExperienceRecord& r : recs) {
    std::array<double, kR2dInputs> x;
    if (!r2d_features(r.rigid, &x)) {
      ++ds.without_features;
      continue;
    }
    ++ds.states;
    att_var += r.attitude_var;
    std::array<double, kR2dOutputs> y;
    for (int a = 0; a < kNumAngles; ++a) y[a] = r.experienced[a] - r.rigid.gp.mean[a];
    const bool lab = deformation_label(r, threshold);
    y[kR2dOutputs - 1] = lab ? 1.0 : 0.0;
    ds.deformed += lab;
    const auto it = seen.find(x);
    if (it == seen.end()) {
      seen.emplace(x, X.size());
      X.push_back(x);
      Y.push_back(y);
      count.push_back(1);
    } else {
      // A running mean of the repeated input's targets.
      const size_t i = it->second;
      count[i] += 1;
      for (int q = 0; q < kR2dOutputs; ++q) Y[i][q] += (y[q] - Y[i][q]) / count[i];
    }
  }
  const int N = static_cast<int>(X.size());
  ds.unique = N;
  for (int d = 0; d < kR2dInputs; ++d) {
    double s = 0, s2 = 0;
    for (const auto& x : X) s += x[d];
    ds.in_mean[d] = N ? s / N : 0;
    for (const auto& x : X) s2 += (x[d] - ds.in_mean[d]) * (x[d] - ds.in_mean[d]);
    ds.in_std[d] = N > 1 ? std::sqrt(s2 / (N - 1)) : 1;
    if (!(ds.in_std[d] > 1e-12)) ds.in_std[d] = 1;
  }
  for (int q = 0; q < kR2dOutputs; ++q) {
    double s = 0, s2 = 0;
    for (const auto& y : Y) s += y[q];
    ds.out_mean[q] = N ? s / N : 0;
    for (const auto& y : Y) s2 += (y[q] - ds.out_mean[q]) * (y[q] - ds.out_mean[q]);
    ds.out_std[q] = N > 1 ? std::sqrt(s2 / (N - 1)) : 1;
    if (!(ds.out_std[q] > 1e-12)) ds.out_std[q] = 1;
  }
  const double att = ds.states ? att_var / static_cast<double>(ds.states) : 0;
  for (int q = 0; q < kR2dOutputs; ++q) {
    const double share = 0.02;  // of the output's variance
    double f = share;
    if (q < 2) f = std::max(f, att / (ds.out_std[q] * ds.out_std[q]));
    ds.noise_floor[q] = std::min(f, 0.9);
  }
  ds.data.X.resize(N, kR2dInputs);
  ds.data.Y.resize(N, kR2dOutputs);
  ds.data.count.resize(N);
  for (int i = 0; i < N; ++i) {
    for (int d = 0; d < kR2dInputs; ++d) ds.data.X(i, d) = (X[i][d] - ds.in_mean[d]) / ds.in_std[d];
    for (int q = 0; q < kR2dOutputs; ++q)
      ds.data.Y(i, q) = (Y[i][q] - ds.out_mean[q]) / ds.out_std[q];
    ds.data.count[i] = count[i];
  }
  return ds;
}

}  // namespace r2d
