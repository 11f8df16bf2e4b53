// Planted signals: a known function of the R2D-TTE inputs added to the
// experienced angles of synthetic training and held-out traverses, and the
// learners (the R2D-TTE GP as `r2d-train fit` trains it, and the study's
// reference trees) required to recover it where it is planted and to leave
// every other angle at Kin-GP-VE; pure noise must leave them at Kin-GP-VE.
// The traverses are synthetic so the truth is known exactly: Kin-GP-VE's
// angles and curvatures follow smooth random processes in time (as along a
// drive), the experienced angles are Kin-GP-VE's plus noise plus whatever
// is planted.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "core/kinematics/tip_over.hpp"
#include "core/model/r2d_model.hpp"
#include "data/planted_signal.hpp"
#include "learn/pipeline.hpp"
#include "study/study.hpp"
#include "support/default_config.hpp"

namespace {

constexpr double kDeg = M_PI / 180;

// One synthetic traverse of `seconds` at `hz`: every input an AR(1)
// process with a correlation time of a few seconds.
std::vector<r2d::ExperienceRecord> traverse(int log_index, double seconds, double hz,
                                            unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, 1);
  const int n = static_cast<int>(seconds * hz);
  const double dt = 1 / hz, tau = 3.0, a = std::exp(-dt / tau), b = std::sqrt(1 - a * a);
  const double sd_angle[4] = {3 * kDeg, 4 * kDeg, 6 * kDeg, 6 * kDeg};
  const double sd_curv = 0.02;
  std::array<double, 8> z{};
  for (double& v : z) v = g(rng);
  std::vector<r2d::ExperienceRecord> out;
  for (int i = 0; i < n; ++i) {
    for (double& v : z) v = a * v + b * g(rng);
    r2d::ExperienceRecord r;
    r.log_index = log_index;
    r.utime = 1'000'000'000LL + static_cast<int64_t>(i * dt * 1e6);
    r.x = 0.1 * i * dt;  // 0.1 m/s along x
    r.y = 0;
    r.yaw = 0;
    r.attitude_var = (0.3 * kDeg) * (0.3 * kDeg);
    r.rigid.dem.valid = true;
    r.rigid.gp.samples = 9;
    r.rigid.curv_valid = true;
    for (int k = 0; k < 4; ++k) {
      r.rigid.gp.mean[k] = sd_angle[k] * z[2 * k];
      r.rigid.gp.var[k] = (0.5 * kDeg) * (0.5 * kDeg);
      r.rigid.curv[k] = sd_curv * z[2 * k + 1];
      r.experienced[k] = r.rigid.gp.mean[k] + 0.3 * kDeg * g(rng);
    }
    r.rigid.dem.roll = r.rigid.gp.mean[0];
    r.rigid.dem.pitch = r.rigid.gp.mean[1];
    r.rigid.dem.bogie_left = r.rigid.gp.mean[2];
    r.rigid.dem.bogie_right = r.rigid.gp.mean[3];
    out.push_back(r);
  }
  return out;
}

r2d::TrainingData synthetic_data(unsigned seed) {
  r2d::TrainingData d;
  d.train_logs = {"synthetic-a", "synthetic-b", "synthetic-c"};
  for (int l = 0; l < 3; ++l) {
    auto t = traverse(l, 240, 5, seed + 10 * l);
    d.train.insert(d.train.end(), t.begin(), t.end());
  }
  d.eval_logs = {"synthetic-held-out"};
  d.eval.push_back(traverse(3, 240, 5, seed + 100));
  for (int k = 0; k < 4; ++k) d.kernel.params.kernel[k].noise_var = (0.3 * kDeg) * (0.3 * kDeg);
  return d;
}

r2d::TrainSpec small_spec(r2d::Learner learner) {
  r2d::TrainSpec s;
  s.learner = learner;
  s.fit.inducing = 32;
  s.fit.opt_points = 500;
  s.fit.restarts = 1;
  s.fit.max_evals = 60;
  // One thread: ctest runs two suites at once, and OpenMP threads that
  // spin-wait on a shared core slow a fit by tens of times.
  s.fit.threads = 1;
  s.calibration.threads = 1;
  return s;
}

struct Outcome {
  std::array<double, 4> ratio{};  // RMSE(row) / RMSE(Kin-GP-VE), every held-out state
  double recovered = NAN;         // of the planted left-bogie signal, where planted
};

