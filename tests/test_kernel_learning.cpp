// Learning the Kin-GP-VE kernel: the fit recovers a known kernel from
// states drawn from it; its gradients match finite differences; the noise
// estimate matches the noise put in; kernel files round-trip and are
// refused when truncated, edited or made for another configuration.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include "core/model/kin_gp_ve_file.hpp"
#include "learn/kernel_learning.hpp"
#include "support/default_config.hpp"

namespace {

constexpr auto& cfg = r2d::test::default_config;

// Truth kernels per angle: (signal_var, length_xy, length_yaw).
const double kTrue[4][3] = {
    {0.004, 0.25, 0.8}, {0.002, 0.4, 1.5}, {0.01, 0.15, 0.6}, {0.006, 0.3, 1.0}};

std::vector<r2d::StateSample> draw_states(int groups, int per_group, double noise_sd,
                                          unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> pos(0, 3), yaw(-M_PI, M_PI);
  std::normal_distribution<double> g(0, 1);
  std::vector<r2d::StateSample> out;
  for (int k = 0; k < groups; ++k) {
    // Every group at the same coordinates: only pairs within a group are
    // meaningful, and the learner must not mix them.
    std::vector<r2d::StateSample> s(per_group);
    for (auto& p : s) p = {pos(rng), pos(rng), yaw(rng), {}, k};
    for (int a = 0; a < 4; ++a) {
      Eigen::MatrixXd K(per_group, per_group);
      for (int i = 0; i < per_group; ++i) {
        for (int j = 0; j < per_group; ++j) {
          const double dx = s[i].x - s[j].x, dy = s[i].y - s[j].y;
          const double c = 2 * std::sin((s[i].yaw - s[j].yaw) / 2);
          K(i, j) = kTrue[a][0] * std::exp(-(dx * dx + dy * dy) / (2 * kTrue[a][1] * kTrue[a][1]) -
                                           c * c / (2 * kTrue[a][2] * kTrue[a][2]));
        }
        K(i, i) += 1e-9;
      }
      const Eigen::MatrixXd L = K.llt().matrixL();
      Eigen::VectorXd z(per_group);
      for (int i = 0; i < per_group; ++i) z[i] = g(rng);
      const Eigen::VectorXd f = L * z;
      for (int i = 0; i < per_group; ++i) s[i].phi[a] = 0.02 + f[i] + noise_sd * g(rng);
    }
    out.insert(out.end(), s.begin(), s.end());
  }
  return out;
}

}  // namespace

TEST(KernelLearning, RecoversAKnownKernel) {
  const auto s = draw_states(3, 1400, 0.002, 4);
  const r2d::EmpiricalCovariance c = r2d::empirical_covariance(s, 0.6, 0.02, 16);
  EXPECT_GT(c.pairs, 50000);
  r2d::KernelFitOptions o;
  o.max_fit_yaw = M_PI / 2;
  for (int a = 0; a < 4; ++a) {
    r2d::KernelFitReport rep;
    const r2d::StateKernel k = r2d::fit_state_kernel(c, a, o, &rep);
    EXPECT_GT(rep.restarts_converged, 0);
    EXPECT_NEAR(k.mean, 0.02, 0.5 * std::sqrt(kTrue[a][0]));
    EXPECT_NEAR(k.signal_var / kTrue[a][0], 1.0, 0.35) << "angle " << a;
    EXPECT_NEAR(k.length_xy / kTrue[a][1], 1.0, 0.25) << "angle " << a;
    EXPECT_NEAR(k.length_yaw / kTrue[a][2], 1.0, 0.35) << "angle " << a;
  }
}

TEST(KernelLearning, MisfitGradientMatchesFiniteDifferences) {
  const auto s = draw_states(1, 600, 0.002, 9);
  const r2d::EmpiricalCovariance c = r2d::empirical_covariance(s, 0.6, 0.02, 16);
  r2d::KernelFitOptions o;
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 10; ++trial) {
    const int a = trial % 4;
    double x[3] = {std::log(0.004) + u(rng), std::log(0.3) + u(rng), std::log(0.8) + u(rng)}, g[3];
    r2d::kernel_misfit(c, a, x, o, g);
    for (int i = 0; i < 3; ++i) {
      const double h = 1e-6;
      double xp[3] = {x[0], x[1], x[2]}, xm[3] = {x[0], x[1], x[2]};
      xp[i] += h;
      xm[i] -= h;
      const double fd =
          (r2d::kernel_misfit(c, a, xp, o, nullptr) - r2d::kernel_misfit(c, a, xm, o, nullptr)) /
          (2 * h);
      EXPECT_NEAR(g[i], fd, 1e-6 * (1 + std::fabs(fd))) << "trial " << trial << " param " << i;
    }
  }
}

