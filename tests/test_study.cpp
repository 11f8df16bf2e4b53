// The study's statistics against cases worked by hand: block-bootstrap
// intervals, paired ratios, block ids, AUC; the calibration's variance
// model and shrinkage on synthetic data with a known answer; the study's
// row specifications.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "eval/bootstrap.hpp"
#include "eval/r2d_eval.hpp"
#include "learn/calibration.hpp"
#include "learn/experience_learning.hpp"
#include "learn/fit.hpp"
#include "study/study.hpp"
#include "study/study_score.hpp"
#include "support/small_model.hpp"

namespace {

using r2d::BootstrapOptions;
using r2d::Interval;

}  // namespace

// Two blocks, A = {1, 1} and B = {3}: a replicate draws two blocks, so it is
// AA (RMS 1), BB (RMS 3) or AB / BA (RMS sqrt(11 / 3)) with probabilities
// 1/4, 1/4, 1/2. The 2.5 % and 97.5 % percentiles are therefore 1 and 3.
TEST(Bootstrap, TwoBlocksGiveTheHandComputedInterval) {
  const std::vector<double> e = {1, 1, 3};
  const std::vector<long long> b = {7, 7, 9};
  BootstrapOptions o;
  o.replicates = 4000;
  const Interval i = r2d::bootstrap_rms(e, b, o);
  EXPECT_NEAR(i.value, std::sqrt(11.0 / 3.0), 1e-12);
  EXPECT_DOUBLE_EQ(i.lo, 1.0);
  EXPECT_DOUBLE_EQ(i.hi, 3.0);
  // Resampling states one by one would be another distribution: with
  // three singleton blocks the all-ones replicate (RMS 1) has probability
  // 8/27 and the upper percentile is again 3, but the median is lower.
  EXPECT_EQ(r2d::count_blocks(b), 2u);
}

TEST(Bootstrap, IdenticalBlocksGiveAZeroWidthInterval) {
  std::vector<double> e;
  std::vector<long long> b;
  for (int k = 0; k < 10; ++k) {
    for (double v : {0.5, -1.5, 2.0}) {
      e.push_back(v);
      b.push_back(k);
    }
  }
  const Interval i = r2d::bootstrap_rms(e, b, BootstrapOptions{});
  const double rms = std::sqrt((0.25 + 2.25 + 4.0) / 3.0);
  EXPECT_NEAR(i.value, rms, 1e-12);
  EXPECT_NEAR(i.lo, rms, 1e-12);
  EXPECT_NEAR(i.hi, rms, 1e-12);
}

// Pairing: where one method's error is a fixed multiple of the other's,
// the ratio is exact in every replicate, however unequal the blocks are.
// Resampled independently the same data gives a wide interval.
TEST(Bootstrap, PairedRatioRemovesTheSharedBlockVariation) {
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0, 1);
  std::vector<double> a, b2;
  std::vector<long long> blk;
  for (int k = 0; k < 40; ++k) {
    const double scale = std::exp(1.5 * g(rng));  // some blocks much harder than others
    for (int j = 0; j < 25; ++j) {
      const double e = scale * g(rng);
      a.push_back(0.8 * e);
      b2.push_back(e);
      blk.push_back(k);
    }
  }
  const Interval r = r2d::bootstrap_rms_ratio(a, b2, blk, BootstrapOptions{});
  EXPECT_NEAR(r.value, 0.8, 1e-12);
  EXPECT_NEAR(r.lo, 0.8, 1e-12);
  EXPECT_NEAR(r.hi, 0.8, 1e-12);
  // The unpaired view: each RMS has a wide interval of its own.
  const Interval ia = r2d::bootstrap_rms(a, blk, BootstrapOptions{});
  const Interval ib = r2d::bootstrap_rms(b2, blk, BootstrapOptions{});
  EXPECT_GT(ia.lo / ib.hi, 0.0);
  EXPECT_LT(ia.lo / ib.hi, 0.6);  // a naive ratio of intervals would say [< 0.6, > 1.1]
  EXPECT_GT(ia.hi / ib.lo, 1.1);
}

