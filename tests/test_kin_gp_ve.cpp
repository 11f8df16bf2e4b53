// Kin-GP-VE's stencil and hole solves against a dense GP solve, written
// out here independently with Eigen, on the same samples.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "core/kinematics/kin_gp_ve.hpp"
#include "support/alloc_counter.hpp"

namespace {

using r2d::kNumAngles;

r2d::KinGpVeParams params() {
  r2d::KinGpVeParams p;
  // Different shapes per angle, so that a mix-up between them shows.
  const double sv[4] = {0.004, 0.006, 0.02, 0.015}, lxy[4] = {0.3, 0.25, 0.12, 0.15},
               lyaw[4] = {0.8, 1.2, 0.5, 0.6}, nv[4] = {0.0004, 0.0009, 0.002, 0.001},
               mu[4] = {0.01, -0.02, 0.0, 0.03};
  for (int a = 0; a < kNumAngles; ++a) {
    p.kernel[a] = {mu[a], sv[a], lxy[a], lyaw[a], nv[a]};
  }
  return p;
}

// The kernel as the design notes define it, independently of StateKernel.
double kernel(const r2d::StateKernel& k, double dx, double dy, double dpsi) {
  const double chord = 2 * std::sin(dpsi / 2);
  return k.signal_var * std::exp(-(dx * dx + dy * dy) / (2 * k.length_xy * k.length_xy) -
                                 chord * chord / (2 * k.length_yaw * k.length_yaw));
}

struct State {
  double x, y, psi;
};

// Dense GP posterior at q from samples at states s with values y.
void dense(const r2d::StateKernel& k, const std::vector<State>& s, const std::vector<double>& y,
           const State& q, double* mean, double* var) {
  const int n = static_cast<int>(s.size());
  if (n == 0) {
    *mean = k.mean;
    *var = k.signal_var;
    return;
  }
  Eigen::MatrixXd K(n, n);
  Eigen::VectorXd ks(n), r(n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j)
      K(i, j) = kernel(k, s[i].x - s[j].x, s[i].y - s[j].y, s[i].psi - s[j].psi);
    K(i, i) += k.noise_var;
    ks[i] = kernel(k, q.x - s[i].x, q.y - s[i].y, q.psi - s[i].psi);
    r[i] = y[i] - k.mean;
  }
  const Eigen::VectorXd alpha = K.fullPivLu().solve(r);
  const Eigen::VectorXd v = K.fullPivLu().solve(ks);
  *mean = k.mean + ks.dot(alpha);
  *var = k.signal_var - ks.dot(v);
}

constexpr double kRes = 0.05;

struct Lattice {
  int rows, cols, bins;
  std::array<std::vector<float>, kNumAngles> f;
  std::vector<uint8_t> valid;
  size_t idx(int b, int r, int c) const { return (static_cast<size_t>(b) * rows + r) * cols + c; }
};

Lattice random_lattice(int rows, int cols, int bins, double hole_p, unsigned seed) {
  Lattice L{rows, cols, bins, {}, {}};
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, 0.1);
  std::uniform_real_distribution<double> u(0, 1);
  const size_t n = static_cast<size_t>(rows) * cols * bins;
  for (auto& f : L.f) {
    f.resize(n);
    for (auto& v : f) v = static_cast<float>(g(rng));
  }
  L.valid.resize(n);
  for (auto& v : L.valid) v = u(rng) > hole_p ? 1 : 0;
  return L;
}

// The samples a node's window holds, as states relative to the node.
void window_samples(const Lattice& L, const r2d::KinGpVe& gp, int b, int r, int c, int a,
                    std::vector<State>* s, std::vector<double>* y) {
  const double bin = 2 * M_PI / L.bins;
  s->clear();
  y->clear();
  for (const auto& o : gp.offsets()) {
    const int rr = r + o.dr, cc = c + o.dc, bb = ((b + o.db) % L.bins + L.bins) % L.bins;
    if (rr < 0 || cc < 0 || rr >= L.rows || cc >= L.cols) continue;
    const size_t i = L.idx(bb, rr, cc);
    if (!L.valid[i]) continue;
    s->push_back({o.dc * kRes, o.dr * kRes, o.db * bin});
    y->push_back(L.f[a][i]);
  }
}

}  // namespace