TEST(KernelLearning, NoiseIsDemKinsSpreadAboutExperience) {
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0, 1);
  std::vector<r2d::ExperienceRecord> recs(4000);
  const double sd[4] = {0.01, 0.02, 0.03, 0.015};
  for (size_t i = 0; i < recs.size(); ++i) {
    auto& r = recs[i];
    r.x = 0.01 * static_cast<double>(i % 200);
    r.y = 0.01 * static_cast<double>(i / 200);
    r.yaw = 0.1;
    r.experienced = {0.05 * g(rng), 0.05 * g(rng), 0.05 * g(rng), 0.05 * g(rng)};
    r.rigid.dem.valid = true;
    r.rigid.dem.roll = r.experienced[0] + sd[0] * g(rng);
    r.rigid.dem.pitch = r.experienced[1] + sd[1] * g(rng);
    r.rigid.dem.bogie_left = r.experienced[2] + sd[2] * g(rng);
    r.rigid.dem.bogie_right = r.experienced[3] + sd[3] * g(rng);
  }
  // A tenth "deformed": far off, and left out of the noise.
  for (size_t i = 0; i < recs.size(); i += 10) recs[i].rigid.dem.pitch += 0.3;
  r2d::KinGpVeLearnReport rep;
  const r2d::KinGpVeParams p = r2d::learn_kin_gp_ve(recs, r2d::KinGpVeLearnOptions{}, &rep);
  EXPECT_NEAR(static_cast<double>(rep.residuals), 3600, 10);  // a 3.3-sigma draw may cross 0.1 rad
  for (int a = 0; a < 4; ++a) {
    EXPECT_NEAR(std::sqrt(p.kernel[a].noise_var) / sd[a], 1.0, 0.1);
    // Nothing under these wheels says where DEM-Kin is worse: the σ is a
    // constant, the residuals' spread.
    EXPECT_NEAR(std::sqrt(p.kernel[a].base_var()) / sd[a], 1.0, 0.1);
    EXPECT_EQ(p.kernel[a].map_gain, 0);
    EXPECT_EQ(p.kernel[a].footprint_gain, 0);
    EXPECT_EQ(p.kernel[a].pose_gain, 0);
  }
  EXPECT_EQ(r2d::check_params(p, 32), "");
}

// The σ model against residuals drawn from a known one: their variance a
// constant plus 4 x the footprint term, nothing from the map term (which
// varies as much), on 20 000 residuals.
TEST(KernelLearning, SigmaModelRecoversAPlantedDependenceOnTheGroundUnderTheWheels) {
  std::mt19937 rng(11);
  std::normal_distribution<double> z(0, 1);
  std::uniform_real_distribution<double> u(-7, -4), ug(-2, 1);
  const double floor_var = std::pow(0.1 * M_PI / 180, 2), base = 1e-4, gain = 4, pose = 9e-4;
  std::vector<double> res, mv, fv, gv;
  for (int i = 0; i < 20000; ++i) {
    mv.push_back(std::pow(10.0, u(rng)));
    fv.push_back(std::pow(10.0, u(rng)));
    gv.push_back(std::pow(10.0, ug(rng)));  // (0.1 - 3 rad/m)^2
    res.push_back(std::sqrt(floor_var + base + gain * fv.back() + pose * gv.back()) * z(rng));
  }
  const r2d::SdModelFit f = r2d::fit_sd_model(res, mv, fv, gv, floor_var);
  EXPECT_NEAR(f.footprint_gain / gain, 1.0, 0.1);
  EXPECT_NEAR(f.pose_gain / pose, 1.0, 0.1);
  EXPECT_NEAR((f.sd_var - floor_var) / base, 1.0, 0.15);
  EXPECT_LT(f.map_gain, 0.1);
  EXPECT_LT(f.nll, f.nll_constant - 0.05);
  // Planted nothing: the same residual spread, unrelated to any term.
  for (double& r : res) r = std::sqrt(floor_var + base) * z(rng);
  const r2d::SdModelFit g = r2d::fit_sd_model(res, mv, fv, gv, floor_var);
  EXPECT_EQ(g.map_gain, 0);
  EXPECT_EQ(g.footprint_gain, 0);
  EXPECT_EQ(g.pose_gain, 0);
  EXPECT_NEAR(g.sd_var / (floor_var + base), 1.0, 0.05);
}

