// The rover's experience in appearance space: the store's correction equals
// the kernel sum over every state taken in (worked out here, state by
// state) when each state keeps a prototype of its own; prototypes merge,
// forget and give up their slot as documented; nothing allocates; the file
// round-trips and a foreign or corrupt one is refused, leaving the store as
// it was. The trainer's replay and learning on planted data: a residual
// that follows the ground's colour is learnt from the log's own first
// metres and removed where it is planted, pure noise keeps nothing.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

#include "core/experience/appearance_memory.hpp"
#include "core/experience/experience_memory.hpp"
#include "learn/appearance_experience.hpp"
#include "support/alloc_counter.hpp"
#include "support/subprocess.hpp"

namespace {

constexpr int kD = r2d::kAppearanceDescriptors;
constexpr int kO = r2d::kExperienceOutputs;

r2d::AppearanceKernel unit_kernel() {
  r2d::AppearanceKernel k;
  k.scale.fill(0.01);
  k.length = 1.0;
  k.prior_count = {4, 8, 16, 2, 10};
  k.share = {1, 0.5, 1, 1, 0.25};
  return k;
}

std::array<double, kD> look(std::mt19937& rng, double spread) {
  std::normal_distribution<double> g(0, spread);
  std::array<double, kD> a{};
  for (double& v : a) v = g(rng);
  return a;
}

double d2_of(const std::array<double, kD>& a, const std::array<double, kD>& b,
             const r2d::AppearanceKernel& k) {
  double s = 0;
  for (int d = 0; d < kD; ++d) {
    const double e = (a[d] - b[d]) / k.scale[d];
    s += e * e;
  }
  return s / kD;
}

}  // namespace

TEST(AppearanceMemory, CorrectionIsTheKernelSumOverEveryStateTakenIn) {
  const r2d::AppearanceKernel k = unit_kernel();
  r2d::AppearanceSpec spec;
  spec.prototypes = 64;
  spec.merge = 1e-6;  // every state a prototype of its own
  spec.max_count = 1e6;
  spec.min_weight = 1e-12;
  r2d::AppearanceMemory m(k, spec);
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0, 0.05);
  std::vector<std::array<double, kD>> a;
  std::vector<std::array<double, kO>> r;
  for (int i = 0; i < 40; ++i) {
    a.push_back(look(rng, 0.01));
    std::array<double, kO> x{};
    for (double& v : x) v = g(rng);
    r.push_back(x);
    ASSERT_TRUE(m.add(a.back().data(), 100 + i, x));
  }
  EXPECT_EQ(m.stats().prototypes, 40);
  EXPECT_EQ(m.stats().states, 40);
  const std::array<double, kD> q = look(rng, 0.01);
  r2d::ExperienceCorrection c;
  ASSERT_TRUE(m.condition(q.data(), &c));
  EXPECT_EQ(c.sites, 40);
  double wn = 0;
  std::array<double, kO> ws{};
  for (size_t i = 0; i < a.size(); ++i) {
    const double w = std::exp(-0.5 * d2_of(q, a[i], k) / (k.length * k.length));
    wn += w;
    for (int o = 0; o < kO; ++o) ws[o] += w * r[i][o];
  }
  for (int o = 0; o < kO; ++o) {
    const double lambda = k.prior_count[o];
    // float storage: agreement to a few parts in a million of the residuals
    EXPECT_NEAR(c.mean[o], k.share[o] * ws[o] / (lambda + wn), 2e-6) << o;
    EXPECT_NEAR(c.explained[o], k.share[o] * wn / (lambda + wn) / (1 + lambda), 1e-5) << o;
  }
}

