#include "learn/calibration.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>

#include "core/kinematics/tip_over.hpp"
#include "core/r2d_tte.hpp"
#include "eval/r2d_eval.hpp"
#include "learn/bounded_minimiser.hpp"

namespace r2d {

namespace {

struct VarProblem {
  const std::vector<double>* e;
  const std::vector<std::array<double, 4>>* f;
  const std::vector<double>* w;
  std::array<double, 4> unit{};  // coefficient scale: each term alone explains the mean e^2
  double wsum = 0;
};

// Mean weighted Gaussian negative log likelihood (up to constants) in the
// log coefficients, with its gradient.
double var_nll(unsigned n, const double* th, double* grad, void* data) {
  const auto* P = static_cast<const VarProblem*>(data);
  double c[4];
  for (unsigned j = 0; j < n; ++j) c[j] = std::exp(th[j]) * P->unit[j];
  double L = 0, g[4] = {0, 0, 0, 0};
  for (size_t i = 0; i < P->e->size(); ++i) {
    const auto& fi = (*P->f)[i];
    double s2 = 0;
    for (int j = 0; j < 4; ++j) s2 += c[j] * fi[j];
    s2 = std::max(s2, 1e-300);
    const double e2 = (*P->e)[i] * (*P->e)[i], w = (*P->w)[i];
    L += w * (std::log(s2) + e2 / s2);
    const double d = w * (1.0 / s2 - e2 / (s2 * s2));
    for (int j = 0; j < 4; ++j) g[j] += d * c[j] * fi[j];
  }
  if (grad)
    for (unsigned j = 0; j < n; ++j) grad[j] = g[j] / P->wsum;
  return L / P->wsum;
}

double sigmoid(double t) { return 1.0 / (1.0 + std::exp(-t)); }

// A bin's share is fitted only with at least this many rows (per fold, for
// the robust share; in all for the bin to exist).
constexpr size_t kMinShareRows = 100;

}  // namespace

double conformal_multiplier(const std::vector<double>& s, const std::vector<double>& w, double c) {
  std::vector<std::pair<double, double>> v;
  double W = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    if (!(w[i] > 0) || !std::isfinite(s[i])) continue;
    v.emplace_back(s[i], w[i]);
    W += w[i];
  }
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double target = std::ceil((W + 1) * c - 1e-9);
  double acc = 0;
  for (const auto& [score, weight] : v) {
    acc += weight;
    if (acc >= target) return score;
  }
  return v.back().first;
}

std::string share_text(const R2dAngleCalibration& c, bool linear) {
  std::string s;
  for (int b = 0; b < c.bins; ++b) {
    char t[16];
    std::snprintf(t, sizeof t, "%.2f", linear ? c.shrink_linear[b] : c.shrink[b]);
    s += (b ? "·" : "") + std::string(t);
  }
  return s;
}

void choose_share_bins(const std::vector<double>& rho, const std::vector<double>& w, int bins,
                       R2dAngleCalibration* c) {
  bins = std::clamp(bins, 1, kR2dMaxShareBins);
  std::vector<std::pair<double, double>> v;
  double total = 0;
  for (size_t i = 0; i < rho.size(); ++i) {
    v.emplace_back(rho[i], w[i]);
    total += w[i];
  }
  std::sort(v.begin(), v.end());
  c->bins = 1;
  // Cut at the equal-weight quantiles; a cut inside a run of ties (rho
  // saturates at 1 far from the data) moves to the run's start, and a bin
  // left with fewer than kMinShareRows rows is merged with the next.
  size_t prev = 0, i = 0;
  double acc = 0;
  for (int b = 1; b < bins; ++b) {
    while (i < v.size() && acc + v[i].second <= total * b / bins) acc += v[i++].second;
    size_t cut = i;
    while (cut > prev && cut < v.size() && v[cut - 1].first == v[cut].first) --cut;
    if (cut - prev < kMinShareRows || v.size() - cut < kMinShareRows) continue;
    const double e = 0.5 * (v[cut - 1].first + v[cut].first);
    if (!(e > 0 && e < 1)) continue;
    c->edge[c->bins - 1] = e;
    ++c->bins;
    prev = cut;
  }
}