// The bogies' σ model: one footprint gain for both sides, each side its own
// constant. Drawn from that model with the left side on rougher ground (its
// footprint spreads 10x the right's), 8 000 residuals a side: the shared fit
// recovers the gain and both constants. Planted nothing on either side: no
// gain, each side its own constant.
TEST(KernelLearning, TheBogiesShareTheSigmaModelsGainsAndKeepTheirConstants) {
  std::mt19937 rng(12);
  std::normal_distribution<double> z(0, 1);
  std::uniform_real_distribution<double> rough(-6, -4), smooth(-7, -5), ug(-2, 1);
  const double floor_var = std::pow(0.1 * M_PI / 180, 2), gain = 3;
  const double base[2] = {1e-4, 4e-4};
  std::vector<double> res[2], mv[2], fv[2], gv[2];
  for (int side = 0; side < 2; ++side) {
    for (int i = 0; i < 8000; ++i) {
      mv[side].push_back(std::pow(10.0, smooth(rng)));
      fv[side].push_back(std::pow(10.0, side == 0 ? rough(rng) : smooth(rng)));
      gv[side].push_back(std::pow(10.0, ug(rng)) * 1e-8);
      res[side].push_back(std::sqrt(floor_var + base[side] + gain * fv[side].back()) * z(rng));
    }
  }
  auto fit = [&] {
    return r2d::fit_sd_model_shared({{res[0], mv[0], fv[0], gv[0]}, {res[1], mv[1], fv[1], gv[1]}},
                                    floor_var);
  };
  const std::vector<r2d::SdModelFit> f = fit();
  ASSERT_EQ(f.size(), 2u);
  for (int side = 0; side < 2; ++side) {
    EXPECT_NEAR(f[side].footprint_gain / gain, 1.0, 0.15) << side;
    EXPECT_NEAR((f[side].sd_var - floor_var) / base[side], 1.0, 0.15) << side;
    EXPECT_LT(f[side].map_gain, 0.3) << side;
  }
  EXPECT_EQ(f[0].footprint_gain, f[1].footprint_gain);
  EXPECT_EQ(f[0].map_gain, f[1].map_gain);
  EXPECT_EQ(f[0].pose_gain, f[1].pose_gain);
  // One group is the single fit.
  const r2d::SdModelFit one = r2d::fit_sd_model(res[0], mv[0], fv[0], gv[0], floor_var);
  const r2d::SdModelFit alone =
      r2d::fit_sd_model_shared({{res[0], mv[0], fv[0], gv[0]}}, floor_var)[0];
  EXPECT_EQ(one.footprint_gain, alone.footprint_gain);
  EXPECT_EQ(one.sd_var, alone.sd_var);
  // Nothing planted: the constants, each side's own.
  for (int side = 0; side < 2; ++side)
    for (double& r : res[side]) r = std::sqrt(floor_var + base[side]) * z(rng);
  const std::vector<r2d::SdModelFit> g = fit();
  for (int side = 0; side < 2; ++side) {
    EXPECT_EQ(g[side].footprint_gain, 0) << side;
    EXPECT_EQ(g[side].map_gain, 0) << side;
    EXPECT_NEAR(g[side].sd_var / (floor_var + base[side]), 1.0, 0.06) << side;
  }
}

namespace {

r2d::KinGpVeFile sample_file() {
  r2d::KinGpVeFile f;
  for (int a = 0; a < 4; ++a)
    f.params.kernel[a] = {0.001 * a - 0.0013, 0.0031 + a * 1e-4, 0.27,    0.9,
                          1e-4 / 3,           2e-4 + 1e-5 * a,   0.5 * a, 3.25};
  f.config_hash = r2d::model_relevant_hash(cfg());
  f.logs = {"out/sim/train.log", "a \"quoted\" name"};
  f.states = 38689;
  f.pairs = 123456789;
  f.residuals = 30000;
  return f;
}

std::string temp_path(const char* name) {
  const auto p =
      std::filesystem::temp_directory_path() / ("r2d_test_" + std::to_string(::getpid()) + name);
  std::filesystem::remove(p);
  return p.string();
}

}  // namespace

