// The R2D-TTE model directory: what is saved is what is loaded (identical
// predictions), an existing model is never silently replaced, and a
// truncated, corrupt, mixed-up or foreign model is refused naming the file.
// Also the R2D-TTE predictor's fallbacks and the AUC used to score it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include "core/file_output.hpp"
#include "core/gp/conv_mogp.hpp"
#include "core/gp/pitc_evaluator.hpp"
#include "core/model/r2d_model.hpp"
#include "core/r2d_tte.hpp"
#include "eval/r2d_eval.hpp"
#include "learn/fit.hpp"
#include "support/alloc_counter.hpp"
#include "support/default_config.hpp"
#include "support/small_model.hpp"
#include "support/subprocess.hpp"

namespace fs = std::filesystem;

namespace {

constexpr auto& cfg = r2d::test::default_config;

r2d::R2dModel small_model(unsigned seed) { return r2d::test::small_model(seed, cfg()); }

std::string temp_dir(const std::string& tag) { return r2d::test::make_temp_dir(tag); }

void expect_refused(const std::string& dir, const std::string& why, const r2d::Config& c) {
  try {
    r2d::load_r2d_model(dir, c);
    ADD_FAILURE() << "loaded a model that should fail with: " << why;
  } catch (const r2d::ModelError& e) {
    EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(dir), std::string::npos) << e.what();
  }
}

}  // namespace

TEST(R2dModel, SavedAndLoadedPredictIdentically) {
  const std::string dir = temp_dir("model") + "/m";
  r2d::R2dModel m = small_model(1);
  m.has_experience = true;
  m.experience = r2d::test::small_experience_kernel();
  m.experience.share = {0.125, 1.0, 0.0, 0.75, 0.3};
  m.has_appearance_experience = true;
  for (int d = 0; d < r2d::kAppearanceDescriptors; ++d)
    m.appearance_experience.scale[d] = 0.001 * (d + 1);
  m.appearance_experience.length = 0.7;
  m.appearance_experience.prior_count = {3, 10, 30, 100, 300};
  m.appearance_experience.share = {0.0, 0.25, 0.5, 1.0, 0.125};
  r2d::write_r2d_model(dir, &m, cfg(), false);
  EXPECT_EQ(m.id.size(), 16u);
  const r2d::R2dModel l = r2d::load_r2d_model(dir, cfg());
  EXPECT_EQ(l.id, m.id);
  EXPECT_EQ(l.posterior.params.to_vector(), m.posterior.params.to_vector());
  for (int d = 0; d < r2d::kR2dPaperInputs; ++d) {
    EXPECT_EQ(l.scaling[d].center, m.scaling[d].center);
    EXPECT_EQ(l.scaling[d].scale, m.scaling[d].scale);
  }
  EXPECT_EQ(l.training.logs, m.training.logs);
  EXPECT_EQ(l.has_experience, m.has_experience);
  EXPECT_EQ(l.experience.length_xy, m.experience.length_xy);
  EXPECT_EQ(l.experience.signal_var, m.experience.signal_var);
  EXPECT_EQ(l.experience.noise_var, m.experience.noise_var);
  EXPECT_EQ(l.experience.share, m.experience.share);
  EXPECT_TRUE(l.has_appearance_experience);
  EXPECT_EQ(l.appearance_experience.scale, m.appearance_experience.scale);
  EXPECT_EQ(l.appearance_experience.length, m.appearance_experience.length);
  EXPECT_EQ(l.appearance_experience.prior_count, m.appearance_experience.prior_count);
  EXPECT_EQ(l.appearance_experience.share, m.appearance_experience.share);
  r2d::gp::PitcEvaluator a(m.posterior), b(l.posterior);
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0, 1);
  for (int s = 0; s < 50; ++s) {
    double x[r2d::kR2dPaperInputs], ma[5], va[5], mb[5], vb[5];
    for (double& v : x) v = g(rng);
    a.predict(x, ma, va);
    b.predict(x, mb, vb);
    for (int q = 0; q < 5; ++q) {
      EXPECT_EQ(ma[q], mb[q]);
      EXPECT_EQ(va[q], vb[q]);
    }
  }
  // Never silently replaced; replaced when forced.
  r2d::R2dModel other = small_model(2);
  EXPECT_THROW(r2d::write_r2d_model(dir, &other, cfg(), false), std::runtime_error);
  EXPECT_EQ(r2d::load_r2d_model(dir, cfg()).id, m.id);
  r2d::write_r2d_model(dir, &other, cfg(), true);
  EXPECT_EQ(r2d::load_r2d_model(dir, cfg()).id, other.id);
  EXPECT_NE(other.id, m.id);
}