std::array<double, 4> fit_variance_model(const std::vector<double>& e,
                                         const std::vector<std::array<double, 4>>& f,
                                         const std::vector<double>& w) {
  VarProblem P{&e, &f, &w, {}, 0};
  double e2 = 0;
  std::array<double, 4> fmean{};
  for (size_t i = 0; i < e.size(); ++i) {
    P.wsum += w[i];
    e2 += w[i] * e[i] * e[i];
    for (int j = 0; j < 4; ++j) fmean[j] += w[i] * std::fabs(f[i][j]);
  }
  if (!(P.wsum > 0)) return {0, 0, 0, 1e-6};
  e2 /= P.wsum;
  for (int j = 0; j < 4; ++j) {
    fmean[j] /= P.wsum;
    P.unit[j] = fmean[j] > 0 ? e2 / fmean[j] : 0;
  }
  std::array<double, 4> best{0, 0, 0, e2};
  double best_f = std::numeric_limits<double>::infinity();
  // A start with every term sharing the variance, and one led by each term.
  for (int start = -1; start < 4; ++start) {
    double th[4];
    for (int j = 0; j < 4; ++j) th[j] = std::log(start < 0 ? 0.25 : (j == start ? 0.9 : 0.03));
    const double lb[4] = {-30, -30, -30, -30}, ub[4] = {5, 5, 5, 5};
    const MinimiserResult m = minimise_bounded(var_nll, &P, 4, th, lb, ub, {400, 1e-10, 0});
    if (!m.usable()) continue;
    const double fv = m.f;
    if (std::isfinite(fv) && fv < best_f) {
      best_f = fv;
      for (int j = 0; j < 4; ++j) best[j] = std::exp(th[j]) * P.unit[j];
    }
  }
  return best;
}

std::array<double, 2> fit_shrinks(const std::vector<double>& r, const std::vector<double>& a,
                                  const std::vector<double>& b, const std::vector<double>& w) {
  double aa = 0, ab = 0, bb = 0, ra = 0, rb = 0;
  for (size_t i = 0; i < r.size(); ++i) {
    aa += w[i] * a[i] * a[i];
    ab += w[i] * a[i] * b[i];
    bb += w[i] * b[i] * b[i];
    ra += w[i] * r[i] * a[i];
    rb += w[i] * r[i] * b[i];
  }
  // Sum of squares (up to a constant) at (x, y).
  auto sse = [&](double x, double y) {
    return x * x * aa + 2 * x * y * ab + y * y * bb - 2 * x * ra - 2 * y * rb;
  };
  auto clamp01 = [](double v) { return std::clamp(std::isfinite(v) ? v : 0.0, 0.0, 1.0); };
  std::array<double, 2> best{0, 0};
  double best_sse = 0;  // sse(0, 0)
  auto consider = [&](double x, double y) {
    const double s = sse(x, y);
    if (s < best_sse) {
      best_sse = s;
      best = {x, y};
    }
  };
  const double det = aa * bb - ab * ab;
  if (det > 1e-300 * (aa * bb + 1e-300)) {
    const double x = (ra * bb - rb * ab) / det, y = (rb * aa - ra * ab) / det;
    if (x >= 0 && x <= 1 && y >= 0 && y <= 1) consider(x, y);
  }
  // The box's edges: one shrink fixed at 0 or 1, the other at its best.
  for (double x : {0.0, 1.0}) consider(x, bb > 0 ? clamp01((rb - x * ab) / bb) : 0.0);
  for (double y : {0.0, 1.0}) consider(aa > 0 ? clamp01((ra - y * ab) / aa) : 0.0, y);
  return best;
}

std::vector<int> fit_angle_shares(const ShareRows& rows, int bins, int robust_folds,
                                  R2dAngleCalibration* c) {
  const size_t N = rows.r.size();
  choose_share_bins(rows.rho, rows.w, bins, c);
  std::vector<int> bin(N);
  for (size_t i = 0; i < N; ++i) bin[i] = c->bin_of(rows.rho[i]);
  for (int b = 0; b < c->bins; ++b) {
    // The shares on this bin's rows (k < 0: every fold's), and how many.
    auto shares = [&](int k) {
      std::vector<double> rk, lk, gk, wk;
      for (size_t i = 0; i < N; ++i) {
        if (bin[i] != b || (k >= 0 && rows.fold[i] != k)) continue;
        rk.push_back(rows.r[i]);
        lk.push_back(rows.lin[i]);
        gk.push_back(rows.gp[i]);
        wk.push_back(rows.w[i]);
      }
      return std::make_pair(fit_shrinks(rk, lk, gk, wk), rk.size());
    };
    std::array<double, 2> sh = shares(-1).first;
    // Keep only what held up on every fold: a part that one held-out area
    // says does harm is not applied there. A fold with too few rows in the
    // bin has no say (its least squares would be noise).
    for (int k = 0; k < robust_folds; ++k) {
      const auto f = shares(k);
      if (f.second < kMinShareRows) continue;
      sh[0] = std::min(sh[0], f.first[0]);
      sh[1] = std::min(sh[1], f.first[1]);
    }
    c->shrink_linear[b] = sh[0];
    c->shrink[b] = sh[1];
  }
  return bin;
}