TEST(Bootstrap, SameSeedSameIntervalAndAucValueIsTheSampleAuc) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> s, e;
  std::vector<int> l;
  std::vector<long long> b;
  for (int i = 0; i < 600; ++i) {
    l.push_back(u(rng) < 0.3);
    s.push_back(u(rng) + 0.5 * l.back());
    e.push_back(u(rng) - 0.5);
    b.push_back(i / 20);
  }
  BootstrapOptions o;
  o.replicates = 300;
  const Interval x = r2d::bootstrap_rms(e, b, o), y = r2d::bootstrap_rms(e, b, o);
  EXPECT_EQ(x.lo, y.lo);
  EXPECT_EQ(x.hi, y.hi);
  const Interval auc = r2d::bootstrap_auc(s, l, b, o);
  EXPECT_DOUBLE_EQ(auc.value, r2d::roc_auc(s, l));
  EXPECT_LT(auc.lo, auc.value);
  EXPECT_GT(auc.hi, auc.value);
}

TEST(Bootstrap, TimeBlocksAreSecondsOfEachLogNeverMixed) {
  const int64_t t0 = 1'000'000'000;
  const std::vector<int64_t> ut = {t0,      t0 + 1'999'999, t0 + 2'000'000, t0 + 5'100'000,
                                   t0 + 50, t0 + 2'500'000};
  const std::vector<int> li = {0, 0, 0, 0, 1, 1};
  const auto b = r2d::time_blocks(ut, li, 2.0);
  EXPECT_EQ(b[0], b[1]);
  EXPECT_NE(b[1], b[2]);
  EXPECT_EQ(b[3] - b[0], 2);
  EXPECT_NE(b[4], b[0]);  // the other log's first block
  EXPECT_EQ(b[5] - b[4], 1);
  EXPECT_EQ(r2d::count_blocks(b), 5u);
}

// Residuals drawn with a known variance var = 2 v + 0.5 s^2 + 0.1 p + 0.01:
// maximum likelihood recovers the four terms.
TEST(Calibration, VarianceModelRecoversKnownTerms) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> g(0, 1);
  std::vector<double> e, w;
  std::vector<std::array<double, 4>> f;
  for (int i = 0; i < 60000; ++i) {
    const double v = 0.05 * u(rng), s2 = 0.2 * u(rng), p = u(rng) < 0.2 ? u(rng) : 0.0;
    const double var = 2 * v + 0.5 * s2 + 0.1 * p + 0.01;
    e.push_back(std::sqrt(var) * g(rng));
    f.push_back({v, s2, p, 1.0});
    w.push_back(1.0);
  }
  const auto c = r2d::fit_variance_model(e, f, w);
  EXPECT_NEAR(c[0], 2.0, 0.25);
  EXPECT_NEAR(c[1], 0.5, 0.06);
  EXPECT_NEAR(c[2], 0.1, 0.02);
  EXPECT_NEAR(c[3], 0.01, 0.004);
  // A term the residuals do not depend on is driven to (nearly) zero.
  std::vector<std::array<double, 4>> f2 = f;
  std::vector<double> e2(e.size());
  for (size_t i = 0; i < e.size(); ++i) e2[i] = std::sqrt(0.5 * f[i][1] + 0.01) * g(rng);
  const auto c2 = r2d::fit_variance_model(e2, f2, w);
  EXPECT_LT(c2[0], 0.05);
  EXPECT_LT(c2[2], 0.005);
  EXPECT_NEAR(c2[1], 0.5, 0.05);
}

// The split-conformal multiplier by hand: the ceil((n + 1) c)-th smallest
// score; a row's weight counts as that many states; past the last score,
// the largest; nothing, NAN.
TEST(Conformal, MultiplierIsTheRankedScoreAndWeightsCountAsStates) {
  std::vector<double> s, w;
  for (int i = 1; i <= 100; ++i) {
    s.push_back(101 - i);  // order does not matter
    w.push_back(1);
  }
  EXPECT_EQ(r2d::conformal_multiplier(s, w, 0.95), 96);    // ceil(101 * 0.95) = 96
  EXPECT_EQ(r2d::conformal_multiplier(s, w, 0.99), 100);   // ceil(99.99) = 100
  EXPECT_EQ(r2d::conformal_multiplier(s, w, 0.50), 51);    // ceil(50.5) = 51
  EXPECT_EQ(r2d::conformal_multiplier(s, w, 0.999), 100);  // past the last: the largest
  // 98 states at score 1 as one row of weight 98: ceil(101 * 0.95) = 96 <= 98.
  EXPECT_EQ(r2d::conformal_multiplier({3, 1, 2}, {1, 98, 1}, 0.95), 1);
  // ceil(99.99) = 100: the cumulative weight is 98, 99, 100 at scores 1, 2, 3.
  EXPECT_EQ(r2d::conformal_multiplier({3, 1, 2}, {1, 98, 1}, 0.99), 3);
  // Rows of no weight and scores that are not numbers do not count.
  EXPECT_EQ(r2d::conformal_multiplier({5, NAN, 1}, {0, 1, 1}, 0.5), 1);
  EXPECT_TRUE(std::isnan(r2d::conformal_multiplier({}, {}, 0.95)));
}