Outcome score(const r2d::TrainingData& d, const r2d::RowModel& m) {
  const auto& recs = d.eval[0];
  const auto pred = r2d::predict_row(m.gp.model, m.trees.get(), recs, d.kernel.params);
  std::array<double, 4> e_row{}, e_kin{};
  double miss = 0, planted = 0;
  long long n = 0, np = 0;
  for (size_t i = 0; i < recs.size(); ++i) {
    if (!pred[i].valid) continue;
    ++n;
    for (int a = 0; a < 4; ++a) {
      const double er = recs[i].experienced[a] - pred[i].r2d[a];
      const double ek = recs[i].experienced[a] - pred[i].kin[a];
      e_row[a] += er * er;
      e_kin[a] += ek * ek;
    }
    const double g = recs[i].planted[2];
    if (g != 0) {
      const double c = pred[i].r2d[2] - pred[i].kin[2];
      miss += (c - g) * (c - g);
      planted += g * g;
      ++np;
    }
  }
  EXPECT_GT(n, 1000);
  Outcome o;
  for (int a = 0; a < 4; ++a) o.ratio[a] = std::sqrt(e_row[a] / e_kin[a]);
  if (np > 0) o.recovered = 1 - std::sqrt(miss / planted);
  return o;
}

r2d::PlantSpec plant_spec(r2d::PlantKind kind, double rms_deg) {
  r2d::PlantSpec s;
  s.kind = kind;
  s.rms = rms_deg * kDeg;
  return s;
}

// Synthetic traverses with `kind` planted in their training and held-out states.
r2d::TrainingData planted_data(unsigned seed, r2d::PlantKind kind, double rms_deg) {
  r2d::TrainingData d = synthetic_data(seed);
  const r2d::PlantedFunction f = r2d::planted_function(d.train, plant_spec(kind, rms_deg));
  r2d::plant(f, &d.train, 0);
  r2d::plant(f, &d.eval[0], 1);
  return d;
}

}  // namespace

// The planted function itself: zero on the lower half of the training
// pitches, its RMS where planted the one asked for, only the left bogie.
TEST(PlantedSignal, TheFunctionHasTheAskedRmsAndTouchesOnlyTheLeftBogie) {
  r2d::TrainingData d = synthetic_data(1);
  const auto before = d.train;
  const r2d::PlantedFunction f =
      r2d::planted_function(d.train, plant_spec(r2d::PlantKind::kBogie, 2));
  r2d::plant(f, &d.train, 0);
  double ss = 0;
  long long n = 0, zero = 0;
  for (size_t i = 0; i < d.train.size(); ++i) {
    for (int a : {0, 1, 3}) EXPECT_EQ(d.train[i].experienced[a], before[i].experienced[a]);
    const double g = d.train[i].planted[2];
    EXPECT_NEAR(d.train[i].experienced[2] - before[i].experienced[2], g, 1e-15);
    if (g == 0) {
      ++zero;
      continue;
    }
    ss += g * g;
    ++n;
  }
  EXPECT_NEAR(std::sqrt(ss / static_cast<double>(n)), 2 * kDeg, 1e-9);
  EXPECT_EQ(n, f.planted_states);
  // The median splits the states: about half are left alone.
  EXPECT_NEAR(static_cast<double>(zero) / static_cast<double>(d.train.size()), 0.5, 0.02);
  std::string err;
  r2d::PlantSpec p;
  EXPECT_TRUE(r2d::parse_plant("noise:0.5", &p, &err));
  EXPECT_EQ(p.kind, r2d::PlantKind::kNoise);
  EXPECT_NEAR(p.rms, 0.5 * kDeg, 1e-15);
  EXPECT_FALSE(r2d::parse_plant("bogie:0", &p, &err));
  EXPECT_FALSE(r2d::parse_plant("roll", &p, &err));
}

// A bogie signal of known RMS, planted: each learner must take >= 80 % of it
// on held-out states and leave roll, pitch and the right bogie alone.
class PlantedBogie : public ::testing::TestWithParam<r2d::Learner> {};

