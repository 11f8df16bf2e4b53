#include "learn/kernel_learning.hpp"

#include <nlopt.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <unordered_map>

#include "core/experience/experience_residual.hpp"
#include "learn/bounded_minimiser.hpp"

namespace r2d {

namespace {

double chord2(double dyaw) {
  const double c = 2.0 * std::sin(0.5 * dyaw);
  return c * c;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  const size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(m), v.end());
  return v[m];
}

}  // namespace

EmpiricalCovariance empirical_covariance(const std::vector<StateSample>& s, double max_r, double dr,
                                         int n_yaw, double min_dt) {
  EmpiricalCovariance c;
  c.dr = dr;
  c.max_r = max_r;
  c.n_r = static_cast<int>(std::ceil(max_r / dr));
  c.n_yaw = n_yaw;
  const size_t nb = static_cast<size_t>(c.n_r) * n_yaw;
  c.count.assign(nb, 0);
  c.mean_r.assign(nb, 0);
  c.mean_chord2.assign(nb, 0);
  for (auto& v : c.cov) v.assign(nb, 0);
  if (s.empty()) return c;
  for (const StateSample& p : s) {
    for (int a = 0; a < kNumAngles; ++a) c.mean[a] += p.phi[a];
  }
  for (int a = 0; a < kNumAngles; ++a) c.mean[a] /= static_cast<double>(s.size());
  for (const StateSample& p : s) {
    for (int a = 0; a < kNumAngles; ++a)
      c.variance[a] += (p.phi[a] - c.mean[a]) * (p.phi[a] - c.mean[a]);
  }
  for (int a = 0; a < kNumAngles; ++a) c.variance[a] /= static_cast<double>(s.size());
  // A spatial hash of max_r cells: a pair within max_r sits in neighbouring cells.
  auto key = [max_r](int g, double x, double y) {
    const int64_t ix = static_cast<int64_t>(std::floor(x / max_r)),
                  iy = static_cast<int64_t>(std::floor(y / max_r));
    return (static_cast<uint64_t>(g) << 48) ^ (static_cast<uint64_t>(ix & 0xffffff) << 24) ^
           static_cast<uint64_t>(iy & 0xffffff);
  };
  std::unordered_map<uint64_t, std::vector<int>> cells;
  for (int i = 0; i < static_cast<int>(s.size()); ++i)
    cells[key(s[i].group, s[i].x, s[i].y)].push_back(i);
  const double bin_yaw = M_PI / n_yaw;
  for (int i = 0; i < static_cast<int>(s.size()); ++i) {
    const StateSample& p = s[i];
    for (int ox = -1; ox <= 1; ++ox) {
      for (int oy = -1; oy <= 1; ++oy) {
        const auto it = cells.find(key(p.group, p.x + ox * max_r, p.y + oy * max_r));
        if (it == cells.end()) continue;
        for (int j : it->second) {
          if (j <= i) continue;
          const StateSample& q = s[j];
          if (min_dt > 0 && std::fabs(p.t - q.t) < min_dt) continue;
          const double r = std::hypot(p.x - q.x, p.y - q.y);
          if (r >= max_r) continue;
          const double dyaw = std::fabs(std::remainder(p.yaw - q.yaw, 2.0 * M_PI));
          const int ir = std::min(c.n_r - 1, static_cast<int>(r / dr));
          const int iy = std::min(n_yaw - 1, static_cast<int>(dyaw / bin_yaw));
          const size_t b = static_cast<size_t>(ir) * n_yaw + iy;
          ++c.count[b];
          c.mean_r[b] += r;
          c.mean_chord2[b] += chord2(dyaw);
          for (int a = 0; a < kNumAngles; ++a)
            c.cov[a][b] += (p.phi[a] - c.mean[a]) * (q.phi[a] - c.mean[a]);
          ++c.pairs;
        }
      }
    }
  }
  for (size_t b = 0; b < nb; ++b) {
    if (c.count[b] == 0) continue;
    const double n = static_cast<double>(c.count[b]);
    c.mean_r[b] /= n;
    c.mean_chord2[b] /= n;
    for (int a = 0; a < kNumAngles; ++a) c.cov[a][b] /= n;
  }
  return c;
}

