#include "learn/fit.hpp"

#include <omp.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <random>
#include <stdexcept>

#include "core/gp/conv_mogp.hpp"
#include "learn/bounded_minimiser.hpp"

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

std::array<double, 3> fit_logistic2(const std::vector<double>& s1, const std::vector<double>& s2,
                                    const std::vector<double>& y, const std::vector<double>& w) {
  Eigen::Vector3d th(1, 1, 0);
  const double ridge = 1e-6;
  for (int it = 0; it < 60; ++it) {
    Eigen::Vector3d g = -ridge * th;
    g[2] = 0;
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    H(0, 0) = H(1, 1) = ridge;
    H(2, 2) = 1e-12;
    for (size_t i = 0; i < y.size(); ++i) {
      const Eigen::Vector3d f(s1[i], s2[i], 1.0);
      const double p = 1.0 / (1.0 + std::exp(-th.dot(f)));
      g += w[i] * (y[i] - p) * f;
      H += w[i] * p * (1 - p) * f * f.transpose();
    }
    const Eigen::Vector3d step = H.ldlt().solve(g);
    if (!step.allFinite()) break;
    th += step;
    if (step.cwiseAbs().sum() < 1e-10) break;
  }
  return {th[0], th[1], th[2]};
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
  bool exact = false;
  double prior_sd = 0, prior_mu = 0;  // on the log length scales (x), 0: none
  // The optimiser's variables: full parameter i is variable map[i] (tied
  // parameters share one; -1: held at fixed[i]); rep[j] is the first full
  // parameter of variable j.
  std::vector<int> map, rep;
  std::vector<double> fixed;
};

gp::ConvParams params_of(const Objective& o, const double* x) {
  gp::ConvParams p = o.base;
  std::vector<double> v(o.map.size());
  for (size_t i = 0; i < v.size(); ++i) v[i] = o.map[i] < 0 ? o.fixed[i] : x[o.map[i]];
  for (size_t i = 0; i < o.s0.size(); ++i) v[p.off_S() + i] *= o.s0[i];
  p.from_vector(v);
  return p;
}

// Variable j of the optimiser for every full parameter: each its own, or
// with `tie`, one smoothing length per (latent, input) shared by every
// output (the latent lengths, S and noises stay their own); a smoothing
// length of an input the mask switches off for its output is no variable
// (-1: held where the start put it).
void variables_of(const gp::ConvParams& p, bool tie, const std::vector<uint8_t>& mask,
                  std::vector<int>* map, std::vector<int>* rep) {
  const int n = p.size(), RD = p.R * p.D;
  map->assign(n, 0);
  rep->clear();
  for (int i = 0; i < n; ++i) {
    if (i >= p.off_len() && i < p.off_lat()) {
      const int k = i - p.off_len(), rd = k % RD;  // k = (q R + r) D + d
      const int q = k / RD, d = k % p.D;
      if (!mask.empty() && !mask[static_cast<size_t>(q) * p.D + d]) {
        (*map)[i] = -1;
        continue;
      }
      if (tie && k >= RD) {
        (*map)[i] = (*map)[p.off_len() + rd];
        continue;
      }
    }
    (*map)[i] = static_cast<int>(rep->size());
    rep->push_back(i);
  }
}