TEST_P(PlantedBogie, IsRecoveredWhereItIsPlantedAndNothingElseMoves) {
  const r2d::TrainingData d = planted_data(2, r2d::PlantKind::kBogie, 2);
  const r2d::RowModel m = r2d::train_row(d, small_spec(GetParam()), {});
  const Outcome o = score(d, m);
  std::printf("recovered %.3f; ratios roll %.3f pitch %.3f bogie L %.3f bogie R %.3f\n",
              o.recovered, o.ratio[0], o.ratio[1], o.ratio[2], o.ratio[3]);
  EXPECT_GE(o.recovered, 0.80);
  for (int a : {0, 1, 3}) EXPECT_LE(o.ratio[a], 1.02) << "angle " << a;
  EXPECT_LT(o.ratio[2], 0.9);
}

// Pure noise, planted: nothing to learn; each learner must stay at Kin-GP-VE.
class PlantedNothing : public ::testing::TestWithParam<r2d::Learner> {};

TEST_P(PlantedNothing, LeavesTheLearnerAtKinGpVe) {
  const r2d::TrainingData d = planted_data(3, r2d::PlantKind::kNoise, 1);
  const r2d::RowModel m = r2d::train_row(d, small_spec(GetParam()), {});
  const Outcome o = score(d, m);
  std::printf("ratios roll %.3f pitch %.3f bogie L %.3f bogie R %.3f\n", o.ratio[0], o.ratio[1],
              o.ratio[2], o.ratio[3]);
  for (int a = 0; a < 4; ++a) EXPECT_LE(o.ratio[a], 1.01) << "angle " << a;
}

INSTANTIATE_TEST_SUITE_P(Learners, PlantedBogie,
                         ::testing::Values(r2d::Learner::kGp, r2d::Learner::kTrees),
                         [](const auto& i) {
                           return std::string(i.param == r2d::Learner::kGp ? "Gp" : "Trees");
                         });
INSTANTIATE_TEST_SUITE_P(Learners, PlantedNothing,
                         ::testing::Values(r2d::Learner::kGp, r2d::Learner::kTrees),
                         [](const auto& i) {
                           return std::string(i.param == r2d::Learner::kGp ? "Gp" : "Trees");
                         });

// The trees' classifier learns the deformation label from the dataset's
// normalised targets (taken back to [0, 1]): where the label follows an
// input it ranks it, and P(deform) stays a probability.
TEST(Trees, LearnTheDeformationLabelFromTheNormalisedDataset) {
  r2d::TrainingData d = synthetic_data(4);
  for (auto* recs : {&d.train, &d.eval[0]})
    for (r2d::ExperienceRecord& r : *recs)
      if (r.rigid.curv[0] > 0.01) r.experienced[0] += 0.2;  // the paper's label: > 0.1 rad
  const r2d::RowModel m = r2d::train_row(d, small_spec(r2d::Learner::kTrees), {});
  const auto pred = r2d::predict_row(m.gp.model, m.trees.get(), d.eval[0], d.kernel.params);
  double p_pos = 0, p_neg = 0;
  long long n_pos = 0, n_neg = 0;
  for (size_t i = 0; i < pred.size(); ++i) {
    ASSERT_TRUE(pred[i].valid);
    ASSERT_GE(pred[i].p_deform, 0.0);
    ASSERT_LE(pred[i].p_deform, 1.0);
    const bool pos = d.eval[0][i].rigid.curv[0] > 0.01;
    (pos ? p_pos : p_neg) += pred[i].p_deform;
    ++(pos ? n_pos : n_neg);
  }
  ASSERT_GT(n_pos, 50);
  EXPECT_GT(p_pos / static_cast<double>(n_pos), 0.8);
  EXPECT_LT(p_neg / static_cast<double>(n_neg), 0.2);
}

// A dropped input (the study's ablations) is not there for the trees: its
// scaling leaves values of ~1e-12 whose order trees could still split on.
TEST(Trees, DoNotSeeADroppedInput) {
  const r2d::TrainingData d = planted_data(5, r2d::PlantKind::kBogie, 2);
  r2d::TrainSpec spec = small_spec(r2d::Learner::kTrees);
  spec.data.drop = {"pitch", "pitch_curv"};
  const Outcome o = score(d, r2d::train_row(d, spec, {}));
  EXPECT_LT(o.recovered, 0.1);  // the planted inputs are gone: nothing to recover
  EXPECT_GT(o.ratio[2], 0.97);
}