TEST(R2dModel, RefusesTruncatedCorruptMixedAndForeignModels) {
  const std::string base = temp_dir("bad");
  r2d::R2dModel m = small_model(4), n = small_model(5);
  const std::string good = base + "/good", alt = base + "/alt";
  r2d::write_r2d_model(good, &m, cfg(), false);
  r2d::write_r2d_model(alt, &n, cfg(), false);
  auto fresh = [&](const std::string& name) {
    const std::string d = base + "/" + name;
    fs::copy(good, d, fs::copy_options::recursive);
    return d;
  };
  auto bytes = [](const std::string& p) { return r2d::test::read_file(p); };
  auto put = [](const std::string& p, const std::string& s) {
    std::ofstream(p, std::ios::binary | std::ios::trunc) << s;
  };
  std::string d = fresh("truncated");
  std::string b = bytes(d + "/posterior.bin");
  put(d + "/posterior.bin", b.substr(0, b.size() - 100));
  expect_refused(d, "truncated", cfg());
  d = fresh("flipped");
  b[b.size() / 2] ^= 0x10;
  put(d + "/posterior.bin", b);
  expect_refused(d, "checksum mismatch", cfg());
  d = fresh("mixed");
  fs::copy_file(alt + "/posterior.bin", d + "/posterior.bin", fs::copy_options::overwrite_existing);
  expect_refused(d, "is not the posterior model.yaml was written with", cfg());
  d = fresh("edited");
  std::string y = bytes(d + "/model.yaml");
  y.replace(y.find("deform_threshold: "), 18, "deform_threshold: 9");
  put(d + "/model.yaml", y);
  expect_refused(d, "checksum mismatch", cfg());
  d = fresh("missing");
  fs::remove(d + "/posterior.bin");
  expect_refused(d, "cannot be read", cfg());
  r2d::Config other = cfg();
  other.rover.wheel_radius += 0.01;
  expect_refused(good, "config_hash", other);
  EXPECT_NO_THROW(r2d::load_r2d_model(good, cfg()));
}

TEST(R2dTte, FallsBackToRigidWithoutFeaturesAndAllocatesNothing) {
  r2d::R2dModel m = small_model(6);
  r2d::R2dTte tte(m);
  r2d::RigidFeatures rf;
  rf.gp.samples = 40;
  rf.curv_valid = true;
  for (int a = 0; a < 4; ++a) {
    rf.gp.mean[a] = 0.01 * a;
    rf.gp.var[a] = 1e-4;
    rf.curv[a] = 0.002;
  }
  r2d::R2dPrediction p;
  r2d::test::arm_alloc_counter();
  tte.predict(rf, true, &p);
  tte.predict(rf, false, &p);
  EXPECT_EQ(r2d::test::disarm_alloc_counter(), 0);
  tte.predict(rf, true, &p);
  EXPECT_TRUE(p.valid);
  EXPECT_GE(p.p_deform, 0.0);
  EXPECT_LE(p.p_deform, 1.0);
  for (int a = 0; a < 4; ++a) EXPECT_GT(p.deform_sd[a], 0.0);
  rf.curv_valid = false;  // no curvature: rigid only, flagged
  tte.predict(rf, true, &p);
  EXPECT_FALSE(p.valid);
  for (int a = 0; a < 4; ++a) {
    EXPECT_EQ(p.deform[a], rf.gp.mean[a]);
    EXPECT_EQ(p.deform_sd[a], p.rigid_sd[a]);
  }
}

TEST(R2dEval, AucEqualsPairCounting) {
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> s(300);
  std::vector<int> l(300);
  for (size_t i = 0; i < s.size(); ++i) {
    l[i] = u(rng) < 0.3;
    s[i] = std::round((u(rng) + 0.4 * l[i]) * 10) / 10;  // ties
  }
  double wins = 0, pairs = 0;
  for (size_t i = 0; i < s.size(); ++i)
    for (size_t j = 0; j < s.size(); ++j)
      if (l[i] && !l[j]) {
        pairs += 1;
        wins += s[i] > s[j] ? 1 : s[i] == s[j] ? 0.5 : 0;
      }
  EXPECT_NEAR(r2d::roc_auc(s, l), wins / pairs, 1e-12);
  EXPECT_TRUE(std::isnan(r2d::roc_auc({0.1, 0.2}, {1, 1})));
}

