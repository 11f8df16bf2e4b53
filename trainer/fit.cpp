#include "fit.hpp"

#include <nlopt.h>
#include <omp.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <random>

#include "core/gp/conv_mogp.hpp"

namespace r2d {

gp::Matrix kmeans_inducing(const gp::Matrix& X, int m, unsigned seed, int iterations) {
  const int N = static_cast<int>(X.rows()), D = static_cast<int>(X.cols());
  m = std::min(m, N);
  std::mt19937 rng(seed);
  gp::Matrix C(m, D);
  std::vector<double> d2(N, std::numeric_limits<double>::infinity());
  C.row(0) = X.row(std::uniform_int_distribution<int>(0, N - 1)(rng));
  for (int k = 1; k < m; ++k) {
    double total = 0;
    for (int i = 0; i < N; ++i) {
      d2[i] = std::min(d2[i], (X.row(i) - C.row(k - 1)).squaredNorm());
      total += d2[i];
    }
    double u = std::uniform_real_distribution<double>(0, total)(rng);
    int pick = N - 1;
    for (int i = 0; i < N; ++i) {
      u -= d2[i];
      if (u <= 0) {
        pick = i;
        break;
      }
    }
    C.row(k) = X.row(pick);
  }
  std::vector<int> assign(N);
  for (int it = 0; it < iterations; ++it) {
    for (int i = 0; i < N; ++i) {
      int best = 0;
      double bd = std::numeric_limits<double>::infinity();
      for (int k = 0; k < m; ++k) {
        const double dd = (X.row(i) - C.row(k)).squaredNorm();
        if (dd < bd) {
          bd = dd;
          best = k;
        }
      }
      assign[i] = best;
    }
    gp::Matrix S = gp::Matrix::Zero(m, D);
    std::vector<int> n(m, 0);
    for (int i = 0; i < N; ++i) {
      S.row(assign[i]) += X.row(i);
      ++n[assign[i]];
    }
    for (int k = 0; k < m; ++k)
      if (n[k] > 0) C.row(k) = S.row(k) / n[k];  // an empty cluster keeps its centre
  }
  return C;
}

std::pair<double, double> fit_platt(const std::vector<double>& s, const std::vector<double>& y,
                                    const std::vector<double>& w) {
  double a = 1, b = 0;
  const double ridge = 1e-6;
  for (int it = 0; it < 50; ++it) {
    double ga = -ridge * a, gb = 0, haa = ridge, hab = 0, hbb = 1e-12;
    for (size_t i = 0; i < s.size(); ++i) {
      const double p = 1.0 / (1.0 + std::exp(-(a * s[i] + b)));
      const double e = w[i] * (y[i] - p), h = w[i] * p * (1 - p);
      ga += e * s[i];
      gb += e;
      haa += h * s[i] * s[i];
      hab += h * s[i];
      hbb += h;
    }
    const double det = haa * hbb - hab * hab;
    if (!(std::fabs(det) > 0)) break;
    const double da = (hbb * ga - hab * gb) / det, db = (haa * gb - hab * ga) / det;
    a += da;
    b += db;
    if (std::fabs(da) + std::fabs(db) < 1e-10) break;
  }
  return {a, b};
}

namespace {

struct Objective {
  const gp::MoData* d;
  const gp::Matrix* Z;
  gp::ConvParams base;
  std::vector<double> s0;  // scale of each S (the optimiser sees S / s0)
  gp::PitcOptions po;
  int evals = 0;
  double best = std::numeric_limits<double>::infinity();
  std::chrono::steady_clock::time_point t0;
  const FitProgress* progress;
  int restart = 0, restarts = 0;
  std::chrono::steady_clock::time_point last;
  gp::Log log;
};

gp::ConvParams params_of(const Objective& o, const double* x) {
  gp::ConvParams p = o.base;
  std::vector<double> v(x, x + p.size());
  for (size_t i = 0; i < o.s0.size(); ++i) v[p.off_S() + i] *= o.s0[i];
  p.from_vector(v);
  return p;
}

double nlopt_f(unsigned n, const double* x, double* grad, void* data) {
  auto* o = static_cast<Objective*>(data);
  ++o->evals;
  const gp::ConvParams p = params_of(*o, x);
  const double scale = 1.0 / (static_cast<double>(o->d->X.rows()) * p.Q);
  std::vector<double> g;
  double lml;
  try {
    lml = gp::mogp_pitc_lml(p, *o->d, *o->Z, grad ? &g : nullptr, o->po, o->log);
  } catch (const std::exception&) {
    // A step into a numerically impossible region: tell the optimiser it is bad.
    if (grad) std::fill(grad, grad + n, 0.0);
    return 1e10;
  }
  if (grad) {
    for (unsigned i = 0; i < n; ++i) grad[i] = -g[i] * scale;
    for (size_t i = 0; i < o->s0.size(); ++i) grad[p.off_S() + i] *= o->s0[i];
  }
  const double f = -lml * scale;
  o->best = std::min(o->best, f);
  const auto now = std::chrono::steady_clock::now();
  if (o->progress && *o->progress && now - o->last > std::chrono::seconds(2)) {
    o->last = now;
    char b[200];
    std::snprintf(b, sizeof b,
                  "[fit] restart %d/%d, evaluation %d: -lml/point %.5f (best %.5f), %.0f s",
                  o->restart + 1, o->restarts, o->evals, f, o->best,
                  std::chrono::duration<double>(now - o->t0).count());
    (*o->progress)(b);
  }
  return f;
}

}  // namespace

gp::PitcPosterior fit_r2d(const gp::MoData& d, const R2dFitOptions& opt, R2dFitReport* report,
                          const FitProgress& progress, const std::vector<double>& noise_floor) {
  const auto t0 = std::chrono::steady_clock::now();
  Eigen::setNbThreads(std::max(1, opt.threads));
  omp_set_num_threads(std::max(1, opt.threads));
  const int N = static_cast<int>(d.X.rows()), Q = static_cast<int>(d.Y.cols()),
            D = static_cast<int>(d.X.cols()), R = opt.latent;
  if (N < 2) throw std::runtime_error("fit: fewer than two training inputs");
  std::mt19937 rng(opt.seed);
  // The optimisation subset.
  std::vector<int> idx(N);
  std::iota(idx.begin(), idx.end(), 0);
  std::shuffle(idx.begin(), idx.end(), rng);
  const int n_opt = std::min(N, opt.opt_points);
  gp::MoData sub;
  sub.X.resize(n_opt, D);
  sub.Y.resize(n_opt, Q);
  sub.count.resize(n_opt);
  for (int i = 0; i < n_opt; ++i) {
    sub.X.row(i) = d.X.row(idx[i]);
    sub.Y.row(i) = d.Y.row(idx[i]);
    sub.count[i] = d.count[idx[i]];
  }
  const gp::Matrix Z = kmeans_inducing(d.X, opt.inducing, opt.seed);
  if (progress) {
    char b[160];
    std::snprintf(b, sizeof b,
                  "[fit] %d inputs x %d outputs; %d inducing inputs x %d latent; optimising on %d",
                  N, Q, static_cast<int>(Z.rows()), R, n_opt);
    progress(b);
  }
  // Start: smoothing and latent lengths about one (normalised inputs), each
  // latent process explaining an equal share of each output's variance.
  gp::ConvParams p0(Q, R, D);
  for (auto& l : p0.log_len) l = std::log(0.7);
  for (auto& l : p0.log_lat) l = std::log(1.0);
  for (int q = 0; q < Q; ++q) p0.log_noise[q] = std::log(0.3);
  Objective ob;
  ob.d = &sub;
  ob.Z = &Z;
  ob.s0.resize(static_cast<size_t>(Q) * R);
  for (int q = 0; q < Q; ++q) {
    for (int r = 0; r < R; ++r) {
      gp::GaussDiag g;
      g.set(gp::var_ff(p0, q, q, r));
      std::vector<double> zero(D, 0.0);
      ob.s0[q * R + r] = std::sqrt((1.0 / R) / g.at(zero.data(), zero.data()));
    }
  }
  ob.base = p0;
  ob.po.threads = opt.threads;
  ob.t0 = t0;
  ob.last = t0;
  ob.progress = &progress;
  ob.restarts = opt.restarts;
  ob.log = [&](const std::string& s) {
    if (progress) progress("[fit] " + s);
  };
  const int n = p0.size();
  std::vector<double> lb(n), ub(n);
  for (int i = 0; i < n; ++i) {
    if (i < p0.off_len()) {
      lb[i] = -30;
      ub[i] = 30;
    } else if (i < p0.off_noise()) {
      lb[i] = std::log(0.05);
      ub[i] = std::log(10.0);
    } else {
      const size_t q = static_cast<size_t>(i - p0.off_noise());
      lb[i] = std::log(q < noise_floor.size() ? std::max(1e-4, noise_floor[q]) : 1e-4);
      ub[i] = std::log(4.0);
    }
  }
  std::normal_distribution<double> gn(0, 0.3);
  std::uniform_real_distribution<double> u(0.5, 1.5);
  std::vector<double> best_x;
  double best_f = std::numeric_limits<double>::infinity();
  for (int k = 0; k < std::max(1, opt.restarts); ++k) {
    ob.restart = k;
    std::vector<double> x = p0.to_vector();
    for (size_t i = 0; i < ob.s0.size(); ++i) x[i] = 1.0;
    if (k > 0) {
      for (int i = 0; i < p0.off_noise(); ++i) {
        if (i < p0.off_len()) {
          x[i] = u(rng) * ((i % R) > 0 && gn(rng) < 0 ? -1 : 1);
        } else {
          x[i] += gn(rng);
        }
      }
    }
    for (int i = 0; i < n; ++i) x[i] = std::clamp(x[i], lb[i], ub[i]);
    nlopt_opt o = nlopt_create(NLOPT_LD_LBFGS, static_cast<unsigned>(n));
    nlopt_set_lower_bounds(o, lb.data());
    nlopt_set_upper_bounds(o, ub.data());
    nlopt_set_min_objective(o, nlopt_f, &ob);
    nlopt_set_maxeval(o, opt.max_evals);
    nlopt_set_ftol_rel(o, 1e-7);
    double f = 0;
    const nlopt_result res = nlopt_optimize(o, x.data(), &f);
    nlopt_destroy(o);
    if (progress) {
      char b[160];
      std::snprintf(b, sizeof b,
                    "[fit] restart %d/%d done: -lml/point %.5f (nlopt %d), %d evaluations so far",
                    k + 1, opt.restarts, f, static_cast<int>(res), ob.evals);
      progress(b);
    }
    if (std::isfinite(f) && f < best_f) {
      best_f = f;
      best_x = x;
    }
  }
  if (best_x.empty()) throw std::runtime_error("fit: every restart failed");
  const gp::ConvParams best = params_of(ob, best_x.data());
  if (progress) progress("[fit] posterior on every input");
  gp::PitcPosterior post = gp::mogp_pitc_posterior(best, d, Z, ob.po, ob.log);
  if (report) {
    report->lml_per_point = -best_f;
    report->evaluations = ob.evals;
    report->optimised_on = n_opt;
    report->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  return post;
}

}  // namespace r2d