// Split-conformal's guarantee, by Monte Carlo: scores from one heavy-tailed
// distribution (|t3| times a state's own scale, divided by that scale: the
// normalised score), n = 200 calibration scores per trial, and fresh states
// fall at or under the multiplier with probability between c and
// c + 1 / (n + 1) (Lei et al. 2018, Theorem 2.2), whatever the distribution.
TEST(Conformal, FreshStatesFallUnderTheMultiplierAsOftenAsTheTheoremSays) {
  std::mt19937 rng(5);
  std::student_t_distribution<double> t3(3);
  const int n = 200, trials = 3000, fresh = 20;
  for (double c : {0.95, 0.99}) {
    long long in = 0, total = 0;
    std::vector<double> s(n), w(n, 1.0);
    for (int t = 0; t < trials; ++t) {
      for (double& v : s) v = std::fabs(t3(rng));
      const double k = r2d::conformal_multiplier(s, w, c);
      for (int j = 0; j < fresh; ++j, ++total) in += std::fabs(t3(rng)) <= k;
    }
    const double cover = static_cast<double>(in) / static_cast<double>(total);
    std::printf("c %.2f: covered %.4f (theorem: %.4f to %.4f)\n", c, cover, c, c + 1.0 / (n + 1));
    // The Monte Carlo's own spread is about 0.002 at 0.95 (trials share k).
    EXPECT_GE(cover, c - 0.005);
    EXPECT_LE(cover, c + 1.0 / (n + 1) + 0.005);
  }
}

// The study's bound scores on states of known errors: Gaussian errors of
// each state's own sigma under the normal distribution's multipliers fall
// outside 5 % / 1 % of the time (two-sided angles; the one-sided margin
// likewise); the half-width is k times the mean sigma, beside 2 sigma.
TEST(Study, BoundScoresOfKnownErrors) {
  std::mt19937 rng(9);
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> u(0.5, 2.0);
  const int n = 40000;
  std::vector<r2d::ExperienceRecord> recs(n);
  r2d::MethodPredictions dem, kin, row;
  dem.name = "DEM-Kin";
  kin.name = "Kin-GP-VE";
  row.name = "paper";
  const r2d::R2dBounds normal = r2d::R2dBounds::normal();
  row.bounds = &normal;
  std::vector<double> exp_margin(n);
  double mean_sd = 0;
  for (int i = 0; i < n; ++i) {
    recs[i].utime = 1'000'000LL * i / 5;
    recs[i].log_index = 0;
    recs[i].x = -100 + 0.02 * i;  // a straight drive through the origin: never driven before
    recs[i].y = -0.5;
    r2d::Angles sd{}, mean{};
    for (int a = 0; a < 4; ++a) {
      sd[a] = 0.01 * u(rng);
      recs[i].experienced[a] = 0;
      mean[a] = sd[a] * g(rng);
    }
    mean_sd += sd[2];
    recs[i].rigid.gp.mean = recs[i].experienced;
    dem.mean.push_back(recs[i].experienced);
    kin.mean.push_back(recs[i].experienced);
    kin.sd.push_back(sd);
    row.mean.push_back(mean);
    row.sd.push_back(sd);
    row.p_deform.push_back(0);
    exp_margin[i] = 0.5;
    row.margin.push_back(0.5 + sd[0] * g(rng));
    row.margin_sd.push_back(sd[0]);
  }
  mean_sd /= n;
  const std::vector<uint8_t> valid(n, 1);
  r2d::ScoreOptions so;
  so.boot.replicates = 200;
  const r2d::LogScore s = r2d::score_log("known", recs, valid, {dem, kin, row}, so, exp_margin);
  const r2d::ScoreCell* c = r2d::find_cell(s, "paper", 0, 0, 2, r2d::Target::kExperienced);
  ASSERT_NE(c, nullptr);
  ASSERT_TRUE(c->has_bounds);
  EXPECT_NEAR(c->outside[0][0].value, 0.05, 0.005);
  EXPECT_NEAR(c->outside[0][1].value, 0.01, 0.003);
  EXPECT_LT(c->outside[0][0].lo, c->outside[0][0].value);
  EXPECT_GT(c->outside[0][0].hi, c->outside[0][0].value);
  EXPECT_NEAR(c->half_width[0][0], r2d::normal_bound_multiplier(0, 2) * mean_sd * 180 / M_PI, 1e-9);
  EXPECT_NEAR(c->two_sd, 2 * mean_sd * 180 / M_PI, 1e-9);
  // Kin-GP-VE without bounds (bounds null) has none.
  const r2d::ScoreCell* k = r2d::find_cell(s, "Kin-GP-VE", 0, 0, 2, r2d::Target::kExperienced);
  ASSERT_NE(k, nullptr);
  EXPECT_FALSE(k->has_bounds);
  const r2d::ScoreCell* m = r2d::find_margin_cell(s, "paper", 0, 0);
  ASSERT_NE(m, nullptr);
  EXPECT_NEAR(m->outside[0][0].value, 0.05, 0.005);  // one-sided 1.645 sigma
  EXPECT_NEAR(m->outside[0][1].value, 0.01, 0.003);
  EXPECT_EQ(r2d::find_margin_cell(s, "Kin-GP-VE", 0, 0), nullptr);  // no margins given
}