// A label outside [0, 1] (one rounding off, as the normalisation's round trip
// gave on the demo's logs before it was clamped) is refused with a message
// of our own, not XGBoost's stack trace.
TEST(Trees, RefuseALabelOutsideZeroOne) {
  const int n = 40, D = 2;
  std::vector<float> X(n * D), w(n, 1.0f);
  std::vector<std::array<double, r2d::kR2dOutputs>> y(n);
  std::vector<int> fold(n);
  for (int i = 0; i < n; ++i) {
    X[i * D] = static_cast<float>(i);
    X[i * D + 1] = static_cast<float>(i % 3);
    y[i] = {0, 0, 0, 0, i % 2 ? 1.0 : 0.0};
    fold[i] = i % 2;
  }
  y[3][r2d::kR2dOutputs - 1] = std::nextafter(1.0, 2.0);
  r2d::TreeOptions o;
  o.rounds = {0, 5};
  o.threads = 1;
  try {
    r2d::TreeModel::fit(X, D, y, w, fold, o, nullptr);
    FAIL() << "a label above 1 was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("label"), std::string::npos) << e.what();
  }
  y[3][r2d::kR2dOutputs - 1] = 1.0;
  EXPECT_NO_THROW(r2d::TreeModel::fit(X, D, y, w, fold, o, nullptr));
}

// The study's row keys: `learner=trees` parses, and a trees row never shares
// the GP row's fit; `noise-floor` is a fit of its own.
TEST(Study, TreesRowParsesAndHasItsOwnFitKey) {
  r2d::TrainSpec base;
  r2d::StudyRow row;
  std::string err;
  ASSERT_TRUE(r2d::parse_study_row("t:learner=trees", base, &row, &err)) << err;
  EXPECT_EQ(row.train.learner, r2d::Learner::kTrees);
  EXPECT_NE(r2d::study_fit_key(row.train), r2d::study_fit_key(base));
  EXPECT_FALSE(r2d::parse_study_row("t:learner=forest", base, &row, &err));
  // The noise floor is the fit's: its own key, the default's key unchanged.
  ASSERT_TRUE(r2d::parse_study_row("n:noise-floor=0.2", base, &row, &err)) << err;
  EXPECT_DOUBLE_EQ(row.train.data.noise_floor_share, 0.2);
  EXPECT_NE(r2d::study_fit_key(row.train), r2d::study_fit_key(base));
  ASSERT_TRUE(r2d::parse_study_row("n:noise-floor=0.02", base, &row, &err)) << err;
  EXPECT_EQ(r2d::study_fit_key(row.train), r2d::study_fit_key(base));
  EXPECT_FALSE(r2d::parse_study_row("n:noise-floor=2", base, &row, &err));
  ASSERT_TRUE(r2d::parse_study_row("p:length-prior=0.5", base, &row, &err)) << err;
  EXPECT_DOUBLE_EQ(row.train.fit.length_prior_sd, 0.5);
  EXPECT_NE(r2d::study_fit_key(row.train), r2d::study_fit_key(base));
  EXPECT_FALSE(r2d::parse_study_row("p:length-prior=-1", base, &row, &err));
}

// The length-scale prior (MAP): on a planted signal of two of the eight
// inputs it keeps the six others off their lower bound and still recovers
// most of the signal.
TEST(LengthPrior, KeepsIrrelevantInputsOffTheirBoundAndTheSignalRecovered) {
  const r2d::TrainingData d = planted_data(6, r2d::PlantKind::kBogie, 2);
  r2d::TrainSpec plain = small_spec(r2d::Learner::kGp), prior = plain;
  prior.fit.length_prior_sd = 0.5;
  const r2d::RowModel a = r2d::train_row(d, plain, {}), b = r2d::train_row(d, prior, {});
  auto at_lower = [](const r2d::R2dFitReport& f) {
    int n = 0;
    for (const auto& p : f.pinned) n += !p.at_upper && p.name.rfind("len", 0) == 0;
    return n;
  };
  std::printf("length scales at the lower bound: %d without the prior, %d with it\n",
              at_lower(a.gp.fit), at_lower(b.gp.fit));
  EXPECT_LT(at_lower(b.gp.fit), at_lower(a.gp.fit));
  const double ra = score(d, a).recovered, rb = score(d, b).recovered;
  std::printf("recovered %.3f without the prior, %.3f with it\n", ra, rb);
  // It pulls the relevant lengths longer too: here it costs 0.06 of the
  // signal (0.85 -> 0.80), where on the simulator's logs it gained (README).
  EXPECT_GE(rb, 0.75);
  EXPECT_GE(rb, ra - 0.10);
}