TEST(AppearanceMemory, OneLookRepeatedShrinksTowardsItsMeanAndNewLooksMoveNothing) {
  r2d::AppearanceKernel k = unit_kernel();
  k.share.fill(1);
  r2d::AppearanceSpec spec;
  spec.max_count = 1000;
  r2d::AppearanceMemory m(k, spec);
  std::array<double, kD> sand{};
  sand.fill(0.002);
  const std::array<double, kO> r = {0.0, 0.01, 0.05, -0.03, 0.6};
  for (int i = 0; i < 36; ++i) ASSERT_TRUE(m.add(sand.data(), i, r));
  EXPECT_EQ(m.stats().prototypes, 1);
  r2d::ExperienceCorrection c;
  ASSERT_TRUE(m.condition(sand.data(), &c));
  for (int o = 0; o < kO; ++o)
    EXPECT_NEAR(c.mean[o], 36.0 * r[o] / (k.prior_count[o] + 36.0), 1e-6) << o;
  // Ten of its scaled units away in every descriptor: weight exp(-50).
  std::array<double, kD> rock = sand;
  for (double& v : rock) v += 10 * 0.01;
  EXPECT_FALSE(m.condition(rock.data(), &c));
  for (int o = 0; o < kO; ++o) {
    EXPECT_EQ(c.mean[o], 0.0);
    EXPECT_EQ(c.explained[o], 0.0);
  }
  // Non-finite descriptors or residuals are not taken in.
  std::array<double, kD> bad = sand;
  bad[3] = NAN;
  EXPECT_FALSE(m.add(bad.data(), 99, r));
  std::array<double, kO> badr = r;
  badr[1] = INFINITY;
  EXPECT_FALSE(m.add(sand.data(), 99, badr));
  EXPECT_EQ(m.stats().states, 36);
}

TEST(AppearanceMemory, CountsForgetPastTheirCapAndAFullStoreMergesItsTwoMostAlikeLooks) {
  r2d::AppearanceKernel k = unit_kernel();
  k.share.fill(1);
  r2d::AppearanceSpec spec;
  spec.prototypes = 3;
  spec.max_count = 10;
  r2d::AppearanceMemory m(k, spec);
  std::array<double, kD> a{}, b{}, c{}, d{};
  b.fill(0.2);
  c.fill(0.25);  // b and c: the two most alike
  d.fill(-0.3);
  // 10 states of +0.1 then 10 of -0.1 on one look: the cap keeps the
  // running sum a forgetting one, so the later ones weigh more.
  for (int i = 0; i < 10; ++i) m.add(a.data(), i, {0.1, 0.1, 0.1, 0.1, 0.1});
  for (int i = 0; i < 10; ++i) m.add(a.data(), 10 + i, {-0.1, -0.1, -0.1, -0.1, -0.1});
  double sum = 0.1 * 10, count = 10;
  for (int i = 0; i < 10; ++i) {
    const double keep = 9.0 / count;
    sum = sum * keep - 0.1;
    count = count * keep + 1;
  }
  r2d::ExperienceCorrection x;
  ASSERT_TRUE(m.condition(a.data(), &x));
  EXPECT_NEAR(x.mean[2], sum / (k.prior_count[2] + count), 1e-5);
  EXPECT_LT(x.mean[2], 0.0);
  m.add(b.data(), 30, {0.2, 0, 0, 0, 0});
  m.add(c.data(), 31, {0.4, 0, 0, 0, 0});
  ASSERT_EQ(m.stats().prototypes, 3);
  m.add(d.data(), 32, {-0.5, 0, 0, 0, 0});  // full: b and c merge, d takes the slot
  EXPECT_EQ(m.stats().prototypes, 3);
  // b and c are one prototype half way between them, holding both states.
  std::array<double, kD> bc{};
  bc.fill(0.225);
  ASSERT_TRUE(m.condition(bc.data(), &x));
  EXPECT_EQ(x.sites, 1);
  EXPECT_NEAR(x.mean[0], 0.6 / (k.prior_count[0] + 2), 1e-6);
  ASSERT_TRUE(m.condition(d.data(), &x));
  EXPECT_NEAR(x.mean[0], -0.5 / (k.prior_count[0] + 1), 1e-6);
  ASSERT_TRUE(m.condition(a.data(), &x));
  EXPECT_NEAR(x.mean[2], sum / (k.prior_count[2] + count), 1e-5) << "a untouched by the merge";
}

TEST(AppearanceMemory, TakingInAndConditioningAllocateNothing) {
  r2d::AppearanceMemory m(unit_kernel(), r2d::AppearanceSpec{});
  std::mt19937 rng(3);
  const std::array<double, kO> r = {0.01, 0.02, 0.03, 0.04, 0.5};
  r2d::ExperienceCorrection c;
  std::vector<std::array<double, kD>> looks;
  for (int i = 0; i < 500; ++i) looks.push_back(look(rng, 0.03));
  r2d::test::arm_alloc_counter();
  for (int i = 0; i < 500; ++i) {
    m.add(looks[i].data(), i, r);
    m.condition(looks[(i * 7) % 500].data(), &c);
  }
  EXPECT_EQ(r2d::test::disarm_alloc_counter(), 0);
  EXPECT_EQ(m.stats().prototypes, r2d::AppearanceSpec{}.prototypes);
}