TEST(KinGpVeFile, RoundTripsExactly) {
  const std::string path = temp_path("kernel.yaml");
  const r2d::KinGpVeFile f = sample_file();
  r2d::write_kin_gp_ve(path, f, cfg(), false);
  const r2d::KinGpVeFile g = r2d::load_kin_gp_ve(path, cfg());
  for (int a = 0; a < 4; ++a) {
    EXPECT_EQ(g.params.kernel[a].mean, f.params.kernel[a].mean);
    EXPECT_EQ(g.params.kernel[a].signal_var, f.params.kernel[a].signal_var);
    EXPECT_EQ(g.params.kernel[a].length_xy, f.params.kernel[a].length_xy);
    EXPECT_EQ(g.params.kernel[a].length_yaw, f.params.kernel[a].length_yaw);
    EXPECT_EQ(g.params.kernel[a].noise_var, f.params.kernel[a].noise_var);
    EXPECT_EQ(g.params.kernel[a].sd_var, f.params.kernel[a].sd_var);
    EXPECT_EQ(g.params.kernel[a].map_gain, f.params.kernel[a].map_gain);
    EXPECT_EQ(g.params.kernel[a].footprint_gain, f.params.kernel[a].footprint_gain);
    EXPECT_EQ(g.params.kernel[a].pose_gain, f.params.kernel[a].pose_gain);
  }
  EXPECT_EQ(g.logs, f.logs);
  EXPECT_EQ(g.states, f.states);
  EXPECT_EQ(g.pairs, f.pairs);
  // Never silently replaced.
  EXPECT_THROW(r2d::write_kin_gp_ve(path, f, cfg(), false), std::runtime_error);
  EXPECT_NO_THROW(r2d::write_kin_gp_ve(path, f, cfg(), true));
  std::filesystem::remove(path);
}

// A file of format 1 (no σ model) still loads, and states the σ it was
// written with: the sample noise alone.
TEST(KinGpVeFile, AVersionOneFileLoadsWithTheSigmaItWasWrittenWith) {
  const std::string path = temp_path("v1.yaml");
  const std::string text = r2d::format_kin_gp_ve(sample_file(), cfg());
  std::string body = text.substr(0, text.rfind("# fnv1a64 "));
  body.replace(body.find("format_version: 2"), 17, "format_version: 1");
  for (size_t at; (at = body.find(", sd_var: ")) != std::string::npos;)
    body.erase(at, body.find(" }", at) - at);
  ASSERT_EQ(body.find("_gain: "), std::string::npos);
  std::ofstream(path, std::ios::binary | std::ios::trunc) << body + r2d::checksum_line(body);
  const r2d::KinGpVeFile g = r2d::load_kin_gp_ve(path, cfg());
  for (int a = 0; a < 4; ++a) {
    EXPECT_EQ(g.params.kernel[a].base_var(), sample_file().params.kernel[a].noise_var);
    EXPECT_EQ(g.params.kernel[a].map_gain, 0);
    EXPECT_EQ(g.params.kernel[a].footprint_gain, 0);
    EXPECT_EQ(g.params.kernel[a].pose_gain, 0);
  }
  // Format 2 without the σ model is refused, naming the field.
  body = text.substr(0, text.rfind("# fnv1a64 "));
  const size_t at = body.find(", map_gain: ");
  body.erase(at, body.find(",", at + 1) - at);
  std::ofstream(path, std::ios::binary | std::ios::trunc) << body + r2d::checksum_line(body);
  try {
    r2d::load_kin_gp_ve(path, cfg());
    ADD_FAILURE() << "accepted a format-2 file without map_gain";
  } catch (const r2d::ModelError& e) {
    EXPECT_NE(std::string(e.what()).find("map_gain: missing"), std::string::npos) << e.what();
  }
  std::filesystem::remove(path);
}

TEST(KinGpVeFile, RefusesTruncatedEditedAndForeignFiles) {
  const std::string path = temp_path("bad.yaml");
  const std::string text = r2d::format_kin_gp_ve(sample_file(), cfg());
  auto expect_refused = [&](const std::string& content, const std::string& why,
                            const r2d::Config& c) {
    std::ofstream(path, std::ios::binary | std::ios::trunc) << content;
    try {
      r2d::load_kin_gp_ve(path, c);
      ADD_FAILURE() << "accepted a file that should fail with: " << why;
    } catch (const r2d::ModelError& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
    }
  };
  expect_refused(text.substr(0, text.size() / 2), "no checksum line", cfg());
  std::string edited = text;
  edited[edited.find("length_xy: ") + 11] = '9';
  expect_refused(edited, "checksum mismatch", cfg());
  r2d::Config other = cfg();
  other.rover.half_track += 0.01;
  expect_refused(text, "config_hash", other);
  // A well-formed file with unusable numbers (checksum recomputed).
  std::string body = text.substr(0, text.rfind("# fnv1a64 "));
  body.replace(body.find("half_cells: 2"), 13, "half_cells: 9");
  expect_refused(body + r2d::checksum_line(body), "half_cells", cfg());
  body = text.substr(0, text.rfind("# fnv1a64 "));
  body.replace(body.find("format_version: 2"), 17, "format_version: 7");
  expect_refused(body + r2d::checksum_line(body), "format_version 7", cfg());
  std::filesystem::remove(path);
  EXPECT_THROW(r2d::load_kin_gp_ve(path, cfg()), r2d::ModelError);  // missing
}