double nlopt_f(unsigned n, const double* x, double* grad, void* data) {
  auto* o = static_cast<Objective*>(data);
  ++o->evals;
  const gp::ConvParams p = params_of(*o, x);
  const double scale = 1.0 / (static_cast<double>(o->d->X.rows()) * p.Q);
  std::vector<double> g;
  double lml;
  try {
    lml = o->exact ? gp::mogp_exact_lml(p, *o->d, grad ? &g : nullptr, o->log)
                   : gp::mogp_pitc_lml(p, *o->d, *o->Z, grad ? &g : nullptr, o->po, o->log);
  } catch (const std::exception&) {
    // A step into a numerically impossible region: tell the optimiser it is bad.
    if (grad) std::fill(grad, grad + n, 0.0);
    return 1e10;
  }
  if (grad) {
    for (double& v : g) v = -v * scale;
    for (size_t i = 0; i < o->s0.size(); ++i) g[p.off_S() + i] *= o->s0[i];
    std::fill(grad, grad + n, 0.0);
    for (size_t i = 0; i < g.size(); ++i)
      if (o->map[i] >= 0) grad[o->map[i]] += g[i];
  }
  double prior = 0;
  if (o->prior_sd > 0) {
    const double w = 1.0 / (o->prior_sd * o->prior_sd);
    for (unsigned j = 0; j < n; ++j) {
      const int i = o->rep[j];
      if (i < p.off_len() || i >= p.off_noise()) continue;
      const double dx = x[j] - o->prior_mu;
      prior += 0.5 * w * dx * dx;
      if (grad) grad[j] += w * dx * scale;
    }
  }
  const double f = (-lml + prior) * scale;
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

Eigen::MatrixXd ridge_coefficients(const gp::MoData& d, const std::vector<int>& rows,
                                   const std::vector<int>& inputs, const std::vector<int>& outputs,
                                   double ridge) {
  const int k = static_cast<int>(inputs.size()), P = static_cast<int>(outputs.size());
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(k + 1, k + 1), B = Eigen::MatrixXd::Zero(k + 1, P);
  Eigen::VectorXd f(k + 1), y(P);
  for (int i : rows) {
    f[0] = 1;
    for (int j = 0; j < k; ++j) f[1 + j] = d.X(i, inputs[j]);
    for (int j = 0; j < P; ++j) y[j] = d.Y(i, outputs[j]);
    const double w = d.count[i];
    A.noalias() += w * f * f.transpose();
    B.noalias() += w * f * y.transpose();
  }
  for (int j = 1; j <= k; ++j) A(j, j) += ridge;
  A(0, 0) += 1e-9;
  return A.ldlt().solve(B);
}

std::vector<double> fit_linear_mean(const gp::MoData& d, const std::vector<int>& rows, double ridge,
                                    const std::vector<uint8_t>& mask) {
  const int D = static_cast<int>(d.X.cols()), Q = static_cast<int>(d.Y.cols());
  std::vector<int> all;
  if (rows.empty()) {
    all.resize(d.X.rows());
    std::iota(all.begin(), all.end(), 0);
  }
  const std::vector<int>& rs = rows.empty() ? all : rows;
  if (!mask.empty() && mask.size() != static_cast<size_t>(Q) * D)
    throw std::runtime_error("linear mean: the input mask is not outputs x inputs");
  std::vector<double> out(static_cast<size_t>(Q) * (D + 1), 0.0);
  std::vector<int> every_input(D), every_output(Q);
  std::iota(every_input.begin(), every_input.end(), 0);
  std::iota(every_output.begin(), every_output.end(), 0);
  if (mask.empty()) {
    // One normal system for every output.
    const Eigen::MatrixXd beta = ridge_coefficients(d, rs, every_input, every_output, ridge);
    for (int q = 0; q < Q; ++q)
      for (int k = 0; k <= D; ++k) out[static_cast<size_t>(q) * (D + 1) + k] = beta(k, q);
    return out;
  }
  // One per output, on its own inputs (the others' coefficients stay 0).
  for (int q = 0; q < Q; ++q) {
    std::vector<int> kept;
    for (int k = 0; k < D; ++k)
      if (mask[static_cast<size_t>(q) * D + k]) kept.push_back(k);
    const Eigen::MatrixXd beta = ridge_coefficients(d, rs, kept, {q}, ridge);
    out[static_cast<size_t>(q) * (D + 1)] = beta(0, 0);
    for (size_t j = 0; j < kept.size(); ++j)
      out[static_cast<size_t>(q) * (D + 1) + 1 + kept[j]] =
          beta(1 + static_cast<Eigen::Index>(j), 0);
  }
  return out;
}

gp::MoData residual_of(const gp::MoData& d, const std::vector<double>& linear) {
  gp::MoData r = d;
  if (linear.empty()) return r;
  const int D = static_cast<int>(d.X.cols()), Q = static_cast<int>(d.Y.cols());
  for (int i = 0; i < d.X.rows(); ++i) {
    for (int q = 0; q < Q; ++q) {
      const double* b = &linear[static_cast<size_t>(q) * (D + 1)];
      double v = b[0];
      for (int k = 0; k < D; ++k) v += b[1 + k] * d.X(i, k);
      r.Y(i, q) -= v;
    }
  }
  return r;
}

double decorrelation_time(const std::vector<double>& row_time, const gp::MoData& d, int outputs,
                          double max_lag) {
  const int N = static_cast<int>(d.Y.rows());
  if (row_time.size() != static_cast<size_t>(N) || N < 2 || outputs < 1) return NAN;
  constexpr double kBin = 0.1;  // s
  const int bins = std::max(1, static_cast<int>(std::ceil(max_lag / kBin)));
  std::vector<int> order(N);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return row_time[a] < row_time[b]; });
  // Each output's mean and variance, then the lagged products per bin.
  std::vector<double> mean(outputs, 0.0), var(outputs, 0.0);
  for (int q = 0; q < outputs; ++q) {
    for (int i = 0; i < N; ++i) mean[q] += d.Y(i, q);
    mean[q] /= N;
    for (int i = 0; i < N; ++i) var[q] += (d.Y(i, q) - mean[q]) * (d.Y(i, q) - mean[q]);
    var[q] = std::max(var[q] / N, 1e-300);
  }
  std::vector<double> prod(bins, 0.0), cnt(bins, 0.0);
  for (int a = 0; a < N; ++a) {
    const int i = order[a];
    for (int b = a + 1; b < N; ++b) {
      const int j = order[b];
      const double dt = row_time[j] - row_time[i];
      if (dt >= max_lag) break;
      const int k = std::min(bins - 1, static_cast<int>(dt / kBin));
      double c = 0;
      for (int q = 0; q < outputs; ++q) c += (d.Y(i, q) - mean[q]) * (d.Y(j, q) - mean[q]) / var[q];
      prod[k] += c / outputs;
      cnt[k] += 1;
    }
  }
  // The first lag at which the mean correlation falls below 1/e (bins with
  // too few pairs to say are skipped).
  for (int k = 0; k < bins; ++k)
    if (cnt[k] >= 20 && prod[k] / cnt[k] < std::exp(-1.0)) return (k + 0.5) * kBin;
  return max_lag;
}