TEST(Study, RowSpecificationsParseAndBadOnesAreRefused) {
  r2d::TrainSpec base;
  r2d::StudyRow row;
  std::string err;
  ASSERT_TRUE(r2d::parse_study_row("N3:latent=3,inducing=32,calibration=off,inputs=oracle", base,
                                   &row, &err))
      << err;
  EXPECT_EQ(row.name, "N3");
  EXPECT_EQ(row.train.fit.latent, 3);
  EXPECT_EQ(row.train.fit.inducing, 32);
  EXPECT_FALSE(row.train.calibration.calibrate);
  EXPECT_EQ(row.train.data.inputs, r2d::R2dInputSet::kOracle);
  EXPECT_EQ(row.train.fit.restarts, base.fit.restarts);  // the rest from the base
  // Calibration alone shares the fit; dropping an input changes the data.
  r2d::StudyRow ext, uncal, dropped;
  ASSERT_TRUE(r2d::parse_study_row("e:inputs=extended", base, &ext, &err)) << err;
  ASSERT_TRUE(r2d::parse_study_row("u:inputs=extended,calibration=off", base, &uncal, &err));
  ASSERT_TRUE(r2d::parse_study_row("d:inputs=extended,drop=texture", base, &dropped, &err));
  EXPECT_EQ(r2d::study_fit_key(ext.train), r2d::study_fit_key(uncal.train));
  EXPECT_NE(r2d::study_fit_key(ext.train), r2d::study_fit_key(dropped.train));
  ASSERT_TRUE(r2d::parse_study_row("plain", base, &row, &err));
  EXPECT_EQ(row.spec, "");
  for (const char* bad : {"x:latent=0", "x:latent=two", "x:colour=red", ":latent=2", "a b:latent=2",
                          "x:scaling=log", "x:fallback=maybe"}) {
    EXPECT_FALSE(r2d::parse_study_row(bad, base, &row, &err)) << bad;
    EXPECT_FALSE(err.empty());
  }
  r2d::SensitivitySet s;
  ASSERT_TRUE(r2d::parse_sensitivity("att0.5:a.log,b.log:c.log", &s, &err)) << err;
  EXPECT_EQ(s.label, "att0.5");
  EXPECT_EQ(s.train, (std::vector<std::string>{"a.log", "b.log"}));
  EXPECT_EQ(s.eval, std::vector<std::string>{"c.log"});
  EXPECT_FALSE(r2d::parse_sensitivity("att0.5:a.log", &s, &err));
}