double kernel_misfit(const EmpiricalCovariance& c, int angle, const double* lp,
                     const KernelFitOptions& o, double* grad) {
  const double max_chord2 = chord2(o.max_fit_yaw) + 1e-12;
  const double sv = std::exp(lp[0]), l = std::exp(lp[1]), ly = std::exp(lp[2]);
  const double scale = 1.0 / std::max(1e-30, c.variance[angle] * c.variance[angle]);
  double f = 0, wsum = 0, g0 = 0, g1 = 0, g2 = 0;
  for (size_t b = 0; b < c.count.size(); ++b) {
    if (c.count[b] == 0 || c.mean_chord2[b] > max_chord2) continue;
    const double w = std::min(static_cast<double>(c.count[b]), o.bin_weight_cap);
    const double r2 = c.mean_r[b] * c.mean_r[b], q2 = c.mean_chord2[b];
    const double m = sv * std::exp(-0.5 * r2 / (l * l) - 0.5 * q2 / (ly * ly));
    const double e = c.cov[angle][b] - m;
    f += w * e * e;
    wsum += w;
    // d m / d log sv = m; d m / d log l = m r^2 / l^2; d m / d log ly = m q^2 / ly^2.
    g0 += -2 * w * e * m;
    g1 += -2 * w * e * m * r2 / (l * l);
    g2 += -2 * w * e * m * q2 / (ly * ly);
  }
  if (wsum == 0) {
    if (grad) grad[0] = grad[1] = grad[2] = 0;
    return 0;
  }
  const double k = scale / wsum;
  if (grad) {
    grad[0] = g0 * k;
    grad[1] = g1 * k;
    grad[2] = g2 * k;
  }
  return f * k;
}

namespace {

struct FitCtx {
  const EmpiricalCovariance* c;
  int angle;
  const KernelFitOptions* o;
  int evals = 0;
};

double nlopt_objective(unsigned n, const double* x, double* grad, void* data) {
  (void)n;
  auto* ctx = static_cast<FitCtx*>(data);
  ++ctx->evals;
  return kernel_misfit(*ctx->c, ctx->angle, x, *ctx->o, grad);
}

}  // namespace

StateKernel fit_state_kernel(const EmpiricalCovariance& c, int angle, const KernelFitOptions& o,
                             KernelFitReport* report) {
  const double var = std::max(c.variance[angle], 1e-12);
  const double lb[3] = {std::log(var * 1e-4), std::log(o.min_length_xy),
                        std::log(o.min_length_yaw)};
  const double ub[3] = {std::log(var * 4.0), std::log(o.max_length_xy), std::log(o.max_length_yaw)};
  FitCtx ctx{&c, angle, &o};
  std::mt19937 rng(o.seed + 7919u * static_cast<unsigned>(angle));
  std::uniform_real_distribution<double> u(0, 1);
  double best = std::numeric_limits<double>::infinity();
  double best_x[3] = {std::log(var), std::log(0.3), std::log(1.0)};
  int converged = 0;
  for (int k = 0; k < std::max(1, o.restarts); ++k) {
    double x[3];
    if (k == 0) {
      x[0] = std::log(var);
      x[1] = std::log(0.3);
      x[2] = std::log(1.0);
    } else {
      for (int i = 0; i < 3; ++i) x[i] = lb[i] + u(rng) * (ub[i] - lb[i]);
    }
    const MinimiserResult m =
        minimise_bounded(nlopt_objective, &ctx, 3, x, lb, ub, {400, 1e-12, 1e-7});
    const double f = m.f;
    const nlopt_result res = m.status;
    if (res > 0) ++converged;
    if (res > 0 && f < best) {
      best = f;
      std::copy(x, x + 3, best_x);
    }
  }
  if (!std::isfinite(best)) best = kernel_misfit(c, angle, best_x, o, nullptr);
  if (report) {
    report->objective = best;
    report->evaluations = ctx.evals;
    report->restarts_converged = converged;
  }
  StateKernel s;
  s.mean = c.mean[angle];
  s.signal_var = std::exp(best_x[0]);
  s.length_xy = std::exp(best_x[1]);
  s.length_yaw = std::exp(best_x[2]);
  return s;
}