std::vector<int> optimisation_subset(const std::vector<double>& row_time, int N,
                                     const R2dFitOptions& opt, std::mt19937& rng,
                                     double* used_spacing) {
  std::vector<int> idx;
  if (used_spacing) *used_spacing = 0;
  if (row_time.size() == static_cast<size_t>(N) && opt.opt_spacing > 0) {
    // One row drawn at random from each window of opt_spacing seconds (the
    // windows start at a random offset). Short logs would leave too few
    // windows: the spacing then shrinks to give kMinWindows of them.
    constexpr int kMinWindows = 200;
    std::vector<int> order(N);
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(),
                     [&](int a, int b) { return row_time[a] < row_time[b]; });
    double span = 0;  // seconds of driving the rows cover (logs apart)
    for (size_t i = 1; i < order.size(); ++i)
      span += std::min(row_time[order[i]] - row_time[order[i - 1]], 10.0);
    const double spacing =
        std::min(opt.opt_spacing, span / std::min(kMinWindows, std::max(1, opt.opt_points)));
    if (used_spacing) *used_spacing = spacing;
    const double off = std::uniform_real_distribution<double>(0, spacing)(rng);
    size_t i = 0;
    while (i < order.size()) {
      const double w = std::floor((row_time[order[i]] + off) / spacing);
      size_t j = i;
      while (j < order.size() && std::floor((row_time[order[j]] + off) / spacing) == w) ++j;
      idx.push_back(order[i + std::uniform_int_distribution<size_t>(0, j - i - 1)(rng)]);
      i = j;
    }
  } else {
    idx.resize(N);
    std::iota(idx.begin(), idx.end(), 0);
  }
  std::shuffle(idx.begin(), idx.end(), rng);
  if (static_cast<int>(idx.size()) > opt.opt_points) idx.resize(opt.opt_points);
  return idx;
}

std::vector<double> input_relevance(const gp::ConvParams& p) {
  std::vector<double> rel(static_cast<size_t>(p.Q) * p.D, 0.0);
  const std::vector<double> zero(p.D, 0.0);
  for (int q = 0; q < p.Q; ++q) {
    double wsum = 0;
    for (int r = 0; r < p.R; ++r) {
      const std::vector<double> v = gp::var_ff(p, q, q, r);  // 2 len^2 + lat^2 per input
      const double S = p.S[static_cast<size_t>(q) * p.R + r];
      const double w = S * S * gp::gauss_diag(zero.data(), v.data(), p.D);
      wsum += w;
      for (int d = 0; d < p.D; ++d) rel[static_cast<size_t>(q) * p.D + d] += w / v[d];
    }
    for (int d = 0; d < p.D; ++d) {
      double& x = rel[static_cast<size_t>(q) * p.D + d];
      x = wsum > 0 ? std::sqrt(x / wsum) : 0.0;
    }
  }
  return rel;
}