std::vector<int> assign_folds(const std::vector<ExperienceRecord>& recs, const R2dDataset& ds,
                              int folds, std::vector<std::string>* fold_names,
                              const std::vector<std::string>& log_names) {
  const size_t N = ds.row_record.size();
  std::vector<int> fold(N, 0);
  std::set<int> logs;
  for (size_t k : ds.row_record) logs.insert(recs[k].log_index);
  if (fold_names) fold_names->assign(folds, "");
  auto name_of = [&](int li) {
    return li >= 0 && static_cast<size_t>(li) < log_names.size() ? log_names[li]
                                                                 : "log " + std::to_string(li);
  };
  if (static_cast<int>(logs.size()) >= folds) {
    const std::vector<int> order(logs.begin(), logs.end());
    for (size_t i = 0; i < N; ++i) {
      const int li = recs[ds.row_record[i]].log_index;
      fold[i] = static_cast<int>(std::find(order.begin(), order.end(), li) - order.begin()) % folds;
    }
    if (fold_names)
      for (size_t j = 0; j < order.size(); ++j) {
        std::string& s = (*fold_names)[j % folds];
        s += (s.empty() ? "" : ", ") + name_of(order[j]);
      }
    return fold;
  }
  // Contiguous time within each log.
  for (int li : logs) {
    int64_t t0 = std::numeric_limits<int64_t>::max(), t1 = std::numeric_limits<int64_t>::min();
    for (size_t k : ds.row_record) {
      if (recs[k].log_index != li) continue;
      t0 = std::min(t0, recs[k].utime);
      t1 = std::max(t1, recs[k].utime);
    }
    const double span = static_cast<double>(t1 - t0) + 1;
    for (size_t i = 0; i < N; ++i) {
      const ExperienceRecord& r = recs[ds.row_record[i]];
      if (r.log_index != li) continue;
      fold[i] =
          std::min(folds - 1, static_cast<int>(folds * static_cast<double>(r.utime - t0) / span));
    }
    if (fold_names) {
      for (int k = 0; k < folds; ++k) {
        char b[96];
        std::snprintf(b, sizeof b, " %.0f-%.0f s", span * 1e-6 * k / folds,
                      span * 1e-6 * (k + 1) / folds);
        std::string& s = (*fold_names)[k];
        s += (s.empty() ? "" : ", ") + name_of(li) + b;
      }
    }
  }
  return fold;
}