TEST(R2dFit, PlattLinkRecoversAKnownLogistic) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(0, 1), s(-1, 2);
  std::vector<double> x(20000), y(20000), w(20000, 1.0);
  for (size_t i = 0; i < x.size(); ++i) {
    x[i] = s(rng);
    y[i] = u(rng) < 1 / (1 + std::exp(-(3 * x[i] - 2))) ? 1 : 0;
  }
  const auto ab = r2d::fit_platt(x, y, w);
  EXPECT_NEAR(ab.first, 3, 0.25);
  EXPECT_NEAR(ab.second, -2, 0.15);
}

// A model trained with the simulator's truth as inputs is a study's ceiling:
// the trainer loads it, the onboard path refuses it, naming why.
TEST(R2dModel, OracleModelIsRefusedOnboard) {
  const std::string dir = temp_dir("oracle") + "/m";
  r2d::R2dModel m = r2d::test::small_model(7, cfg(), 12, r2d::R2dInputSet::kOracle);
  ASSERT_EQ(m.input_count(), r2d::r2d_input_count(r2d::R2dInputSet::kOracle));
  r2d::write_r2d_model(dir, &m, cfg(), false);
  expect_refused(dir, "needs the simulator's truth", cfg());
  const r2d::R2dModel l = r2d::load_r2d_model(dir, cfg(), /*for_onboard=*/false);
  EXPECT_EQ(l.inputs, r2d::R2dInputSet::kOracle);
  EXPECT_EQ(l.input_count(), m.input_count());
  // Its onboard entry point cannot compute the inputs: rigid only, flagged.
  r2d::R2dTte tte(l);
  r2d::RigidFeatures rf;
  rf.gp.samples = 40;
  rf.curv_valid = true;
  r2d::R2dPrediction p;
  tte.predict(rf, true, &p);
  EXPECT_FALSE(p.valid);
  // The trainer's entry point with all sixteen inputs works.
  double x[r2d::kR2dMaxInputs] = {};
  tte.predict_inputs(x, rf, true, &p);
  EXPECT_TRUE(p.valid);
  // And an input set the build does not know is refused too.
  std::string y = r2d::test::read_file(dir + "/model.yaml");
  y = y.substr(0, y.rfind("# fnv1a64"));
  y.replace(y.find("inputs: oracle"), 14, "inputs: sonar");
  std::ofstream(dir + "/model.yaml", std::ios::trunc) << y << r2d::checksum_line(y);
  try {
    r2d::load_r2d_model(dir, cfg(), false);
    ADD_FAILURE() << "an unknown input set was loaded";
  } catch (const r2d::ModelError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown input set"), std::string::npos) << e.what();
  }
}

// An extended model runs only where the configuration asks for extended
// inputs: the rover computes the descriptors only then.
TEST(R2dModel, InputSetMustMatchTheConfiguration) {
  const std::string dir = temp_dir("extended") + "/m";
  r2d::R2dModel m = r2d::test::small_model(8, cfg(), 12, r2d::R2dInputSet::kExtended);
  r2d::write_r2d_model(dir, &m, cfg(), false);
  expect_refused(dir, "model.inputs", cfg());
  r2d::Config ext = cfg();
  ext.model_inputs = "extended";
  const r2d::R2dModel l = r2d::load_r2d_model(dir, ext);
  EXPECT_EQ(l.inputs, r2d::R2dInputSet::kExtended);
  EXPECT_EQ(l.input_count(), r2d::kR2dPaperInputs + r2d::kTerrainDescriptors);
  // Without descriptors at the state, no R2D-TTE prediction; with them, one.
  r2d::R2dTte tte(l);
  r2d::RigidFeatures rf;
  rf.gp.samples = 40;
  rf.curv_valid = true;
  r2d::R2dPrediction p;
  tte.predict(rf, true, &p);
  EXPECT_FALSE(p.valid);
  rf.terrain_valid = true;
  tte.predict(rf, true, &p);
  EXPECT_TRUE(p.valid);
}