std::vector<int> decorrelated_subset(const std::vector<double>& row_time, const gp::MoData& d,
                                     const R2dFitOptions& opt, std::mt19937& rng,
                                     double* used_spacing, double* tau) {
  const int Q = static_cast<int>(d.Y.cols());
  const double t =
      decorrelation_time(row_time, d, std::max(1, Q - 1), 10.0);  // the angles, not the label
  if (tau) *tau = t;
  R2dFitOptions sopt = opt;
  if (opt.opt_spacing < 0) sopt.opt_spacing = std::isfinite(t) ? std::clamp(t, 0.1, 5.0) : 2.0;
  return optimisation_subset(row_time, static_cast<int>(d.X.rows()), sopt, rng, used_spacing);
}

gp::PitcPosterior posterior_on_rows(const gp::MoData& d, const std::vector<int>& rows,
                                    const gp::ConvParams& p, const gp::Matrix& Z, int threads) {
  gp::MoData sub;
  const int n = static_cast<int>(rows.size());
  sub.X.resize(n, d.X.cols());
  sub.Y.resize(n, d.Y.cols());
  sub.count.resize(n);
  for (int i = 0; i < n; ++i) {
    sub.X.row(i) = d.X.row(rows[i]);
    sub.Y.row(i) = d.Y.row(rows[i]);
    sub.count[i] = d.count[rows[i]];
  }
  gp::PitcOptions po;
  po.threads = threads;
  return gp::mogp_pitc_posterior(p, sub, Z, po);
}