namespace {

// The bounds' multipliers from each held-out row's residuals (experienced
// minus the calibrated mean: res; experienced minus Kin-GP-VE: the
// dataset's outputs) and sigmas. Scores: |residual| / sigma for an angle;
// for the tip-over margin, (predicted - experienced margin) / its sigma
// (one-sided), the experienced configuration's margin on DEM-Kin's rocker
// as onboard. Per group of P(deform) and, for kWorstGround, per
// deformation label within it (label: each row's, >= 0.5 deformed).
void calibrate_bounds(R2dModel* m, const R2dDataset& ds, const std::vector<ExperienceRecord>& recs,
                      const CalibrationOptions& o, const std::vector<double>& p,
                      const std::array<std::vector<double>, kNumAngles>& res,
                      const std::array<std::vector<double>, kNumAngles>& sig,
                      const std::array<std::vector<double>, kNumAngles>& sig_kin,
                      const std::vector<double>& weight, const std::vector<double>& label) {
  const size_t N = ds.row_record.size();
  R2dBounds b = R2dBounds::normal();
  std::array<std::vector<double>, kBoundQuantities> sd, sk;  // scores: R2D-TTE, Kin-GP-VE
  for (auto& v : sd) v.assign(N, NAN);
  for (auto& v : sk) v.assign(N, NAN);
  for (size_t i = 0; i < N; ++i) {
    std::array<double, 4> kin{}, mean{}, truth{}, s{}, s_kin{};
    for (int a = 0; a < kNumAngles; ++a) {
      const double r = ds.out_mean[a] + ds.out_std[a] * ds.data.Y(static_cast<Eigen::Index>(i), a);
      const ExperienceRecord& rec = recs[ds.row_record[i]];
      kin[a] = rec.rigid.gp.mean[a];
      truth[a] = kin[a] + r;
      mean[a] = truth[a] - res[a][i];
      s[a] = sig[a][i];
      s_kin[a] = sig_kin[a][i];
      if (s[a] > 0) sd[a][i] = std::fabs(res[a][i]) / s[a];
      if (s_kin[a] > 0) sk[a][i] = std::fabs(r) / s_kin[a];
    }
    if (!o.has_rover) continue;
    const double rocker = recs[ds.row_record[i]].rigid.dem.rocker;
    const double mt = tip_over_estimate(o.rover, truth, {0, 0, 0, 0}, rocker).margin.angle;
    const TipOverEstimate md = tip_over_estimate(o.rover, mean, s, rocker);
    const TipOverEstimate mk = tip_over_estimate(o.rover, kin, s_kin, rocker);
    if (md.sd > 0) sd[kBoundMargin][i] = (md.margin.angle - mt) / md.sd;
    if (mk.sd > 0) sk[kBoundMargin][i] = (mk.margin.angle - mt) / mk.sd;
  }
  // The rows of group g (-1: any) and label y (-1: any), as weights, and
  // their total.
  auto rows_of = [&](int g, int y, std::vector<double>* w) {
    w->assign(N, 0.0);
    double n = 0;
    for (size_t i = 0; i < N; ++i) {
      if ((g >= 0 && bound_group(p[i]) != g) || (y >= 0 && (label[i] >= 0.5) != (y == 1))) continue;
      (*w)[i] = weight[i];
      n += weight[i];
    }
    return n;
  };
  std::vector<double> w;
  for (int g = 0; g < kBoundGroups; ++g) {
    b.rows[g] = static_cast<long long>(rows_of(g, -1, &w));
    b.deformed_rows[g] = static_cast<long long>(rows_of(g, 1, &w));
  }
  b.rigid_rows = static_cast<long long>(rows_of(-1, -1, &w));
  const double enough = static_cast<double>(R2dBounds::kMinBoundRows);
  // The multiplier of scores s on the rows of (g, y); NAN with too few.
  auto multiplier = [&](const std::vector<double>& s, int g, int y, double c, int q) -> double {
    if (rows_of(g, y, &w) < enough) return NAN;
    const double k = conformal_multiplier(s, w, c);
    // A margin's score may be negative (truth above the prediction):
    // the bound is then the prediction itself, never above it.
    return std::isfinite(k) ? (q == kBoundMargin ? std::max(k, 0.0) : k) : NAN;
  };
  const int marginal = static_cast<int>(BoundKind::kMarginal);
  const int worst = static_cast<int>(BoundKind::kWorstGround);
  bool ok = true;
  for (int l = 0; l < kBoundLevels; ++l) {
    const double c = kBoundConfidence[l];
    for (int q = 0; q < kBoundQuantities; ++q) {
      if (q == kBoundMargin && !o.has_rover) continue;
      const double pooled = multiplier(sd[q], -1, -1, c, q);
      // Each label's over every group, for a group with too few of it.
      const double label_k[2] = {multiplier(sd[q], -1, 0, c, q), multiplier(sd[q], -1, 1, c, q)};
      for (int g = 0; g < kBoundGroups; ++g) {
        const double own = multiplier(sd[q], g, -1, c, q);
        const double mg = std::isfinite(own) ? own : pooled;
        double wg = mg;
        for (int y = 0; y < 2; ++y) {
          const double k = multiplier(sd[q], g, y, c, q);
          const double ky = std::isfinite(k) ? k : label_k[y];
          if (std::isfinite(ky)) wg = std::max(wg, ky);
        }
        b.deform[marginal][l][g][q] = mg;
        b.deform[worst][l][g][q] = wg;
        ok &= std::isfinite(mg) && std::isfinite(wg);
      }
      const double rk = multiplier(sk[q], -1, -1, c, q);
      double rw = rk;
      for (int y = 0; y < 2; ++y) {
        const double k = multiplier(sk[q], -1, y, c, q);
        if (std::isfinite(k)) rw = std::max(rw, k);
      }
      b.rigid[marginal][l][q] = rk;
      b.rigid[worst][l][q] = rw;
      ok &= std::isfinite(rk) && std::isfinite(rw);
    }
  }
  // Monotone in the confidence (ties in a small group could invert it).
  for (int k = 0; k < kBoundKinds; ++k)
    for (int q = 0; q < kBoundQuantities; ++q) {
      for (int g = 0; g < kBoundGroups; ++g)
        b.deform[k][1][g][q] = std::max(b.deform[k][1][g][q], b.deform[k][0][g][q]);
      b.rigid[k][1][q] = std::max(b.rigid[k][1][q], b.rigid[k][0][q]);
    }
  b.calibrated = ok && b.rigid_rows >= R2dBounds::kMinBoundRows;
  b.margin_calibrated = o.has_rover;
  if (o.has_rover) b.com_xyz = o.rover.com_xyz;
  if (!b.calibrated) {
    b = R2dBounds::normal();
    return;
  }
  m->bounds = b;
}

}  // namespace