// An appearance model runs where the configuration asks for appearance
// inputs, and predicts only where a state has the descriptors.
TEST(R2dModel, AnAppearanceModelNeedsItsConfigurationAndTheDescriptors) {
  const std::string dir = temp_dir("appearance") + "/m";
  r2d::R2dModel m = r2d::test::small_model(9, cfg(), 12, r2d::R2dInputSet::kAppearance);
  r2d::write_r2d_model(dir, &m, cfg(), false);
  expect_refused(dir, "model.inputs", cfg());
  r2d::Config app = cfg();
  app.model_inputs = "appearance";
  const r2d::R2dModel l = r2d::load_r2d_model(dir, app);
  EXPECT_EQ(l.inputs, r2d::R2dInputSet::kAppearance);
  EXPECT_EQ(l.input_count(), r2d::kR2dPaperInputs + r2d::kAppearanceDescriptors);
  EXPECT_STREQ(r2d::r2d_input_name(l.inputs, r2d::kR2dPaperInputs), "left_r_rel");
  EXPECT_STREQ(r2d::r2d_input_name(l.inputs, l.input_count() - 1), "chassis_texture_rel");
  r2d::RigidFeatures rf;
  rf.gp.samples = 40;
  rf.curv_valid = true;
  double x[r2d::kR2dMaxInputs];
  EXPECT_FALSE(r2d::onboard_features(rf, l.inputs, x));
  rf.appearance_valid = true;
  for (int k = 0; k < r2d::kAppearanceDescriptors; ++k)
    rf.appearance[static_cast<size_t>(k)] = 0.1 * k;
  ASSERT_TRUE(r2d::onboard_features(rf, l.inputs, x));
  for (int k = 0; k < r2d::kAppearanceDescriptors; ++k)
    EXPECT_EQ(x[r2d::kR2dPaperInputs + k], 0.1 * k);
  r2d::R2dTte tte(l);
  r2d::R2dPrediction p;
  tte.predict(rf, true, &p);  // onboard's path
  EXPECT_TRUE(p.valid);
  r2d::R2dPrediction q;
  tte.predict_inputs(x, rf, true, &q);  // the trainer's
  EXPECT_TRUE(q.valid);
  for (int a = 0; a < 4; ++a) EXPECT_EQ(p.deform[a], q.deform[a]);
  rf.appearance_valid = false;
  tte.predict(rf, true, &p);
  EXPECT_FALSE(p.valid);
}

// Do no harm: inside the range training covered, the calibrated
// correction; beyond it, towards Kin-GP-VE with a sigma that widens with
// the distance, and P(deform) towards the training base rate.
TEST(R2dTte, FallsBackTowardsKinGpVeOutsideWhatTrainingCovered) {
  r2d::R2dModel m = small_model(8);
  for (auto& s : m.scaling) {
    s.lo = -1.5;
    s.hi = 1.5;
  }
  r2d::R2dAngleCalibration& c1 = m.calibration[1];
  c1.shrink[0] = 0.5;
  c1.gp = 1.2;
  c1.rigid = 0.3;
  c1.deform = 0.0004;
  c1.floor = 1e-6;
  m.fallback.base_rate = 0.07;
  r2d::R2dTte tte(m);
  r2d::RigidFeatures rf;
  rf.gp.samples = 40;
  rf.curv_valid = true;
  for (int a = 0; a < 4; ++a) {
    rf.gp.mean[a] = m.scaling[2 * a].center;
    rf.gp.var[a] = 1e-4;
    rf.curv[a] = m.scaling[2 * a + 1].center;
  }
  r2d::R2dPrediction in, out;
  tte.predict(rf, true, &in);
  ASSERT_TRUE(in.valid);
  EXPECT_EQ(in.coverage, 1.0);
  // Inside: exactly the calibration's formula on the GP's own outputs.
  double x[r2d::kR2dPaperInputs];
  ASSERT_TRUE(r2d::r2d_features(rf, x));
  r2d::R2dGpOutputs g;
  tte.gp_outputs(x, true, &g);
  EXPECT_EQ(g.excess, 0.0);
  const double p = in.p_deform;
  EXPECT_NEAR(in.deform[1], in.rigid[1] + g.corr_linear[1] + 0.5 * g.corr[1], 1e-12);
  EXPECT_NEAR(in.deform_sd[1] * in.deform_sd[1],
              1.2 * g.corr_var[1] + 0.3 * in.rigid_sd[1] * in.rigid_sd[1] + 0.0004 * p + 1e-6,
              1e-12);
  EXPECT_NEAR(in.deform[0], in.rigid[0] + g.corr_linear[0] + g.corr[0],
              1e-12);  // identity calibration
  // Further and further out along one input: the correction fades, sigma
  // grows, P(deform) tends to the base rate.
  double last_sd = in.deform_sd[1], last_w = 1;
  for (double k : {2.0, 4.0, 8.0, 30.0}) {
    r2d::RigidFeatures far = rf;
    far.curv[1] = m.scaling[3].center + k * m.scaling[3].scale * m.scaling[3].sd;
    tte.predict(far, true, &out);
    EXPECT_LE(out.coverage, last_w);
    EXPECT_GE(out.deform_sd[1], last_sd * 0.999) << k;
    last_w = out.coverage;
    last_sd = out.deform_sd[1];
  }
  EXPECT_LT(last_w, 1e-6);
  for (int a = 0; a < 4; ++a) EXPECT_NEAR(out.deform[a], out.rigid[a], 1e-6);
  EXPECT_NEAR(out.p_deform, 0.07, 1e-6);
  EXPECT_GT(out.deform_sd[1], 3 * in.deform_sd[1]);
  // A non-finite input is as far as an input can be.
  r2d::RigidFeatures bad = rf;
  bad.curv[0] = NAN;
  tte.predict(bad, true, &out);
  EXPECT_EQ(out.coverage, 0.0);
  for (int a = 0; a < 4; ++a) {
    EXPECT_EQ(out.deform[a], out.rigid[a]);
    EXPECT_TRUE(std::isfinite(out.deform_sd[a]));
  }
  // Switched off, the correction stays whatever the input.
  m.fallback.enabled = false;
  r2d::R2dTte off(m);
  r2d::RigidFeatures far = rf;
  far.curv[1] = m.scaling[3].center + 30 * m.scaling[3].scale * m.scaling[3].sd;
  off.predict(far, true, &out);
  EXPECT_EQ(out.coverage, 1.0);
}