// Every node of a region with random holes: refresh (stencil or hole solve)
// against the dense solve on the same window, to 1e-9 via predict() and to
// float precision through the float lattice.
TEST(KinGpVe, RefreshEqualsDenseWindowSolve) {
  const int bins = 8;
  r2d::KinGpVe gp(params(), kRes, bins);
  for (double hole_p : {0.0, 0.05, 0.3, 0.8}) {
    const Lattice L = random_lattice(9, 11, bins, hole_p, 7u + static_cast<unsigned>(hole_p * 100));
    const size_t n = L.valid.size();
    std::array<std::vector<float>, kNumAngles> mean, var;
    std::vector<uint8_t> support(n);
    r2d::LatticeIn in{L.rows, L.cols, bins, {}, L.valid.data()};
    r2d::LatticeOut out;
    for (int a = 0; a < kNumAngles; ++a) {
      mean[a].resize(n);
      var[a].resize(n);
      in.angle[a] = L.f[a].data();
      out.mean[a] = mean[a].data();
      out.var[a] = var[a].data();
    }
    out.support = support.data();
    r2d::RefreshStats st;
    gp.refresh(in, out, &st);
    EXPECT_EQ(st.full + st.partial + st.none, static_cast<long long>(n));
    EXPECT_EQ(st.solve_failures, 0);
    if (hole_p == 0.0) {
      EXPECT_GT(st.full, 0);
    } else {
      EXPECT_GT(st.partial, 0);
    }
    std::vector<State> s;
    std::vector<double> y, yw(static_cast<size_t>(kNumAngles) * gp.window());
    std::vector<uint8_t> known(gp.window());
    double worst = 0;
    for (int b = 0; b < bins; ++b) {
      for (int r = 0; r < L.rows; ++r) {
        for (int c = 0; c < L.cols; ++c) {
          // predict() on the gathered window, in double.
          for (int k = 0; k < gp.window(); ++k) {
            const auto& o = gp.offsets()[k];
            const int rr = r + o.dr, cc = c + o.dc, bb = ((b + o.db) % bins + bins) % bins;
            const bool in_region = rr >= 0 && cc >= 0 && rr < L.rows && cc < L.cols;
            known[k] = in_region && L.valid[L.idx(bb, rr, cc)];
            for (int a = 0; a < kNumAngles; ++a)
              yw[static_cast<size_t>(a) * gp.window() + k] =
                  known[k] ? L.f[a][L.idx(bb, rr, cc)] : 0;
          }
          r2d::GpPrediction p;
          gp.predict(yw.data(), known.data(), 0, 0, 0, true, &p);
          for (int a = 0; a < kNumAngles; ++a) {
            window_samples(L, gp, b, r, c, a, &s, &y);
            double m, v;
            dense(params().kernel[a], s, y, {0, 0, 0}, &m, &v);
            ASSERT_NEAR(p.mean[a], m, 1e-9)
                << "node " << b << "," << r << "," << c << " angle " << a;
            ASSERT_NEAR(p.var[a], std::max(0.0, v), 1e-9);
            worst = std::max(worst, std::fabs(p.mean[a] - m));
            const size_t node = L.idx(b, r, c);
            EXPECT_NEAR(mean[a][node], p.mean[a], 1e-6);
            EXPECT_NEAR(var[a][node], p.var[a], 1e-7);
            EXPECT_EQ(support[node], s.empty() ? r2d::kSupportNone
                                     : static_cast<int>(s.size()) == gp.window()
                                         ? r2d::kSupportFull
                                         : r2d::kSupportPartial);
          }
        }
      }
    }
    EXPECT_LT(worst, 1e-9);
  }
}