gp::PitcPosterior fit_r2d(const gp::MoData& d, const R2dFitOptions& opt, R2dFitReport* report,
                          const FitProgress& progress, const std::vector<double>& noise_floor,
                          const std::vector<std::string>& input_names,
                          const std::vector<std::string>& output_names,
                          const std::vector<double>& row_time) {
  const auto t0 = std::chrono::steady_clock::now();
  Eigen::setNbThreads(std::max(1, opt.threads));
  omp_set_num_threads(std::max(1, opt.threads));
  const int N = static_cast<int>(d.X.rows()), Q = static_cast<int>(d.Y.cols()),
            D = static_cast<int>(d.X.cols()), R = opt.latent;
  if (N < 2) throw std::runtime_error("fit: fewer than two training inputs");
  std::mt19937 rng(opt.seed);
  // The subset's spacing: given, or the residuals' decorrelation time.
  double spacing = 0, tau = NAN;
  const std::vector<int> idx = decorrelated_subset(row_time, d, opt, rng, &spacing, &tau);
  const int n_opt = static_cast<int>(idx.size());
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
    char b[200];
    std::snprintf(b, sizeof b,
                  "[fit] %d inputs x %d outputs; %d inducing inputs x %d latent; optimising on %d"
                  " (%.2g s apart; the residuals decorrelate in %.2g s)",
                  N, Q, static_cast<int>(Z.rows()), R, n_opt, spacing, tau);
    progress(b);
  }
  // Start: smoothing and latent lengths about one (normalised inputs), each
  // latent process explaining an equal share of each output's variance.
  gp::ConvParams p0(Q, R, D);
  for (auto& l : p0.log_len) l = std::log(0.7);
  for (auto& l : p0.log_lat) l = std::log(1.0);
  for (int q = 0; q < Q; ++q) p0.log_noise[q] = std::log(0.3);
  if (!opt.input_mask.empty()) {
    if (opt.input_mask.size() != static_cast<size_t>(Q) * D)
      throw std::runtime_error("fit: the input mask is not outputs x inputs");
    if (opt.tie_smoothing)
      throw std::runtime_error("fit: tied smoothing lengths and an input mask cannot be combined");
    for (int q = 0; q < Q; ++q)
      for (int r = 0; r < R; ++r)
        for (int k = 0; k < D; ++k)
          if (!opt.input_mask[static_cast<size_t>(q) * D + k])
            p0.log_len[static_cast<size_t>((q * R + r) * D + k)] = std::log(opt.max_length);
  }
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
  ob.exact = opt.exact_objective;
  ob.prior_sd = opt.length_prior_sd;
  ob.prior_mu = std::log(opt.length_prior_mean);
  if (ob.exact && static_cast<long long>(n_opt) * Q > 4000)
    throw std::runtime_error(
        "fit: the exact objective needs at most 4000 output values on the "
        "optimisation subset; raise --opt-spacing or lower --opt-points");
  ob.log = [&](const std::string& s) {
    if (progress) progress("[fit] " + s);
  };
  variables_of(p0, opt.tie_smoothing, opt.input_mask, &ob.map, &ob.rep);
  ob.fixed = p0.to_vector();
  const int n = static_cast<int>(ob.rep.size());
  const bool too_few =
      static_cast<long long>(n_opt) < static_cast<long long>(kStatesPerHyperparameter) * n;
  if (too_few && progress) {
    char b[320];
    std::snprintf(b, sizeof b,
                  "[fit] warning: %d hyperparameters optimised on %d states (%.1f per "
                  "hyperparameter; %d asked): too few decorrelated states for this model - "
                  "expect hyperparameters at their bounds; give more or longer logs, or fewer "
                  "latent functions or inputs",
                  n, n_opt, static_cast<double>(n_opt) / n, kStatesPerHyperparameter);
    progress(b);
  }
  std::vector<double> lb(n), ub(n);
  for (int j = 0; j < n; ++j) {
    const int i = ob.rep[j];
    if (i < p0.off_len()) {
      lb[j] = -30;
      ub[j] = 30;
    } else if (i < p0.off_noise()) {
      lb[j] = std::log(opt.min_length);
      ub[j] = std::log(opt.max_length);
    } else {
      const size_t q = static_cast<size_t>(i - p0.off_noise());
      lb[j] = std::log(q < noise_floor.size() ? std::max(1e-4, noise_floor[q]) : 1e-4);
      ub[j] = std::log(4.0);
    }
  }
  std::normal_distribution<double> gn(0, 0.3);
  std::uniform_real_distribution<double> u(0.5, 1.5);
  std::vector<double> best_x;
  double best_f = std::numeric_limits<double>::infinity();
  const std::vector<double> x0 = p0.to_vector();
  for (int k = 0; k < std::max(1, opt.restarts); ++k) {
    ob.restart = k;
    std::vector<double> x(n);
    for (int j = 0; j < n; ++j) x[j] = ob.rep[j] < p0.off_len() ? 1.0 : x0[ob.rep[j]];
    if (k > 0) {
      for (int j = 0; j < n; ++j) {
        const int i = ob.rep[j];
        if (i >= p0.off_noise()) continue;
        if (i < p0.off_len()) {
          x[j] = u(rng) * ((i % R) > 0 && gn(rng) < 0 ? -1 : 1);
        } else {
          x[j] += gn(rng);
        }
      }
    }
    for (int j = 0; j < n; ++j) x[j] = std::clamp(x[j], lb[j], ub[j]);
    const MinimiserResult m = minimise_bounded(nlopt_f, &ob, static_cast<unsigned>(n), x.data(),
                                               lb.data(), ub.data(), {opt.max_evals, 1e-7, 0});
    const double f = m.f;
    const nlopt_result res = m.status;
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
    auto name_of = [](const std::vector<std::string>& names, int k) {
      return k < static_cast<int>(names.size()) ? names[k] : std::to_string(k);
    };
    report->pinned.clear();
    report->hyperparameters = n;
    for (int j = 0; j < n; ++j) {
      const double span = ub[j] - lb[j];
      const bool lo = best_x[j] <= lb[j] + 1e-6 * span, hi = best_x[j] >= ub[j] - 1e-6 * span;
      if (!lo && !hi) continue;
      const int i = ob.rep[j];
      PinnedHyperparameter ph;
      ph.at_upper = hi;
      ph.value = std::exp(best_x[j]);
      if (i < p0.off_len()) {
        ph.name = "S[q=" + name_of(output_names, i / R) + ", r=" + std::to_string(i % R) + "]";
        ph.value = best_x[j] * ob.s0[i];
      } else if (i < p0.off_lat()) {
        const int k = i - p0.off_len();
        ph.name = "len[q=" + (opt.tie_smoothing ? "all" : name_of(output_names, k / (R * D))) +
                  ", r=" + std::to_string((k / D) % R) + ", d=" + name_of(input_names, k % D) + "]";
      } else if (i < p0.off_noise()) {
        const int k = i - p0.off_lat();
        ph.name = "lat[r=" + std::to_string(k / D) + ", d=" + name_of(input_names, k % D) + "]";
      } else {
        ph.name = "noise[q=" + name_of(output_names, i - p0.off_noise()) + "]";
      }
      report->pinned.push_back(ph);
    }
    report->relevance = input_relevance(best);
    report->lml_per_point = -best_f;
    report->evaluations = ob.evals;
    report->optimised_on = n_opt;
    report->spacing = spacing;
    report->decorrelation = tau;
    report->rows = N;
    report->too_few = too_few;
    report->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  return post;
}

}  // namespace r2d