TEST(AppearanceMemory, FileRoundTripsAndForeignOrCorruptFilesAreRefused) {
  const std::string dir = r2d::test::make_temp_dir("appearance-experience");
  const std::string path = dir + "/app.bin";
  const r2d::AppearanceKernel k = unit_kernel();
  r2d::AppearanceMemory m(k, r2d::AppearanceSpec{});
  std::mt19937 rng(11);
  for (int i = 0; i < 80; ++i) {
    const auto a = look(rng, 0.02);
    m.add(a.data(), 1000 + i, {0.01 * (i % 3), -0.02, 0.03, 0.0, 0.4});
  }
  m.save(path, "abc123", 42);
  r2d::AppearanceMemory l(k, r2d::AppearanceSpec{});
  l.load(path, "abc123", 42);
  EXPECT_EQ(l.stats().prototypes, m.stats().prototypes);
  EXPECT_EQ(l.stats().states, m.stats().states);
  EXPECT_EQ(l.stats().oldest_utime, m.stats().oldest_utime);
  for (int t = 0; t < 10; ++t) {
    const auto q = look(rng, 0.02);
    r2d::ExperienceCorrection a, b;
    EXPECT_EQ(m.condition(q.data(), &a), l.condition(q.data(), &b));
    for (int o = 0; o < kO; ++o) EXPECT_EQ(a.mean[o], b.mean[o]);
  }
  const std::array<double, kD> mine{};
  auto refused = [&](const std::string& p, const std::string& id, uint64_t hash,
                     const r2d::AppearanceSpec& spec, const std::string& why) {
    r2d::AppearanceMemory t(k, spec);
    t.add(mine.data(), 1, {0.1, 0.1, 0.1, 0.1, 0.1});  // must survive the refusal
    try {
      t.load(p, id, hash);
      ADD_FAILURE() << "loaded a file that should be refused: " << why;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
    }
    EXPECT_EQ(t.stats().prototypes, 1);
    EXPECT_EQ(t.stats().states, 1);
  };
  const r2d::AppearanceSpec same;
  refused(path, "other", 42, same, "learnt with model abc123");
  refused(path, "abc123", 43, same, "another rover configuration");
  refused(dir + "/none.bin", "abc123", 42, same, "cannot be read");
  r2d::AppearanceSpec smaller;
  smaller.prototypes = 16;
  refused(path, "abc123", 42, smaller, "prototypes of another shape");
  const std::string bytes = r2d::test::read_file(path);
  std::string bad = bytes;
  bad[bad.size() / 2] ^= 0x20;
  std::ofstream(dir + "/flipped.bin", std::ios::binary) << bad;
  refused(dir + "/flipped.bin", "abc123", 42, same, "checksum mismatch");
  std::ofstream(dir + "/short.bin", std::ios::binary) << bytes.substr(0, 30);
  refused(dir + "/short.bin", "abc123", 42, same, "checksum mismatch");
  std::ofstream(dir + "/depth.bin", std::ios::binary) << std::string("R2DEXPE1") + bytes.substr(8);
  refused(dir + "/depth.bin", "abc123", 42, same, "not an r2d appearance experience file");
}

namespace {

// A synthetic drive over two grounds that look apart: every 0.05 m a state;
// patches of "sand" (its own look) where `planted` is added to the bogie
// residual (and the label), "soil" elsewhere, both with noise.
struct Drive {
  std::vector<r2d::ExperienceRecord> recs;
  std::vector<r2d::StatePrediction> offline;
  std::vector<uint8_t> sand;
};

Drive drive(unsigned seed, int states, double planted, double noise, double offset) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, 1);
  Drive d;
  for (int i = 0; i < states; ++i) {
    r2d::ExperienceRecord r;
    r.utime = 1'000'000 + 100'000LL * i;
    r.x = 0.05 * i;
    r.y = 0;
    r.log_index = 0;
    const bool sand = (i / 40) % 3 == 1;  // 2 m patches, a third of the way
    r.rigid.appearance_valid = true;
    for (int k = 0; k < kD; ++k)
      r.rigid.appearance[k] = offset + (sand ? 0.004 : -0.004) + 0.002 * g(rng);
    r2d::StatePrediction p;
    p.valid = true;
    p.p_deform = 0.2;
    for (int a = 0; a < r2d::kNumAngles; ++a) {
      r.rigid.gp.mean[a] = 0;
      p.r2d[a] = 0;
      p.r2d_sd[a] = 0.02;
      p.kin[a] = 0;
      r.experienced[a] = noise * g(rng);
    }
    if (sand) r.experienced[2] += planted;  // left bogie sinks in sand
    d.recs.push_back(r);
    d.offline.push_back(p);
    d.sand.push_back(sand);
  }
  return d;
}