// The optimisation subset takes one state per window of opt_spacing
// seconds: no two chosen states of one log are closer than the windows
// allow, and logs are never mixed into one window.
TEST(Fit, OptimisationSubsetIsSpreadInTime) {
  std::vector<double> t;
  for (int i = 0; i < 20000; ++i) t.push_back(0.02 * i);  // 400 s at 50 Hz
  for (int i = 0; i < 5000; ++i) t.push_back(86400.0 + 0.02 * i);
  r2d::R2dFitOptions o;
  o.opt_spacing = 2.0;
  o.opt_points = 100000;
  std::mt19937 rng(1);
  auto idx = r2d::optimisation_subset(t, static_cast<int>(t.size()), o, rng);
  EXPECT_NEAR(static_cast<double>(idx.size()), 250.0, 2.0);  // 200 + 50 windows
  std::vector<double> chosen;
  for (int i : idx) chosen.push_back(t[i]);
  std::sort(chosen.begin(), chosen.end());
  int close = 0;
  for (size_t i = 1; i < chosen.size(); ++i) close += chosen[i] - chosen[i - 1] < 0.5;
  // Neighbours in adjacent windows are closer than 0.5 s one time in 32 (about 8
  // here); a random subset of the same size would have about 55 such gaps.
  EXPECT_LT(close, 25);
  // Capped at opt_points; and without times, a random subset of that size.
  o.opt_points = 60;
  EXPECT_EQ(r2d::optimisation_subset(t, static_cast<int>(t.size()), o, rng).size(), 60u);
  EXPECT_EQ(r2d::optimisation_subset({}, 1000, o, rng).size(), 60u);
  // A log too short for the spacing: the windows shrink so that there are
  // still 200 of them.
  std::vector<double> shortlog;
  for (int i = 0; i < 500; ++i) shortlog.push_back(0.02 * i);  // 10 s
  o.opt_points = 3000;
  EXPECT_NEAR(
      static_cast<double>(
          r2d::optimisation_subset(shortlog, static_cast<int>(shortlog.size()), o, rng).size()),
      200.0, 3.0);
}

// The residuals' decorrelation time against processes whose correlation is
// known: AR(1) residuals with correlation exp(-lag / tau) cross 1/e at tau
// (two logs a day apart, never paired); white noise decorrelates in the
// first 0.1 s bin; a residual that never decorrelates reports the longest
// lag looked at. And the fit's automatic spacing is that time.
TEST(Fit, DecorrelationTimeOfKnownProcesses) {
  std::mt19937 rng(41);
  std::normal_distribution<double> g(0, 1);
  auto series = [&](double tau, double rate, double seconds, double t0, std::vector<double>* t,
                    std::vector<double>* y) {
    const double phi = tau > 0 ? std::exp(-1.0 / (rate * tau)) : 0.0;
    double v = g(rng);
    for (int i = 0; i < static_cast<int>(rate * seconds); ++i) {
      t->push_back(t0 + i / rate);
      y->push_back(v);
      v = phi * v + std::sqrt(1 - phi * phi) * g(rng);
    }
  };
  auto data_of = [](const std::vector<std::vector<double>>& ys) {
    r2d::gp::MoData d;
    d.X = r2d::gp::Matrix::Zero(static_cast<int>(ys[0].size()), 1);
    d.Y.resize(static_cast<int>(ys[0].size()), static_cast<int>(ys.size()));
    for (size_t q = 0; q < ys.size(); ++q)
      for (size_t i = 0; i < ys[q].size(); ++i)
        d.Y(static_cast<int>(i), static_cast<int>(q)) = ys[q][i];
    d.count = r2d::gp::Vector::Ones(static_cast<int>(ys[0].size()));
    return d;
  };
  for (double tau : {0.5, 1.5, 3.0}) {
    std::vector<double> t, a, b, tb;
    series(tau, 20, 1500, 0, &t, &a);
    series(tau, 20, 500, 86400, &t, &a);
    series(tau, 20, 2000, 0, &tb, &b);
    const double got = r2d::decorrelation_time(t, data_of({a, b}), 2, 10.0);
    EXPECT_NEAR(got, tau, 0.1 * tau + 0.06) << tau;
  }
  std::vector<double> t, w, c;
  series(0, 50, 400, 0, &t, &w);
  EXPECT_NEAR(r2d::decorrelation_time(t, data_of({w}), 1, 10.0), 0.05, 1e-9);
  for (size_t i = 0; i < t.size(); ++i) c.push_back(t[i]);  // a ramp: correlated at every lag
  EXPECT_EQ(r2d::decorrelation_time(t, data_of({c}), 1, 10.0), 10.0);
  EXPECT_TRUE(std::isnan(r2d::decorrelation_time({}, data_of({w}), 1, 10.0)));
  // The fit's spacing with opt_spacing = auto: the measured time.
  std::vector<double> tt, y1, y2;
  series(1.5, 20, 600, 0, &tt, &y1);
  for (size_t i = 0; i < y1.size(); ++i) y2.push_back(0.5 * y1[i] + 0.1 * g(rng));
  r2d::gp::MoData d = data_of({y1, y2});
  d.X.resize(static_cast<int>(tt.size()), 2);
  for (int i = 0; i < d.X.rows(); ++i) {
    d.X(i, 0) = g(rng);
    d.X(i, 1) = g(rng);
  }
  r2d::R2dFitOptions o;
  ASSERT_EQ(o.opt_spacing, r2d::kAutoSpacing);  // the default
  o.inducing = 8;
  o.restarts = 1;
  o.max_evals = 3;
  o.threads = 1;
  o.linear_mean = false;
  r2d::R2dFitReport rep;
  r2d::fit_r2d(d, o, &rep, {}, {}, {}, {}, tt);
  EXPECT_NEAR(rep.decorrelation, 1.5, 0.2);
  EXPECT_EQ(rep.spacing, rep.decorrelation);
  EXPECT_NEAR(static_cast<double>(rep.optimised_on), 600 / rep.spacing, 3.0);
}