// The weight patterns kept are a cache, nothing more: a KinGpVe with one
// set of them (every new pattern evicts one) and one that holds them all
// give the same bits at every node, refresh after refresh (the
// second refresh of the large one solving nothing), and the small one
// solves at least as often.
TEST(KinGpVe, WeightPatternsKeptChangeNoBit) {
  const int bins = 8;
  r2d::KinGpVe small(params(), kRes, bins, 1), large(params(), kRes, bins, 1 << 16);
  const Lattice L = random_lattice(12, 12, bins, 0.3, 41u);
  const size_t n = L.valid.size();
  struct Out {
    std::array<std::vector<float>, kNumAngles> mean, var;
    std::vector<uint8_t> support;
  };
  auto run = [&](r2d::KinGpVe& gp, Out* o, r2d::RefreshStats* st) {
    r2d::LatticeIn in{L.rows, L.cols, bins, {}, L.valid.data()};
    r2d::LatticeOut out;
    o->support.assign(n, 0);
    for (int a = 0; a < kNumAngles; ++a) {
      o->mean[a].assign(n, 0.f);
      o->var[a].assign(n, 0.f);
      in.angle[a] = L.f[a].data();
      out.mean[a] = o->mean[a].data();
      out.var[a] = o->var[a].data();
    }
    out.support = o->support.data();
    gp.refresh(in, out, st);
  };
  Out a, b;
  r2d::RefreshStats sa[2], sb[2];
  for (int pass = 0; pass < 2; ++pass) {
    run(small, &a, &sa[pass]);
    run(large, &b, &sb[pass]);
    ASSERT_GT(sa[pass].partial, 100);
    EXPECT_EQ(a.support, b.support);
    for (int k = 0; k < kNumAngles; ++k) {
      EXPECT_EQ(0, std::memcmp(a.mean[k].data(), b.mean[k].data(), n * sizeof(float)));
      EXPECT_EQ(0, std::memcmp(a.var[k].data(), b.var[k].data(), n * sizeof(float)));
    }
  }
  // And the four angles solved side by side give predict()'s bits, angle
  // by angle (the mean everywhere; the variance where the window has holes,
  // since a complete window's comes from the stencil's own dot product).
  std::vector<double> yw(static_cast<size_t>(kNumAngles) * small.window());
  std::vector<uint8_t> known(small.window());
  int partial = 0;
  for (int bb = 0; bb < bins; ++bb)
    for (int r = 0; r < L.rows; ++r)
      for (int c = 0; c < L.cols; ++c) {
        int nk = 0;
        for (int k = 0; k < small.window(); ++k) {
          const auto& o = small.offsets()[k];
          const int rr = r + o.dr, cc = c + o.dc, b2 = ((bb + o.db) % bins + bins) % bins;
          known[k] = rr >= 0 && cc >= 0 && rr < L.rows && cc < L.cols && L.valid[L.idx(b2, rr, cc)];
          nk += known[k];
          for (int q = 0; q < kNumAngles; ++q)
            yw[static_cast<size_t>(q) * small.window() + k] =
                known[k] ? L.f[q][L.idx(b2, rr, cc)] : 0;
        }
        if (nk == 0) continue;
        r2d::GpPrediction pr;
        small.predict(yw.data(), known.data(), 0, 0, 0, true, &pr);
        const size_t node = L.idx(bb, r, c);
        for (int q = 0; q < kNumAngles; ++q) {
          ASSERT_EQ(a.mean[q][node], static_cast<float>(pr.mean[q])) << node << " angle " << q;
          if (nk < small.window()) {
            ASSERT_EQ(a.var[q][node], static_cast<float>(pr.var[q])) << node << " angle " << q;
          }
        }
        partial += nk < small.window();
      }
  EXPECT_GT(partial, 100);
  EXPECT_GE(sa[0].solves, sb[0].solves);
  EXPECT_GT(sa[1].solves, 10 * std::max<long long>(1, sb[1].solves));
  EXPECT_EQ(sb[1].solves, 0);  // everything seen on the first pass is still held
}

// Both hole strategies (few missing: via the window inverse; many missing:
// direct factor), for every count of missing samples.
TEST(KinGpVe, EveryHoleCountEqualsDense) {
  r2d::KinGpVe gp(params(), kRes, 32);
  const int n = gp.window();
  std::mt19937 rng(11);
  std::normal_distribution<double> g(0, 0.1);
  const double bin = 2 * M_PI / 32;
  for (int missing = 0; missing < n; ++missing) {
    std::vector<int> order(n);
    for (int i = 0; i < n; ++i) order[i] = i;
    std::shuffle(order.begin(), order.end(), rng);
    std::vector<uint8_t> known(n, 1);
    for (int i = 0; i < missing; ++i) known[order[i]] = 0;
    std::vector<double> y(static_cast<size_t>(kNumAngles) * n);
    for (auto& v : y) v = g(rng);
    // Off the node too: a pose between lattice states.
    const State q{0.013, -0.021, 0.07};
    r2d::GpPrediction p;
    gp.predict(y.data(), known.data(), q.x, q.y, q.psi, true, &p);
    EXPECT_EQ(p.samples, n - missing);
    for (int a = 0; a < kNumAngles; ++a) {
      std::vector<State> s;
      std::vector<double> ya;
      for (int k = 0; k < n; ++k) {
        if (!known[k]) continue;
        const auto& o = gp.offsets()[k];
        s.push_back({o.dc * kRes, o.dr * kRes, o.db * bin});
        ya.push_back(y[static_cast<size_t>(a) * n + k]);
      }
      double m, v;
      dense(params().kernel[a], s, ya, q, &m, &v);
      ASSERT_NEAR(p.mean[a], m, 1e-9) << missing << " missing, angle " << a;
      ASSERT_NEAR(p.var[a], v, 1e-9) << missing << " missing, angle " << a;
    }
  }
}