// Format 4: each angle's shares per bin of the GP's confidence, written and
// read back exactly, and applied by the bin the state's confidence falls in
// (the variances are computed for it even when only means are asked).
TEST(R2dModel, SharesByConfidenceRoundTripAndAreAppliedPerState) {
  const std::string dir = temp_dir("bins") + "/m";
  r2d::R2dModel m = small_model(6);
  // States near the training inputs and far from them (where the GP's
  // variance reaches its prior), and their confidence in the left bogie's
  // correction: the edges at its tertiles, so that every bin is met.
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0, 1);
  std::vector<r2d::RigidFeatures> states(300);
  std::vector<double> rhos;
  {
    r2d::R2dTte probe(m);
    for (size_t s = 0; s < states.size(); ++s) {
      r2d::RigidFeatures& rf = states[s];
      rf.gp.samples = 40;
      rf.curv_valid = true;
      const double spread = s % 2 ? 0.3 : 4.0;
      for (int a = 0; a < 4; ++a) {
        rf.gp.mean[a] = m.scaling[2 * a].center + spread * g(rng) * m.scaling[2 * a].scale;
        rf.gp.var[a] = 1e-4;
        rf.curv[a] = m.scaling[2 * a + 1].center + spread * g(rng) * m.scaling[2 * a + 1].scale;
      }
      double x[r2d::kR2dPaperInputs];
      ASSERT_TRUE(r2d::r2d_features(rf, x));
      r2d::R2dGpOutputs go;
      probe.gp_outputs(x, true, &go);
      rhos.push_back(go.corr_var[2] / probe.prior_var(2));
    }
  }
  std::vector<double> sorted = rhos;
  std::sort(sorted.begin(), sorted.end());
  r2d::R2dAngleCalibration& c = m.calibration[2];
  c.bins = 3;
  c.edge = {sorted[100], sorted[200]};
  ASSERT_LT(c.edge[0], c.edge[1]);
  ASSERT_LT(c.edge[1], 1.0);
  c.shrink = {0.9, 0.4, 0.0};
  c.shrink_linear = {1.0, 0.5, 0.25};
  r2d::write_r2d_model(dir, &m, cfg(), false);
  const r2d::R2dModel l = r2d::load_r2d_model(dir, cfg());
  for (int a = 0; a < 4; ++a) {
    EXPECT_EQ(l.calibration[a].bins, m.calibration[a].bins) << a;
    for (int b = 0; b < l.calibration[a].bins; ++b) {
      EXPECT_EQ(l.calibration[a].shrink[b], m.calibration[a].shrink[b]);
      EXPECT_EQ(l.calibration[a].shrink_linear[b], m.calibration[a].shrink_linear[b]);
    }
  }
  EXPECT_EQ(l.calibration[2].edge, c.edge);
  r2d::R2dTte tte(l);
  std::array<int, 3> seen{};
  for (size_t s = 0; s < states.size(); ++s) {
    double x[r2d::kR2dPaperInputs];
    ASSERT_TRUE(r2d::r2d_features(states[s], x));
    r2d::R2dGpOutputs go;
    tte.gp_outputs(x, false, &go);
    ASSERT_TRUE(go.has_var);  // the bins need it
    EXPECT_EQ(go.corr_var[2] / tte.prior_var(2), rhos[s]);
    r2d::R2dPrediction p;
    tte.predict(states[s], false, &p);
    const int b = rhos[s] <= c.edge[0] ? 0 : rhos[s] <= c.edge[1] ? 1 : 2;
    ++seen[b];
    const double corr = c.shrink_linear[b] * go.corr_linear[2] + c.shrink[b] * go.corr[2];
    EXPECT_NEAR(p.deform[2], p.rigid[2] + p.coverage * corr, 1e-12) << rhos[s];
  }
  for (int b = 0; b < 3; ++b) EXPECT_GE(seen[b], 99) << b;
}