// Tied smoothing lengths: one per (latent, input) for every output, so the
// fit has Q R + 2 R D + Q hyperparameters, every output's lengths are equal,
// and on two outputs that depend on the first input only the shared length
// of the second input is the longer (ARD still works with the evidence of
// both outputs pooled).
TEST(Fit, TiedSmoothingLengthsAreSharedByEveryOutput) {
  std::mt19937 rng(43);
  std::normal_distribution<double> g(0, 1);
  const int n = 600;
  r2d::gp::MoData d;
  d.X.resize(n, 2);
  d.Y.resize(n, 2);
  d.count = r2d::gp::Vector::Ones(n);
  for (int i = 0; i < n; ++i) {
    d.X(i, 0) = g(rng);
    d.X(i, 1) = g(rng);
    d.Y(i, 0) = std::sin(1.5 * d.X(i, 0)) + 0.1 * g(rng);
    d.Y(i, 1) = 0.7 * std::sin(1.5 * d.X(i, 0)) + 0.1 * g(rng);
  }
  r2d::R2dFitOptions o;
  o.opt_spacing = 0;
  o.latent = 1;
  o.inducing = 16;
  o.restarts = 1;
  o.max_evals = 60;
  o.threads = 1;
  o.linear_mean = false;
  o.tie_smoothing = true;
  r2d::R2dFitReport rep;
  const r2d::gp::PitcPosterior post = r2d::fit_r2d(d, o, &rep, {});
  const r2d::gp::ConvParams& p = post.params;
  EXPECT_EQ(rep.hyperparameters, 2 * 1 + 2 * 1 * 2 + 2);
  for (int dd = 0; dd < 2; ++dd)
    EXPECT_EQ(p.log_len[(0 * 1 + 0) * 2 + dd], p.log_len[(1 * 1 + 0) * 2 + dd]) << dd;
  EXPECT_GT(p.log_len[1] + p.log_lat[1], p.log_len[0] + p.log_lat[0] + 0.5);
  o.tie_smoothing = false;
  r2d::fit_r2d(d, o, &rep, {});
  EXPECT_EQ(rep.hyperparameters, 2 * 1 + 2 * 1 * 2 + 1 * 2 + 2);
}

// The shares of a correction's two parts: recovered inside the box, and on
// its edges when the best fit lies outside (a part that does harm gets 0, a
// part worth more than itself gets 1).
TEST(Calibration, ShrinksRecoverKnownSharesAndStayInTheBox) {
  std::mt19937 rng(13);
  std::normal_distribution<double> g(0, 1);
  std::vector<double> a(5000), b(5000), w(5000, 1.0), r(5000), r2(5000);
  for (size_t i = 0; i < a.size(); ++i) {
    a[i] = g(rng);
    b[i] = 0.5 * a[i] + g(rng);  // correlated parts
    r[i] = 0.3 * a[i] + 0.8 * b[i] + 0.1 * g(rng);
    r2[i] = -0.7 * a[i] + 2.0 * b[i] + 0.1 * g(rng);
  }
  const auto s = r2d::fit_shrinks(r, a, b, w);
  EXPECT_NEAR(s[0], 0.3, 0.01);
  EXPECT_NEAR(s[1], 0.8, 0.01);
  const auto t = r2d::fit_shrinks(r2, a, b, w);
  EXPECT_EQ(t[0], 0.0);
  EXPECT_EQ(t[1], 1.0);
  // Pure noise: nothing is kept (to within the noise of the estimate).
  std::vector<double> n(5000);
  for (double& v : n) v = g(rng);
  const auto u = r2d::fit_shrinks(n, a, b, w);
  EXPECT_LT(u[0] + u[1], 0.05);
}

