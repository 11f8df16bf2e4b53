// Input selection on held-out folds (trainer/learn/input_selection.hpp) and
// the per-output input mask the fit honours: on synthetic data whose
// dependence is known exactly, the selection must find the inputs an output
// depends on (a product of two of eight, a linear one) and none for pure
// noise; a masked input must leave its output's fit untouched.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <random>

#include "learn/fit.hpp"
#include "learn/input_selection.hpp"
#include "study/study.hpp"

namespace {

constexpr int kD = 8, kQ = 3;

// N rows in three contiguous folds; inputs AR(1) in row order (as along a
// drive); output 0 = tanh(x2) * [x5 > 0], output 1 = noise only, output 2 =
// 0.8 x0; noise sd 0.3 on each.
r2d::gp::MoData synthetic(int N, unsigned seed, std::vector<int>* fold) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, 1);
  r2d::gp::MoData d;
  d.X.resize(N, kD);
  d.Y.resize(N, kQ);
  d.count = r2d::gp::Vector::Ones(N);
  std::array<double, kD> z{};
  const double a = 0.5, b = std::sqrt(1 - a * a);
  for (int i = 0; i < N; ++i) {
    for (int k = 0; k < kD; ++k) {
      z[k] = a * z[k] + b * g(rng);
      d.X(i, k) = z[k];
    }
    d.Y(i, 0) = std::tanh(z[2]) * (z[5] > 0 ? 1.0 : 0.0) + 0.3 * g(rng);
    d.Y(i, 1) = 0.3 * g(rng);
    d.Y(i, 2) = 0.8 * z[0] + 0.3 * g(rng);
  }
  fold->resize(N);
  for (int i = 0; i < N; ++i) (*fold)[i] = std::min(2, 3 * i / N);
  return d;
}

std::vector<int> chosen(const std::vector<uint8_t>& mask, int q) {
  std::vector<int> s;
  for (int k = 0; k < kD; ++k)
    if (mask[static_cast<size_t>(q) * kD + k]) s.push_back(k);
  return s;
}

r2d::InputSelectionOptions options() {
  r2d::InputSelectionOptions o;
  o.max_points = 200;
  o.max_scored = 600;
  o.threads = 1;
  return o;
}

}  // namespace

TEST(InputSelection, GreedyFindsWhatEachOutputDependsOnAndNothingInNoise) {
  std::vector<int> fold;
  const r2d::gp::MoData d = synthetic(1200, 3, &fold);
  std::vector<int> rows(1200);
  std::iota(rows.begin(), rows.end(), 0);
  r2d::InputSelectionReport rep;
  const auto mask = r2d::select_inputs(d, fold, 3, rows, options(), &rep, {});
  for (int q = 0; q < kQ; ++q)
    std::printf("output %d: %s\n", q, r2d::selection_text(rep.outputs[q], {}).c_str());
  EXPECT_EQ(chosen(mask, 0), (std::vector<int>{2, 5}));
  EXPECT_TRUE(chosen(mask, 1).empty());
  EXPECT_EQ(chosen(mask, 2), (std::vector<int>{0}));
  // The reported path: each join lowered the held-out error.
  ASSERT_EQ(rep.outputs[0].ratio.size(), 2u);
  EXPECT_LT(rep.outputs[0].ratio[1], rep.outputs[0].ratio[0]);
  EXPECT_LT(rep.outputs[2].ratio[0], 0.5);  // 0.8 x0 over noise 0.3: most of the variance
  EXPECT_EQ(rep.folds, 3);
}

TEST(InputSelection, RefusesRowsWithoutFolds) {
  std::vector<int> fold;
  const r2d::gp::MoData d = synthetic(300, 5, &fold);
  std::vector<int> rows(300);
  std::iota(rows.begin(), rows.end(), 0);
  std::vector<int> one(300, 0);
  EXPECT_THROW(r2d::select_inputs(d, one, 1, rows, options(), nullptr, {}), std::runtime_error);
  fold.pop_back();
  EXPECT_THROW(r2d::select_inputs(d, fold, 3, rows, options(), nullptr, {}), std::runtime_error);
}

// The mask in the fit: a switched-off input gets no linear coefficient and
// its smoothing lengths stay at the upper bound, outside the optimiser (so
// never reported as pinned); the others are fitted as without a mask.
TEST(InputMask, SwitchedOffInputsHaveNoCoefficientAndFixedLengths) {
  std::vector<int> fold;
  const r2d::gp::MoData d = synthetic(600, 6, &fold);
  std::vector<uint8_t> mask(kQ * kD, 1);
  for (int k = 0; k < kD; ++k) mask[static_cast<size_t>(2) * kD + k] = k == 0;
  const auto lin = r2d::fit_linear_mean(d, {}, 1.0, mask);
  const auto full = r2d::fit_linear_mean(d, {}, 1.0);
  for (int k = 1; k < kD; ++k) EXPECT_EQ(lin[2 * (kD + 1) + 1 + k], 0.0) << k;
  EXPECT_NEAR(lin[2 * (kD + 1) + 1], 0.8, 0.05);
  // Outputs without a switched-off input: the same system as unmasked.
  for (int k = 0; k <= kD; ++k) EXPECT_NEAR(lin[k], full[k], 1e-12) << k;

  r2d::R2dFitOptions o;
  o.inducing = 16;
  o.restarts = 1;
  o.max_evals = 30;
  o.threads = 1;
  o.opt_spacing = 0;
  o.opt_points = 300;
  o.input_mask = mask;
  r2d::R2dFitReport rep;
  r2d::fit_r2d(r2d::residual_of(d, lin), o, &rep, {});
  EXPECT_EQ(rep.hyperparameters,
            r2d::gp::ConvParams(kQ, o.latent, kD).size() - o.latent * (kD - 1));
  for (const auto& p : rep.pinned)
    if (p.name.rfind("len[q=2,", 0) == 0) {
      EXPECT_NE(p.name.find("d=0]"), std::string::npos) << p.name;
    }
  // ARD's relevance of a switched-off input: its length is the upper bound.
  for (int k = 1; k < kD; ++k) EXPECT_LT(rep.relevance[2 * kD + k], 0.1) << k;
  o.tie_smoothing = true;
  EXPECT_THROW(r2d::fit_r2d(r2d::residual_of(d, lin), o, &rep, {}), std::runtime_error);
}

// The study's row key: each way of choosing has its own fit.
TEST(InputSelection, StudyRowKeyParsesAndHasItsOwnFit) {
  r2d::TrainSpec base;
  r2d::StudyRow row;
  std::string err;
  std::vector<std::string> keys{r2d::study_fit_key(base)};
  for (const char* v : {"greedy", "union"}) {
    ASSERT_TRUE(r2d::parse_study_row(std::string("s:select=") + v, base, &row, &err)) << err;
    EXPECT_NE(row.train.select_inputs, r2d::InputChoice::kAll) << v;
    const std::string k = r2d::study_fit_key(row.train);
    EXPECT_EQ(std::find(keys.begin(), keys.end(), k), keys.end()) << v;
    keys.push_back(k);
  }
  ASSERT_TRUE(r2d::parse_study_row("s:select=off", base, &row, &err)) << err;
  EXPECT_EQ(r2d::study_fit_key(row.train), keys[0]);
  EXPECT_FALSE(r2d::parse_study_row("s:select=on", base, &row, &err));
}