void calibrate_model(R2dModel* m, const R2dDataset& ds, const std::vector<ExperienceRecord>& recs,
                     const CalibrationOptions& o, const std::vector<std::string>& log_names,
                     CalibrationReport* report, const FitProgress& progress,
                     std::vector<R2dGpOutputs>* oof_out) {
  if (oof_out) oof_out->clear();
  const int N = static_cast<int>(ds.row_record.size());
  const int Q = kR2dOutputs, lab = Q - 1;
  std::vector<double> label(N), weight(N);
  double base = 0, wsum = 0;
  for (int i = 0; i < N; ++i) {
    label[i] = ds.out_mean[lab] + ds.out_std[lab] * ds.data.Y(i, lab);
    weight[i] = ds.data.count[i];
    base += weight[i] * label[i];
    wsum += weight[i];
  }
  base = wsum > 0 ? base / wsum : 0;
  m->fallback = R2dFallback{};
  m->fallback.enabled = o.fallback;
  m->fallback.base_rate = std::clamp(base, 0.0, 1.0);
  m->calibration = {};
  m->bounds = R2dBounds::normal();
  m->training.folds = 0;
  // The link on the two parts of the label's mean (a part that does not
  // rank the labels gets a weight near zero).
  auto platt = [&](const std::vector<double>& s_lin, const std::vector<double>& s_gp) {
    const bool both = base > 0 && base < 1;
    if (!both) {
      // One class only: a constant probability (the base rate, kept off 0 and 1).
      m->link_a = m->link_a_linear = 0;
      const double b = std::clamp(base, 1e-3, 1 - 1e-3);
      m->link_b = std::log(b / (1 - b));
      return;
    }
    const auto ab = fit_logistic2(s_lin, s_gp, label, weight);
    m->link_a_linear = ab[0];
    m->link_a = ab[1];
    m->link_b = ab[2];
  };
  std::vector<double> x(kR2dMaxInputs);
  if (!o.calibrate || o.folds < 2 || N < 4 * o.folds) {
    // In sample: the link on the full posterior's own training inputs.
    R2dTte tte(*m);
    std::vector<double> s_lin(N), s_gp(N);
    R2dGpOutputs g;
    for (int i = 0; i < N; ++i) {
      record_inputs(recs[ds.row_record[i]], m->inputs, x.data());
      tte.gp_outputs(x.data(), false, &g);
      s_lin[i] = g.label_linear;
      s_gp[i] = g.label;
    }
    platt(s_lin, s_gp);
    return;
  }
  std::vector<std::string> names;
  const std::vector<int> fold = assign_folds(recs, ds, o.folds, &names, log_names);
  // Held-out GP outputs of every row.
  std::vector<R2dGpOutputs> oof(N);
  if (report) report->folds.assign(o.folds, FoldResult{});
  for (int k = 0; k < o.folds; ++k) {
    std::vector<int> keep, out;
    for (int i = 0; i < N; ++i) (fold[i] == k ? out : keep).push_back(i);
    if (out.empty() || keep.size() < 2) continue;
    if (progress) {
      char b[200];
      std::snprintf(b, sizeof b,
                    "[calibrate] fold %d/%d (%s): posterior on %zu rows, predicting %zu", k + 1,
                    o.folds, names[k].c_str(), keep.size(), out.size());
      progress(b);
    }
    R2dModel mk = *m;
    // The linear part too is refitted without the fold.
    if (!m->linear.empty()) mk.linear = fit_linear_mean(ds.data, keep, 1.0, o.input_mask);
    mk.posterior = posterior_on_rows(residual_of(ds.data, mk.linear), keep, m->posterior.params,
                                     m->posterior.Z, o.threads);
    mk.calibration = {};
    mk.fallback.enabled = false;
    R2dTte tte(mk);
    for (int i : out) {
      record_inputs(recs[ds.row_record[i]], m->inputs, x.data());
      tte.gp_outputs(x.data(), true, &oof[i]);
    }
    if (report) {
      FoldResult& fr = report->folds[k];
      fr.rows = static_cast<long long>(out.size());
      fr.what = names[k];
      std::vector<double> sc;
      std::vector<int> lb;
      for (int a = 0; a < kNumAngles; ++a) {
        double sk = 0, sr = 0;
        for (int i : out) {
          const double r = ds.out_mean[a] + ds.out_std[a] * ds.data.Y(i, a);
          sk += r * r;
          const double c = oof[i].corr_linear[a] + oof[i].corr[a];
          sr += (r - c) * (r - c);
        }
        fr.rmse_kin[a] = std::sqrt(sk / static_cast<double>(out.size())) * 180 / M_PI;
        fr.rmse_r2d[a] = std::sqrt(sr / static_cast<double>(out.size())) * 180 / M_PI;
      }
      for (int i : out) {
        sc.push_back(oof[i].label_linear + oof[i].label);
        lb.push_back(label[i] > 0.5);
      }
      fr.auc = roc_auc(sc, lb);
    }
  }
  m->training.folds = o.folds;
  std::vector<double> s_lin(N), s_gp(N);
  for (int i = 0; i < N; ++i) {
    s_lin[i] = oof[i].label_linear;
    s_gp[i] = oof[i].label;
  }
  platt(s_lin, s_gp);
  std::vector<double> p(N);
  for (int i = 0; i < N; ++i)
    p[i] = sigmoid(m->link_a_linear * s_lin[i] + m->link_a * s_gp[i] + m->link_b);
  const R2dTte full(*m);  // its prior variances: the folds' too (same hyperparameters)
  // Per angle and row: the calibrated residual and sigma, Kin-GP-VE's sigma
  // (the bounds' scores).
  std::array<std::vector<double>, kNumAngles> res, sig, sig_kin;
  for (int a = 0; a < kNumAngles; ++a) {
    std::vector<double> r(N), lin(N), gpp(N);
    for (int i = 0; i < N; ++i) {
      r[i] = ds.out_mean[a] + ds.out_std[a] * ds.data.Y(i, a);
      lin[i] = oof[i].corr_linear[a];
      gpp[i] = oof[i].corr[a];
    }
    R2dAngleCalibration& c = m->calibration[a];
    ShareRows rows{r, lin, gpp, weight, std::vector<double>(N), fold};
    for (int i = 0; i < N; ++i) rows.rho[i] = full.confidence(oof[i], a);
    const std::vector<int> bin =
        fit_angle_shares(rows, o.share_bins, o.robust_shrink ? o.folds : 0, &c);
    std::vector<double> e(N);
    std::vector<std::array<double, 4>> f(N);
    for (int i = 0; i < N; ++i) {
      e[i] = r[i] - c.shrink_linear[bin[i]] * lin[i] - c.shrink[bin[i]] * gpp[i];
      const RigidFeatures& rf = recs[ds.row_record[i]].rigid;
      f[i] = {oof[i].corr_var[a], rigid_var(m->rigid.params.kernel[a], rf, a), p[i], 1.0};
    }
    const auto coef = fit_variance_model(e, f, weight);
    c.gp = coef[0];
    c.rigid = coef[1];
    c.deform = coef[2];
    c.floor = coef[3];
    res[a] = e;
    sig[a].resize(N);
    sig_kin[a].resize(N);
    for (int i = 0; i < N; ++i) {
      sig[a][i] = std::sqrt(std::max(
          c.gp * f[i][0] + c.rigid * f[i][1] + c.deform * f[i][2] + c.floor * f[i][3], 0.0));
      sig_kin[a][i] = std::sqrt(std::max(f[i][1], 0.0));
    }
    if (report) {
      double sw = 0, ws = 0;
      for (int i = 0; i < N; ++i) {
        sw += weight[i] * c.shrink[bin[i]];
        ws += weight[i];
      }
      report->shrink[a] = ws > 0 ? sw / ws : 0;
    }
  }
  calibrate_bounds(m, ds, recs, o, p, res, sig, sig_kin, weight, label);
  if (oof_out) *oof_out = std::move(oof);
}

}  // namespace r2d