// Bins of the GP's confidence: equal counts; fewer with few rows; none
// inside a run of ties (rho saturates at 1 far from the data).
TEST(Calibration, ShareBinsSplitTheConfidenceIntoEqualCounts) {
  std::vector<double> rho, w;
  for (int i = 0; i < 900; ++i) rho.push_back((i + 0.5) / 900);
  w.assign(rho.size(), 1.0);
  r2d::R2dAngleCalibration c;
  r2d::choose_share_bins(rho, w, 3, &c);
  ASSERT_EQ(c.bins, 3);
  EXPECT_NEAR(c.edge[0], 1.0 / 3, 0.01);
  EXPECT_NEAR(c.edge[1], 2.0 / 3, 0.01);
  EXPECT_EQ(c.bin_of(0.1), 0);
  EXPECT_EQ(c.bin_of(0.5), 1);
  EXPECT_EQ(c.bin_of(1.0), 2);
  r2d::choose_share_bins(rho, w, 1, &c);
  EXPECT_EQ(c.bins, 1);
  EXPECT_EQ(c.bin_of(0.9), 0);
  // 150 rows: one bin of at least 100 rows only.
  const std::vector<double> few(rho.begin(), rho.begin() + 150), fw(150, 1.0);
  r2d::choose_share_bins(few, fw, 3, &c);
  EXPECT_EQ(c.bins, 1);
  // 300 spread below 0.5, 600 at exactly 1: one edge, at the ties' start.
  std::vector<double> tied;
  for (int i = 0; i < 300; ++i) tied.push_back(0.5 * (i + 0.5) / 300);
  tied.insert(tied.end(), 600, 1.0);
  r2d::choose_share_bins(tied, w, 3, &c);
  ASSERT_EQ(c.bins, 2);
  EXPECT_GT(c.edge[0], 0.5);
  EXPECT_LT(c.edge[0], 1.0);
  EXPECT_EQ(c.bin_of(1.0), 1);
  EXPECT_EQ(c.bin_of(0.49), 0);
}

// Do no harm state by state: a correction that holds where the GP is
// confident, half holds in between and points the wrong way where it is
// not. Per bin, the shares are what each bin supports (1, 0.5, 0) and no
// bin is made worse; one share for the whole angle (format 3) must trade:
// it keeps a part of the harmful correction or gives up the gain.
TEST(Calibration, SharesByConfidenceKeepACorrectionOnlyWhereItHolds) {
  std::mt19937 rng(29);
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> u(0, 1);
  const int n = 6000;
  r2d::ShareRows rows;
  for (int i = 0; i < n; ++i) {
    const double rho = u(rng), gp = g(rng);
    const double truth = rho < 1.0 / 3 ? 1.0 : rho < 2.0 / 3 ? 0.5 : -0.5;
    rows.rho.push_back(rho);
    rows.gp.push_back(gp);
    rows.lin.push_back(0.0);
    rows.r.push_back(truth * gp + 0.3 * g(rng));
    rows.w.push_back(1.0);
    rows.fold.push_back(i % 3);
  }
  // Residual RMS after a calibration, per third of rho; and Kin-GP-VE's (nothing applied).
  auto rms_by_third = [&](const r2d::R2dAngleCalibration& c) {
    std::array<double, 3> ss{}, cnt{};
    for (int i = 0; i < n; ++i) {
      const int b = c.bin_of(rows.rho[i]);
      const int third = std::min(2, static_cast<int>(3 * rows.rho[i]));
      const double e = rows.r[i] - c.shrink[b] * rows.gp[i] - c.shrink_linear[b] * rows.lin[i];
      ss[third] += e * e;
      cnt[third] += 1;
    }
    for (int k = 0; k < 3; ++k) ss[k] = std::sqrt(ss[k] / cnt[k]);
    return ss;
  };
  r2d::R2dAngleCalibration none;
  none.shrink.fill(0);
  none.shrink_linear.fill(0);
  const auto kin = rms_by_third(none);
  r2d::R2dAngleCalibration binned, one;
  r2d::fit_angle_shares(rows, 3, 3, &binned);
  ASSERT_EQ(binned.bins, 3);
  EXPECT_NEAR(binned.shrink[0], 1.0, 0.05);
  EXPECT_NEAR(binned.shrink[1], 0.5, 0.05);
  EXPECT_EQ(binned.shrink[2], 0.0);
  const auto by_bin = rms_by_third(binned);
  for (int k = 0; k < 3; ++k) EXPECT_LE(by_bin[k], kin[k] * 1.005) << k;
  EXPECT_LT(by_bin[0], 0.5 * kin[0]);  // the gain where it holds is kept
  r2d::fit_angle_shares(rows, 1, 3, &one);
  ASSERT_EQ(one.bins, 1);
  const auto by_one = rms_by_third(one);
  EXPECT_TRUE(by_one[2] > kin[2] * 1.02 || by_one[0] > 1.5 * by_bin[0])
      << one.shrink[0] << ": " << by_one[0] << " " << by_one[2];
}