// When the window spans the whole data set (3 heading bins, a 5 x 5
// region), the local GP is the global one: the centre node equals a dense
// GP over every sample, with heading differences taken around the circle.
TEST(KinGpVe, WindowCoveringAllDataIsTheGlobalGp) {
  const int bins = 3;
  r2d::KinGpVe gp(params(), kRes, bins);
  const Lattice L = random_lattice(5, 5, bins, 0.25, 5);
  const double bin = 2 * M_PI / bins;
  for (int b = 0; b < bins; ++b) {
    std::vector<double> yw(static_cast<size_t>(kNumAngles) * gp.window());
    std::vector<uint8_t> known(gp.window());
    for (int k = 0; k < gp.window(); ++k) {
      const auto& o = gp.offsets()[k];
      const size_t i = L.idx(((b + o.db) % bins + bins) % bins, 2 + o.dr, 2 + o.dc);
      known[k] = L.valid[i];
      for (int a = 0; a < kNumAngles; ++a) yw[static_cast<size_t>(a) * gp.window() + k] = L.f[a][i];
    }
    r2d::GpPrediction p;
    gp.predict(yw.data(), known.data(), 0, 0, 0, true, &p);
    for (int a = 0; a < kNumAngles; ++a) {
      std::vector<State> s;
      std::vector<double> y;
      for (int bb = 0; bb < bins; ++bb) {
        for (int r = 0; r < 5; ++r) {
          for (int c = 0; c < 5; ++c) {
            const size_t i = L.idx(bb, r, c);
            if (!L.valid[i]) continue;
            s.push_back({c * kRes, r * kRes, bb * bin});
            y.push_back(L.f[a][i]);
          }
        }
      }
      double m, v;
      dense(params().kernel[a], s, y, {2 * kRes, 2 * kRes, b * bin}, &m, &v);
      EXPECT_NEAR(p.mean[a], m, 1e-9);
      EXPECT_NEAR(p.var[a], v, 1e-9);
    }
  }
}

TEST(KinGpVe, NoDataGivesThePriorAndDataNarrowsIt) {
  r2d::KinGpVe gp(params(), kRes, 32);
  const int n = gp.window();
  std::vector<double> y(static_cast<size_t>(kNumAngles) * n, 0.2);
  std::vector<uint8_t> known(n, 0);
  r2d::GpPrediction p;
  gp.predict(y.data(), known.data(), 0, 0, 0, true, &p);
  EXPECT_EQ(p.samples, 0);
  for (int a = 0; a < kNumAngles; ++a) {
    EXPECT_EQ(p.mean[a], params().kernel[a].mean);
    EXPECT_EQ(p.var[a], params().kernel[a].signal_var);
  }
  // Adding samples one at a time never widens the posterior.
  std::vector<double> last(kNumAngles, 1e9);
  for (int k = 0; k < n; ++k) {
    known[k] = 1;
    gp.predict(y.data(), known.data(), 0, 0, 0, true, &p);
    for (int a = 0; a < kNumAngles; ++a) {
      EXPECT_LE(p.var[a], last[a] + 1e-15);
      EXPECT_GE(p.var[a], 0.0);
      last[a] = p.var[a];
    }
  }
  // A complete window of a constant field sits close to it.
  for (int a = 0; a < kNumAngles; ++a) EXPECT_NEAR(p.mean[a], 0.2, 0.05);
}

TEST(KinGpVe, RefreshAllocatesNothing) {
  r2d::KinGpVe gp(params(), kRes, 32);
  const Lattice L = random_lattice(40, 40, 32, 0.2, 3);
  const size_t n = L.valid.size();
  std::array<std::vector<float>, kNumAngles> mean, var;
  std::vector<uint8_t> support(n);
  r2d::LatticeIn in{L.rows, L.cols, 32, {}, L.valid.data()};
  r2d::LatticeOut out;
  for (int a = 0; a < kNumAngles; ++a) {
    mean[a].resize(n);
    var[a].resize(n);
    in.angle[a] = L.f[a].data();
    out.mean[a] = mean[a].data();
    out.var[a] = var[a].data();
  }
  out.support = support.data();
  std::vector<double> y(static_cast<size_t>(kNumAngles) * gp.window(), 0.1);
  std::vector<uint8_t> known(gp.window(), 1);
  known[3] = 0;
  r2d::GpPrediction p;
  r2d::test::arm_alloc_counter();
  gp.refresh(in, out, nullptr);
  gp.predict(y.data(), known.data(), 0.01, 0.02, 0.03, true, &p);
  EXPECT_EQ(r2d::test::disarm_alloc_counter(), 0);
}

TEST(KinGpVe, RefusesUnusableParameters) {
  r2d::KinGpVeParams p = params();
  p.kernel[1].length_xy = 0;
  EXPECT_THROW(r2d::KinGpVe(p, kRes, 32), std::invalid_argument);
  p = params();
  p.kernel[2].noise_var = 0;
  EXPECT_THROW(r2d::KinGpVe(p, kRes, 32), std::invalid_argument);
  p = params();
  p.half_headings = 20;
  EXPECT_THROW(r2d::KinGpVe(p, kRes, 32), std::invalid_argument);
  p = params();
  p.kernel[0].signal_var = std::nan("");
  EXPECT_NE(r2d::check_params(p, 32), "");
}