// A format-3 model (one share per angle) still loads, as one bin; shares
// outside [0, 1] and edges that do not rise within (0, 1) are refused.
namespace {
// A model directory beside `good` (its Kin-GP-VE file) from a model.yaml
// body (checksummed here) and a posterior.
void write_model_dir(const std::string& good, const std::string& d, const std::string& body,
                     const std::string& bin) {
  fs::create_directories(d);
  std::ofstream(d + "/model.yaml", std::ios::binary | std::ios::trunc)
      << body << r2d::checksum_line(body);
  std::ofstream(d + "/posterior.bin", std::ios::binary | std::ios::trunc) << bin;
  fs::copy_file(good + "/kin_gp_ve.yaml", d + "/kin_gp_ve.yaml");
}
// A posterior.bin as an older format wrote it (its version, its checksum).
std::string posterior_as_version(std::string bin, uint32_t version, uint64_t* checksum) {
  std::memcpy(&bin[8], &version, 4);
  r2d::Fnv1a64 h;
  h.add(bin.data(), bin.size() - 8);
  std::memcpy(&bin[bin.size() - 8], &h.h, 8);
  *checksum = h.h;
  return bin;
}
// A model.yaml body without its bounds block (formats 3 to 5).
std::string without_bounds(std::string y) {
  const size_t a = y.find("# bounds: mean +- k sigma");
  const size_t b = y.find("fallback: {");
  EXPECT_NE(a, std::string::npos);
  EXPECT_NE(b, std::string::npos);
  return y.erase(a, b - a);
}
// A model.yaml body without its appearance_experience block (formats 3, 4;
// the bounds block after it goes too).
std::string without_appearance(std::string y) {
  const size_t a = y.find("# the rover's experience keyed by appearance");
  const size_t b = y.find("fallback: {");
  EXPECT_NE(a, std::string::npos);
  EXPECT_NE(b, std::string::npos);
  return y.erase(a, b - a);
}
}  // namespace

TEST(R2dModel, FormatFourLoadsWithoutAppearanceExperienceAndABadOneIsRefused) {
  const std::string base = temp_dir("v4");
  r2d::R2dModel m = small_model(8);
  m.has_appearance_experience = true;
  m.appearance_experience.scale.fill(0.01);
  const std::string good = base + "/good";
  r2d::write_r2d_model(good, &m, cfg(), false);
  const std::string y5 = r2d::test::read_file(good + "/model.yaml");
  std::string bin = r2d::test::read_file(good + "/posterior.bin");
  const std::string body = y5.substr(0, y5.rfind("# fnv1a64"));
  auto write = [&](const std::string& d, const std::string& y, const std::string& b) {
    write_model_dir(good, d, y, b);
  };
  auto replace = [](std::string s, const std::string& a, const std::string& b) {
    const size_t at = s.find(a);
    EXPECT_NE(at, std::string::npos) << a;
    return at == std::string::npos ? s : s.replace(at, a.size(), b);
  };
  uint64_t h4 = 0;
  const std::string b4 = posterior_as_version(bin, 4, &h4);
  std::string y4 = without_appearance(replace(body, "format_version: 6", "format_version: 4"));
  y4 = replace(y4, "fnv1a64: \"" + m.id + "\"", "fnv1a64: \"" + r2d::hex64(h4) + "\"");
  write(base + "/v4", y4, b4);
  const r2d::R2dModel l = r2d::load_r2d_model(base + "/v4", cfg());
  EXPECT_FALSE(l.has_appearance_experience);
  // Format 6 without the block, or with an unusable kernel: refused.
  write(base + "/missing", without_appearance(body), bin);
  expect_refused(base + "/missing", "appearance_experience", cfg());
  write(base + "/zero-scale", replace(body, "scale: [ 0.01,", "scale: [ 0,"), bin);
  expect_refused(base + "/zero-scale", "scale is not positive", cfg());
}