double rms(const std::vector<double>& e) {
  double s = 0;
  for (double v : e) s += v * v;
  return std::sqrt(s / static_cast<double>(e.size()));
}

}  // namespace

TEST(AppearanceReplay, APlantedResidualThatFollowsTheLookIsLearntOnSiteAndOnlyThere) {
  const double planted = 0.05;  // rad, on the left bogie in sand
  const Drive train = drive(1, 1200, planted, 0.01, 0.0);
  r2d::AppearanceReplayOptions o;
  o.horizon = 1.0;
  r2d::AppearanceLearnReport rep;
  const r2d::AppearanceKernel k =
      r2d::learn_appearance_kernel(train.recs, train.offline, r2d::AppearanceSpec{}, o, &rep);
  EXPECT_GT(k.share[2], 0.8) << "the planted bogie";
  EXPECT_GT(rep.conditioned, 1000);
  // A held-out site whose every colour is shifted (as the descriptors are
  // relative, a shift like a white-balance error): learnt there afresh.
  const Drive site = drive(2, 1200, planted, 0.01, 0.003);
  r2d::ExperienceReplayStats st;
  const auto on =
      r2d::replay_with_appearance(site.recs, site.offline, k, r2d::AppearanceSpec{}, o, &st);
  EXPECT_GT(st.conditioned, 1000);
  // After the first two patches of sand (12 m), how much of the planted
  // signal is left on the bogie, and what the unplanted angles gained.
  std::vector<double> left, before, roll_on, roll_off;
  for (size_t i = 240; i < site.recs.size(); ++i) {
    const double e = on[i].r2d[2] - site.recs[i].experienced[2];
    const double e0 = site.offline[i].r2d[2] - site.recs[i].experienced[2];
    if (site.sand[i]) {
      left.push_back(on[i].r2d[2] - site.offline[i].r2d[2] - planted);
      before.push_back(e0);
    }
    roll_on.push_back(on[i].r2d[0] - site.recs[i].experienced[0]);
    roll_off.push_back(site.offline[i].r2d[0] - site.recs[i].experienced[0]);
    (void)e;
  }
  EXPECT_LT(rms(left), 0.2 * planted) << "at least 80 % of the planted signal removed";
  EXPECT_LE(rms(roll_on), 1.02 * rms(roll_off)) << "the unplanted roll left alone";
}

TEST(AppearanceReplay, PlantedNothingKeepsNothing) {
  const Drive train = drive(3, 1200, 0.0, 0.02, 0.0);
  r2d::AppearanceReplayOptions o;
  const r2d::AppearanceKernel k =
      r2d::learn_appearance_kernel(train.recs, train.offline, r2d::AppearanceSpec{}, o, nullptr);
  const Drive site = drive(4, 1200, 0.0, 0.02, 0.0);
  const auto on =
      r2d::replay_with_appearance(site.recs, site.offline, k, r2d::AppearanceSpec{}, o, nullptr);
  for (int a = 0; a < r2d::kNumAngles; ++a) {
    std::vector<double> e_on, e_off;
    for (size_t i = 0; i < site.recs.size(); ++i) {
      e_on.push_back(on[i].r2d[a] - site.recs[i].experienced[a]);
      e_off.push_back(site.offline[i].r2d[a] - site.recs[i].experienced[a]);
    }
    EXPECT_LE(rms(e_on), 1.01 * rms(e_off)) << "angle " << a;
  }
}

TEST(AppearanceReplay, LearningRefusesLogsWithoutColour) {
  Drive d = drive(5, 400, 0.05, 0.01, 0.0);
  for (auto& r : d.recs) r.rigid.appearance_valid = false;
  EXPECT_THROW(r2d::learn_appearance_kernel(d.recs, d.offline, r2d::AppearanceSpec{},
                                            r2d::AppearanceReplayOptions{}, nullptr),
               std::runtime_error);
}