// Inputs chosen on held-out folds, pooled over the outputs (select=union):
// the planted function's two inputs are among those kept for every output,
// the deformation label is given none, and the signal is recovered.
TEST(SelectUnion, KeepsThePlantedInputsAndRecoversTheSignal) {
  const r2d::TrainingData d = planted_data(7, r2d::PlantKind::kBogie, 2);
  r2d::TrainSpec spec = small_spec(r2d::Learner::kGp);
  spec.select_inputs = r2d::InputChoice::kUnion;
  spec.selection.max_points = 200;
  spec.selection.max_scored = 800;
  const r2d::RowModel m = r2d::train_row(d, spec, {});
  const auto& dropped = m.gp.dropped;
  auto is_dropped = [&](const char* n) {
    return std::find(dropped.begin(), dropped.end(), n) != dropped.end();
  };
  EXPECT_FALSE(is_dropped("pitch"));
  EXPECT_FALSE(is_dropped("pitch_curv"));
  ASSERT_EQ(m.gp.selection.outputs.size(), 5u);
  const auto& left = m.gp.selection.outputs[2].inputs;
  EXPECT_NE(std::find(left.begin(), left.end(), 2), left.end());  // pitch
  EXPECT_NE(std::find(left.begin(), left.end(), 3), left.end());  // pitch_curv
  EXPECT_TRUE(m.gp.selection.outputs[4].inputs.empty());          // the label: nothing planted
  // The model itself holds the dropped inputs constant, as onboard reads it.
  int held = 0;
  for (const auto& s : m.gp.model.scaling) held += r2d::dropped_input(s);
  EXPECT_EQ(held, static_cast<int>(dropped.size()));
  const Outcome o = score(d, m);
  const Outcome all = score(d, r2d::train_row(d, small_spec(r2d::Learner::kGp), {}));
  std::printf("dropped %zu of 8 inputs; recovered %.3f (every input: %.3f)\n", dropped.size(),
              o.recovered, all.recovered);
  EXPECT_GE(o.recovered, 0.75);
  EXPECT_GE(o.recovered, all.recovered - 0.02);
  for (int a : {0, 1, 3}) EXPECT_LE(o.ratio[a], 1.02) << a;
}