TEST(R2dModel, FormatThreeLoadsAsOneBinAndBadBinsAreRefused) {
  const std::string base = temp_dir("v3");
  r2d::R2dModel m = small_model(7);
  m.calibration[1].shrink[0] = 0.375;
  m.calibration[1].shrink_linear[0] = 0.625;
  const std::string good = base + "/good";
  r2d::write_r2d_model(good, &m, cfg(), false);
  const std::string y4 = r2d::test::read_file(good + "/model.yaml");
  const std::string b4 = r2d::test::read_file(good + "/posterior.bin");
  auto body_of = [](const std::string& y) { return y.substr(0, y.rfind("# fnv1a64")); };
  auto write = [&](const std::string& d, const std::string& body, const std::string& bin) {
    write_model_dir(good, d, body, bin);
  };
  auto replace_all = [](std::string s, const std::string& a, const std::string& b) {
    for (size_t at = s.find(a); at != std::string::npos; at = s.find(a, at + b.size()))
      s.replace(at, a.size(), b);
    return s;
  };
  // As format 3 wrote it: version 3 in both files, scalar shares.
  uint64_t h3 = 0;
  const std::string b3 = posterior_as_version(b4, 3, &h3);
  std::string y3 = body_of(y4);
  y3 = replace_all(y3, "format_version: 6", "format_version: 3");
  y3 = without_appearance(y3);
  y3 = replace_all(y3, "fnv1a64: \"" + m.id + "\"", "fnv1a64: \"" + r2d::hex64(h3) + "\"");
  y3 = replace_all(y3, "edges: [ ], ", "");
  y3 = replace_all(y3, "shrink_linear: [ 1 ]", "shrink_linear: 1");
  y3 = replace_all(y3, "shrink: [ 1 ]", "shrink: 1");
  y3 = replace_all(y3, "shrink_linear: [ 0.625 ]", "shrink_linear: 0.625");
  y3 = replace_all(y3, "shrink: [ 0.375 ]", "shrink: 0.375");
  ASSERT_EQ(y3.find("edges: ["), std::string::npos) << y3;
  write(base + "/v3", y3, b3);
  const r2d::R2dModel l = r2d::load_r2d_model(base + "/v3", cfg());
  EXPECT_EQ(l.calibration[1].bins, 1);
  EXPECT_EQ(l.calibration[1].shrink[0], 0.375);
  EXPECT_EQ(l.calibration[1].shrink_linear[0], 0.625);
  // A format-3 posterior under a format-6 model.yaml: refused.
  write(
      base + "/mixed-version",
      replace_all(body_of(y4), "fnv1a64: \"" + m.id + "\"", "fnv1a64: \"" + r2d::hex64(h3) + "\""),
      b3);
  expect_refused(base + "/mixed-version", "header", cfg());
  // Bad bins.
  const std::string y = body_of(y4);
  write(base + "/share", replace_all(y, "shrink: [ 0.375 ]", "shrink: [ 1.5 ]"), b4);
  expect_refused(base + "/share", "shrinks must be in [0, 1]", cfg());
  write(base + "/falling",
        replace_all(y, "edges: [ ], shrink_linear: [ 0.625 ], shrink: [ 0.375 ]",
                    "edges: [ 0.6, 0.2 ], shrink_linear: [ 1, 1, 1 ], shrink: [ 1, 1, 1 ]"),
        b4);
  expect_refused(base + "/falling", "edges: must rise", cfg());
  write(base + "/counts",
        replace_all(y, "edges: [ ], shrink_linear: [ 0.625 ], shrink: [ 0.375 ]",
                    "edges: [ 0.5 ], shrink_linear: [ 1 ], shrink: [ 1, 1 ]"),
        b4);
  expect_refused(base + "/counts", "expected 2 numbers", cfg());
  write(base + "/version", replace_all(y, "format_version: 6", "format_version: 2"), b4);
  expect_refused(base + "/version", "format_version 2", cfg());
}