TEST(Calibration, TwoScoreLinkRecoversAKnownLogistic) {
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> u(0, 1), s(-2, 2);
  std::vector<double> x1(30000), x2(30000), y(30000), w(30000, 1.0);
  for (size_t i = 0; i < x1.size(); ++i) {
    x1[i] = s(rng);
    x2[i] = s(rng);
    y[i] = u(rng) < 1 / (1 + std::exp(-(1.5 * x1[i] - 0.0 * x2[i] - 1))) ? 1 : 0;
  }
  const auto c = r2d::fit_logistic2(x1, x2, y, w);
  EXPECT_NEAR(c[0], 1.5, 0.1);
  EXPECT_NEAR(c[1], 0.0, 0.05);  // the uninformative score gets no weight
  EXPECT_NEAR(c[2], -1.0, 0.06);
}

// The experience shares: a lane driven twice. When the second pass meets
// the residuals the first one left, the correction holds up (share near 1);
// when it meets their opposite, it did harm and is dropped (0); on a lane
// driven once nothing is conditioned at a 1 m horizon, and nothing
// supports a share (0).
TEST(ExperienceShares, KeptWhereTheyHeldUpDroppedWhereTheyDidHarm) {
  auto lane = [](int passes, double second_sign) {
    std::vector<r2d::ExperienceRecord> recs;
    std::vector<r2d::StatePrediction> off;
    for (int pass = 0; pass < passes; ++pass) {
      for (int i = 0; i <= 200; ++i) {
        r2d::ExperienceRecord r;
        r.x = 0.5 + 0.02 * i;
        r.y = 1.0 + 0.003 * pass;
        r.yaw = 0.0;
        r.utime = 1'000'000 + (pass * 300 + i) * 100'000LL;
        const double res = 0.02 * std::sin(2 * M_PI * r.x / 0.8) * (pass ? second_sign : 1.0);
        r2d::StatePrediction p;
        p.valid = true;
        p.p_deform = 0.1;
        for (int a = 0; a < 4; ++a) {
          p.r2d[a] = 0.01 * a;
          p.r2d_sd[a] = 0.03;
          r.rigid.gp.mean[a] = p.r2d[a];
          r.experienced[a] = p.r2d[a] + res;
        }
        recs.push_back(r);
        off.push_back(p);
      }
    }
    r2d::ExperienceKernel k = r2d::test::small_experience_kernel();
    k.length_xy = 0.16;  // as learnt: nothing reaches 1 m
    return r2d::learn_experience_shares(recs, off, k, r2d::ExperienceSpec{}, 12.8, 1.0, 0.1);
  };
  const r2d::ExperienceShareReport same = lane(2, 1.0);
  EXPECT_GT(same.conditioned, 150);
  for (int a = 0; a < 4; ++a) EXPECT_GT(same.share[a], 0.9) << a;
  const r2d::ExperienceShareReport opposite = lane(2, -1.0);
  for (int a = 0; a < 4; ++a) EXPECT_EQ(opposite.share[a], 0.0) << a;
  const r2d::ExperienceShareReport once = lane(1, 1.0);
  EXPECT_EQ(once.conditioned, 0);
  for (int q = 0; q < r2d::kExperienceOutputs; ++q) EXPECT_EQ(once.share[q], 0.0) << q;
}