// Bounds (issue 25): the experienced angles' noise heavy-tailed (Student t,
// 3 degrees of freedom, 0.5 degrees RMS) on every traverse. The GP has
// nothing to learn; the split-conformal multipliers must give held-out
// bounds that hold their confidence - 3-7 % of the held-out states outside
// at 95 %, at most 2 % at 99 % - where the normal distribution's would not
// match the tails: a t's 95 % two-sided quantile is 1.84 of its standard
// deviation (normal: 1.96), its 99 % 3.37 (normal: 2.58). The tip-over
// margin's one-sided bound likewise against the experienced configuration's
// margin.
TEST(Bounds, SplitConformalMultipliersHoldTheirConfidenceOnHeldOutHeavyTailedNoise) {
  r2d::TrainingData d = synthetic_data(7);
  std::mt19937 rng(77);
  std::student_t_distribution<double> t3(3);
  const double scale = 0.5 * kDeg / std::sqrt(3.0);  // a t3's variance is 3
  auto renoise = [&](std::vector<r2d::ExperienceRecord>* recs) {
    for (r2d::ExperienceRecord& r : *recs)
      for (int a = 0; a < 4; ++a) r.experienced[a] = r.rigid.gp.mean[a] + scale * t3(rng);
  };
  renoise(&d.train);
  renoise(&d.eval[0]);
  d.eval[0] = [&] {  // a longer held-out traverse: 99 % needs states
    auto e = traverse(3, 1200, 5, 300);
    renoise(&e);
    return e;
  }();
  const r2d::Config& cfg = r2d::test::default_config();
  r2d::TrainSpec spec = small_spec(r2d::Learner::kGp);
  spec.calibration.has_rover = true;
  spec.calibration.rover = cfg.rover;
  const r2d::RowModel m = r2d::train_row(d, spec, {});
  const r2d::R2dBounds& b = m.gp.model.bounds;
  ASSERT_TRUE(b.calibrated);
  ASSERT_TRUE(b.margin_calibrated);
  EXPECT_GE(b.rows[0] + b.rows[1], 3000);
  EXPECT_LT(b.deformed_rows[0] + b.deformed_rows[1], r2d::R2dBounds::kMinBoundRows);
  for (int a = 0; a < 4; ++a) {
    std::printf("angle %d: k95 %.2f k99 %.2f (rigid %.2f %.2f)\n", a, b.deform[0][0][0][a],
                b.deform[0][1][0][a], b.rigid[0][0][a], b.rigid[0][1][a]);
    EXPECT_LT(b.deform[0][0][0][a], 2.0) << a;
    EXPECT_GT(b.deform[0][1][0][a], 2.8) << a;
    // Almost nothing here deformed (the t's tail takes a few states past
    // the label's 0.1 rad, too few to calibrate on): the bound on each kind
    // of ground is the marginal one's, or the undeformed states' own.
    EXPECT_GE(b.deform[1][1][0][a], b.deform[0][1][0][a]) << a;
    EXPECT_LT(b.deform[1][1][0][a], 1.05 * b.deform[0][1][0][a]) << a;
  }
  const auto& recs = d.eval[0];
  const auto pred = r2d::predict_row(m.gp.model, nullptr, recs, d.kernel.params);
  std::array<std::array<long long, r2d::kBoundQuantities>, r2d::kBoundLevels> out{}, out_normal{};
  long long n = 0;
  for (size_t i = 0; i < recs.size(); ++i) {
    if (!pred[i].valid) continue;
    ++n;
    const double rocker = recs[i].rigid.dem.rocker;
    const double truth_margin =
        r2d::tip_over_estimate(cfg.rover, recs[i].experienced, {0, 0, 0, 0}, rocker).margin.angle;
    const r2d::TipOverEstimate tip =
        r2d::tip_over_estimate(cfg.rover, pred[i].r2d, pred[i].r2d_sd, rocker);
    for (int l = 0; l < r2d::kBoundLevels; ++l) {
      for (int a = 0; a < 4; ++a) {
        const double e = std::fabs(recs[i].experienced[a] - pred[i].r2d[a]);
        out[l][a] += e > b.multiplier(r2d::BoundKind::kMarginal, l, false, pred[i].p_deform, a) *
                             pred[i].r2d_sd[a];
        out_normal[l][a] += e > r2d::normal_bound_multiplier(l, a) * pred[i].r2d_sd[a];
      }
      const int q = r2d::kBoundMargin;
      out[l][q] += truth_margin < tip.margin.angle - b.multiplier(r2d::BoundKind::kMarginal, l,
                                                                  false, pred[i].p_deform, q) *
                                                         tip.sd;
      out_normal[l][q] +=
          truth_margin < tip.margin.angle - r2d::normal_bound_multiplier(l, q) * tip.sd;
    }
  }
  ASSERT_GT(n, 5000);
  double worst_normal99 = 0;
  for (int q = 0; q < r2d::kBoundQuantities; ++q) {
    worst_normal99 =
        std::max(worst_normal99, static_cast<double>(out_normal[1][q]) / static_cast<double>(n));
    const double r95 = static_cast<double>(out[0][q]) / static_cast<double>(n);
    const double r99 = static_cast<double>(out[1][q]) / static_cast<double>(n);
    std::printf(
        "%s: outside %.2f %% at 95 %%, %.2f %% at 99 %% (normal multipliers: %.2f %%, %.2f %%)\n",
        r2d::kBoundQuantityNames[q], 100 * r95, 100 * r99,
        100.0 * static_cast<double>(out_normal[0][q]) / static_cast<double>(n),
        100.0 * static_cast<double>(out_normal[1][q]) / static_cast<double>(n));
    EXPECT_GE(r95, 0.03) << r2d::kBoundQuantityNames[q];
    EXPECT_LE(r95, 0.07) << r2d::kBoundQuantityNames[q];
    EXPECT_LE(r99, 0.02) << r2d::kBoundQuantityNames[q];
  }
  // The normal distribution's multipliers miss the 99 % target here (the
  // tails are the t's): the calibration is what holds it.
  EXPECT_GT(worst_normal99, 0.02);
}