// Format 6: the bounds' multipliers round-trip exactly; a format-5 model
// (no bounds block) loads with the normal distribution's, uncalibrated;
// a format-6 model without the block, with a multiplier that is not a
// positive number or one smaller at 99 % than at 95 % is refused.
TEST(R2dModel, BoundsRoundTripAFormatFiveModelLoadsUncalibratedAndBadBoundsAreRefused) {
  const std::string base = temp_dir("bounds");
  r2d::R2dModel m = small_model(9);
  m.bounds.calibrated = true;
  m.bounds.margin_calibrated = true;
  m.bounds.com_xyz = {0.01, -0.02, 0.12};
  m.bounds.rows = {1234, 567};
  m.bounds.deformed_rows = {12, 345};
  m.bounds.rigid_rows = 1801;
  for (int k = 0; k < r2d::kBoundKinds; ++k)
    for (int l = 0; l < r2d::kBoundLevels; ++l)
      for (int q = 0; q < r2d::kBoundQuantities; ++q) {
        m.bounds.rigid[k][l][q] = 1.25 + 0.5 * l + 0.125 * q + 2 * k;
        for (int g = 0; g < r2d::kBoundGroups; ++g)
          m.bounds.deform[k][l][g][q] = 1.5 + 0.75 * l + 0.25 * g + 0.0625 * q + 3 * k;
      }
  const std::string good = base + "/good";
  r2d::write_r2d_model(good, &m, cfg(), false);
  const r2d::R2dModel l = r2d::load_r2d_model(good, cfg());
  EXPECT_TRUE(l.bounds.calibrated);
  EXPECT_TRUE(l.bounds.margin_calibrated);
  EXPECT_EQ(l.bounds.com_xyz, m.bounds.com_xyz);
  EXPECT_EQ(l.bounds.rows, m.bounds.rows);
  EXPECT_EQ(l.bounds.deformed_rows, m.bounds.deformed_rows);
  EXPECT_EQ(l.bounds.rigid_rows, 1801);
  EXPECT_EQ(l.bounds.rigid, m.bounds.rigid);
  EXPECT_EQ(l.bounds.deform, m.bounds.deform);
  // Another centre of mass: the margin's multipliers are the normal's.
  const r2d::R2dBounds other = l.bounds.for_com({0, 0, 0.3});
  EXPECT_FALSE(other.margin_calibrated);
  EXPECT_EQ(other.deform[1][1][1][r2d::kBoundMargin],
            r2d::normal_bound_multiplier(1, r2d::kBoundMargin));
  EXPECT_EQ(other.rigid[0][0][r2d::kBoundMargin],
            r2d::normal_bound_multiplier(0, r2d::kBoundMargin));
  EXPECT_EQ(other.deform[1][1][1][2], m.bounds.deform[1][1][1][2]);
  const r2d::R2dBounds& lb = l.bounds;
  EXPECT_EQ(lb.multiplier(r2d::BoundKind::kWorstGround, 1, false, 0.7, 3), lb.deform[1][1][1][3]);
  EXPECT_EQ(lb.multiplier(r2d::BoundKind::kMarginal, 0, false, 0.2, 3), lb.deform[0][0][0][3]);
  EXPECT_EQ(lb.multiplier(r2d::BoundKind::kWorstGround, 0, true, 0.7, 1), lb.rigid[1][0][1]);
  EXPECT_TRUE(l.bounds.for_com(m.bounds.com_xyz).margin_calibrated);

  const std::string y6 = r2d::test::read_file(good + "/model.yaml");
  const std::string bin = r2d::test::read_file(good + "/posterior.bin");
  const std::string body = y6.substr(0, y6.rfind("# fnv1a64"));
  auto replace = [](std::string s, const std::string& a, const std::string& b) {
    const size_t at = s.find(a);
    EXPECT_NE(at, std::string::npos) << a;
    return at == std::string::npos ? s : s.replace(at, a.size(), b);
  };
  uint64_t h5 = 0;
  const std::string b5 = posterior_as_version(bin, 5, &h5);
  std::string y5 = without_bounds(replace(body, "format_version: 6", "format_version: 5"));
  y5 = replace(y5, "fnv1a64: \"" + m.id + "\"", "fnv1a64: \"" + r2d::hex64(h5) + "\"");
  write_model_dir(good, base + "/v5", y5, b5);
  const r2d::R2dModel l5 = r2d::load_r2d_model(base + "/v5", cfg());
  EXPECT_FALSE(l5.bounds.calibrated);
  EXPECT_EQ(l5.bounds.deform[1][0][1][0], r2d::normal_bound_multiplier(0, 0));
  EXPECT_NEAR(r2d::normal_bound_multiplier(0, 0), 1.959964, 1e-6);
  EXPECT_NEAR(r2d::normal_bound_multiplier(1, r2d::kBoundMargin), 2.326348, 1e-6);

  write_model_dir(good, base + "/missing", without_bounds(body), bin);
  expect_refused(base + "/missing", "bounds: missing", cfg());
  // The first of rigid's numbers (level 95 %, roll) made negative, then
  // made larger than its 99 % twin.
  write_model_dir(good, base + "/negative", replace(body, "rigid: [ 1.25,", "rigid: [ -1.25,"),
                  bin);
  expect_refused(base + "/negative", "multipliers must be finite", cfg());
  write_model_dir(good, base + "/falling", replace(body, "rigid: [ 1.25,", "rigid: [ 9.5,"), bin);
  expect_refused(base + "/falling", "multipliers must be finite", cfg());
  write_model_dir(good, base + "/levels",
                  replace(body, "confidence: [ 0.94999999999999996,", "confidence: [ 0.9,"), bin);
  expect_refused(base + "/levels", "bounds.confidence", cfg());
}