namespace {

// The σ model's samples of several angles that share its gains, each with a
// constant of its own: x = [log c_0 .. log c_{G-1}, log map, log footprint,
// log pose]; `gains` counts the gains in use (0: the constants alone).
struct SdCtx {
  const std::vector<SdSamples>* groups;
  double floor_var;
  int gains;
};

double sd_nll(unsigned, const double* x, double*, void* data) {
  const SdCtx& c = *static_cast<const SdCtx*>(data);
  const size_t G = c.groups->size();
  const double gm = c.gains > 0 ? std::exp(x[G]) : 0, gf = c.gains > 1 ? std::exp(x[G + 1]) : 0,
               gg = c.gains > 2 ? std::exp(x[G + 2]) : 0;
  double sum = 0;
  size_t n = 0;
  for (size_t k = 0; k < G; ++k) {
    const SdSamples& q = (*c.groups)[k];
    const double s = c.floor_var + std::exp(x[k]);
    for (size_t i = 0; i < q.res.size(); ++i) {
      const double v = s + gm * q.map_var[i] + gf * q.footprint_var[i] + gg * q.field_grad2[i];
      sum += std::log(v) + q.res[i] * q.res[i] / v;
    }
    n += q.res.size();
  }
  return 0.5 * sum / static_cast<double>(std::max<size_t>(1, n));
}

double mean_square(const std::vector<double>& r, double otherwise) {
  double m = 0;
  for (double v : r) m += v * v;
  return r.empty() ? otherwise : m / static_cast<double>(r.size());
}

}  // namespace

std::vector<SdModelFit> fit_sd_model_shared(const std::vector<SdSamples>& groups,
                                            double floor_var) {
  const size_t G = groups.size();
  std::vector<SdModelFit> out(G);
  if (G == 0) return out;
  // The constants alone have their closed form (each group's mean square,
  // above the floor).
  std::vector<double> x(G + 3), lb(G + 3), ub(G + 3);
  size_t n = 0;
  for (size_t k = 0; k < G; ++k) {
    const double m2 = mean_square(groups[k].res, floor_var);
    x[k] = std::log(std::max(m2 - floor_var, 1e-12 * (floor_var + 1e-12)) + 1e-30);
    lb[k] = std::log(1e-12);
    ub[k] = std::log(4.0 * m2 + 1e-12);
    n += groups[k].res.size();
  }
  double nll_constant = 0;
  {
    SdCtx ctx{&groups, floor_var, 0};
    nll_constant = sd_nll(0, x.data(), nullptr, &ctx);
  }
  // Each group's own mean NLL at its constant, for the report.
  for (size_t k = 0; k < G; ++k) {
    const std::vector<SdSamples> one = {groups[k]};
    SdCtx ck{&one, floor_var, 0};
    out[k].nll_constant = out[k].nll = sd_nll(0, &x[k], nullptr, &ck);
    out[k].sd_var = floor_var + std::exp(x[k]);
  }
  if (n < 10) return out;
  // Gains in log space up to their ceilings (1e3; 1 m^2 for the pose's)
  // and down to 1e-8 (1e-10 m^2), which is 0 for any term a grid holds; a
  // few starts.
  lb[G] = lb[G + 1] = std::log(1e-8);
  lb[G + 2] = std::log(1e-10);
  ub[G] = ub[G + 1] = std::log(1e3);
  ub[G + 2] = 0.0;
  SdCtx ctx{&groups, floor_var, 3};
  double best = nll_constant;
  std::vector<double> best_x;
  for (const double g0 : {1e-2, 1.0, 10.0}) {
    std::vector<double> y(G + 3);
    for (size_t k = 0; k < G; ++k)
      y[k] =
          std::clamp(std::log(0.5 * mean_square(groups[k].res, floor_var) + 1e-12), lb[k], ub[k]);
    y[G] = y[G + 1] = std::log(g0);
    y[G + 2] = std::log(1e-4 * g0);
    nlopt_opt opt = nlopt_create(NLOPT_LN_BOBYQA, static_cast<unsigned>(G + 3));
    nlopt_set_lower_bounds(opt, lb.data());
    nlopt_set_upper_bounds(opt, ub.data());
    nlopt_set_min_objective(opt, sd_nll, &ctx);
    nlopt_set_xtol_rel(opt, 1e-6);
    nlopt_set_maxeval(opt, 2000 * static_cast<int>(G));
    double f = 0;
    const nlopt_result rc = nlopt_optimize(opt, y.data(), &f);
    nlopt_destroy(opt);
    // Kept only if the map explains the residuals' spread measurably (a
    // thousandth of a nat per residual); otherwise the constants.
    if (rc > 0 && f < best && f < nll_constant - 1e-3) {
      best = f;
      best_x = y;
    }
  }
  if (best_x.empty()) return out;
  for (size_t k = 0; k < G; ++k) {
    SdModelFit& o = out[k];
    o.sd_var = floor_var + std::exp(best_x[k]);
    o.map_gain = std::exp(best_x[G]);
    o.footprint_gain = std::exp(best_x[G + 1]);
    o.pose_gain = std::exp(best_x[G + 2]);
    const std::vector<SdSamples> one = {groups[k]};
    SdCtx ck{&one, floor_var, 3};
    const double xk[4] = {best_x[k], best_x[G], best_x[G + 1], best_x[G + 2]};
    o.nll = sd_nll(0, xk, nullptr, &ck);
  }
  return out;
}

SdModelFit fit_sd_model(const std::vector<double>& res, const std::vector<double>& map_var,
                        const std::vector<double>& footprint_var,
                        const std::vector<double>& field_grad2, double floor_var) {
  return fit_sd_model_shared({SdSamples{res, map_var, footprint_var, field_grad2}}, floor_var)[0];
}

KinGpVeParams learn_kin_gp_ve(const std::vector<ExperienceRecord>& recs,
                              const KinGpVeLearnOptions& o, KinGpVeLearnReport* report) {
  std::vector<StateSample> samples;
  samples.reserve(recs.size());
  for (const ExperienceRecord& r : recs)
    samples.push_back({r.x, r.y, r.yaw, r.experienced, r.log_index});
  const EmpiricalCovariance c = empirical_covariance(samples, o.max_r, o.dr, o.n_yaw);
  KinGpVeParams p;
  p.half_cells = o.half_cells;
  p.half_headings = o.half_headings;
  KinGpVeLearnReport rep;
  rep.states = static_cast<long long>(samples.size());
  rep.pairs = c.pairs;
  // Residuals of DEM-Kin about experience, where the terrain held (the
  // 0.1 rad label of the paper, on DEM-Kin): a robust spread per angle.
  std::array<std::vector<double>, kNumAngles> res, map_var, foot_var, grad2;
  for (const ExperienceRecord& r : recs) {
    if (!r.rigid.dem.valid) continue;
    const Angles d = angles_of(r.rigid.dem);
    if (deformation_observed(d, r.experienced, o.deformed_threshold)) continue;
    for (int a = 0; a < kNumAngles; ++a) {
      res[a].push_back(d[a] - r.experienced[a]);
      map_var[a].push_back(r.rigid.dem.map_var[a]);
      foot_var[a].push_back(r.rigid.dem.footprint_angle_var[a]);
      grad2[a].push_back(r.rigid.grad2[a]);
    }
  }
  rep.residuals = static_cast<long long>(res[0].size());
  // A floor of 0.1 degree, for the sample noise and the σ: no map and no
  // encoder is better than that.
  const double floor_var = std::pow(0.1 * M_PI / 180, 2);
  for (int a = 0; a < kNumAngles; ++a) {
    StateKernel k = fit_state_kernel(c, a, o.fit, &rep.fit[a]);
    const double med = median(res[a]);
    std::vector<double> dev(res[a].size());
    for (size_t i = 0; i < dev.size(); ++i) dev[i] = std::fabs(res[a][i] - med);
    const double sigma = 1.4826 * median(dev);
    k.noise_var = std::max({sigma * sigma, 1e-6 * k.signal_var, floor_var});
    p.kernel[a] = k;
  }
  // The σ: how far DEM-Kin lands from experience, as the map under the
  // wheels makes it likely - not the robust spread the GP conditions on
  // (that one discounts the tails a rough patch produces). The two bogies
  // share the map's gains: the chassis is mirror-symmetric, so what a
  // wheel's map and footprint uncertainty does to its bogie is one relation,
  // and fitted per side it followed each side's terrain in the training log
  // (train: footprint gain 2.68 left, 1.21 right); each keeps its own
  // constant (its encoder and linkage).
  if (o.sd_model) {
    auto residuals_of = [&](int a) { return SdSamples{res[a], map_var[a], foot_var[a], grad2[a]}; };
    for (int a : {0, 1}) rep.sd[a] = fit_sd_model_shared({residuals_of(a)}, floor_var)[0];
    const std::vector<SdModelFit> bogies =
        fit_sd_model_shared({residuals_of(2), residuals_of(3)}, floor_var);
    rep.sd[2] = bogies[0];
    rep.sd[3] = bogies[1];
    for (int a = 0; a < kNumAngles; ++a) {
      StateKernel& k = p.kernel[a];
      k.sd_var = rep.sd[a].sd_var;
      k.map_gain = rep.sd[a].map_gain;
      k.footprint_gain = rep.sd[a].footprint_gain;
      k.pose_gain = rep.sd[a].pose_gain;
    }
  }
  if (report) *report = rep;
  return p;
}

}  // namespace r2d
