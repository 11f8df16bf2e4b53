#include "study/study.hpp"

#include <algorithm>
#include <chrono>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <random>
#include <sstream>
#include <stdexcept>

#include "core/file_output.hpp"
#include "core/gp/conv_mogp.hpp"
#include "core/gp/pitc_evaluator.hpp"
#include "core/kinematics/tip_over.hpp"
#include "core/r2d_tte.hpp"
#include "eval/r2d_eval.hpp"
#include "learn/appearance_experience.hpp"
#include "learn/experience_replay.hpp"
#include "learn/pipeline.hpp"
#include "study/study_result.hpp"

namespace r2d {

const char* study_auc_input_name(int d) {
  return d < kR2dMaxOnboardInputs ? r2d_input_name(R2dInputSet::kExtended, d)
                                  : kAppearanceDescriptorNames[d - kR2dMaxOnboardInputs];
}

namespace {

constexpr double kDeg = 180.0 / M_PI;

std::vector<std::string> split_list(const std::string& s, char sep) {
  std::vector<std::string> out;
  size_t at = 0;
  while (at <= s.size()) {
    const size_t c = s.find(sep, at);
    out.push_back(s.substr(at, c == std::string::npos ? std::string::npos : c - at));
    if (c == std::string::npos) break;
    at = c + 1;
  }
  return out;
}

bool to_int(const std::string& v, int lo, int hi, int* out) {
  char* end = nullptr;
  const long x = std::strtol(v.c_str(), &end, 10);
  if (end == v.c_str() || *end != '\0' || x < lo || x > hi) return false;
  *out = static_cast<int>(x);
  return true;
}

bool to_double(const std::string& v, double lo, double hi, double* out) {
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (end == v.c_str() || *end != '\0' || !(x >= lo && x <= hi)) return false;
  *out = x;
  return true;
}

bool on_off(const std::string& v, bool* out) {
  if (v == "on") {
    *out = true;
  } else if (v == "off") {
    *out = false;
  } else {
    return false;
  }
  return true;
}

StudyLogInfo log_info(const std::string& path) {
  StudyLogInfo li;
  li.path = path;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path);
  Fnv1a64 h;
  std::vector<char> buf(1 << 20);
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    const std::streamsize n = in.gcount();
    if (n <= 0) break;
    h.add(buf.data(), static_cast<size_t>(n));
    li.bytes += n;
  }
  li.fnv1a64 = hex64(h.h);
  return li;
}

}  // namespace

std::string study_fit_key(const TrainSpec& s) {
  char b[320];
  std::snprintf(b, sizeof b, "%d/%d/%d/%.6g/%.6g/%.6g/%d/%d/%u/%d/%d/%d/%.6g/%d/%d", s.fit.latent,
                s.fit.inducing, s.fit.opt_points, s.fit.opt_spacing, s.fit.min_length,
                s.fit.max_length, s.fit.restarts, s.fit.max_evals, s.fit.seed,
                static_cast<int>(s.data.inputs), s.data.robust_scaling ? 1 : 0,
                static_cast<int>(s.data.label), s.data.threshold, s.fit.linear_mean ? 1 : 0,
                s.fit.exact_objective ? 1 : 0);
  // A dropped input changes the data the posterior rests on: its own fit.
  std::string key = b;
  for (const std::string& d : s.data.drop) key += "/-" + d;
  if (s.learner == Learner::kTrees) key += "/trees/" + std::to_string(s.calibration.folds);
  if (s.fit.length_prior_sd > 0) key += "/prior" + std::to_string(s.fit.length_prior_sd);
  if (s.fit.tie_smoothing) key += "/tied";
  if (s.select_inputs != InputChoice::kAll)
    key += "/select" + std::to_string(static_cast<int>(s.select_inputs));
  if (s.data.noise_floor_share != DatasetOptions{}.noise_floor_share)
    key += "/noise" + std::to_string(s.data.noise_floor_share);
  return key;
}

namespace {

// Each method's predictions on one log's records.
// bounds: each row's bounds (null: none, e.g. the trees'); Kin-GP-VE takes
// the first row's rigid multipliers. With rover, every method's tip-over
// margin (DEM-Kin's rocker) and the experienced configuration's, into
// exp_margin.
std::vector<MethodPredictions> methods_for(const std::vector<ExperienceRecord>& recs,
                                           const std::vector<std::vector<StatePrediction>>& rows,
                                           const std::vector<std::string>& names,
                                           const std::vector<const R2dBounds*>& bounds,
                                           std::vector<uint8_t>* valid,
                                           const RoverGeometry* rover = nullptr,
                                           std::vector<double>* exp_margin = nullptr) {
  std::vector<MethodPredictions> ms(2 + rows.size());
  ms[0].name = "DEM-Kin";
  ms[1].name = "Kin-GP-VE";
  ms[1].bounds = bounds.empty() ? nullptr : bounds[0];
  ms[1].rigid_bounds = true;
  for (size_t k = 0; k < rows.size(); ++k) {
    ms[2 + k].name = names[k];
    ms[2 + k].bounds = bounds[k];
  }
  valid->assign(recs.size(), 1);
  for (size_t i = 0; i < recs.size(); ++i) {
    for (const auto& p : rows)
      if (!p[i].valid) (*valid)[i] = 0;
    const StatePrediction& ref = rows[0][i];
    ms[0].mean.push_back(ref.dem);
    ms[1].mean.push_back(ref.kin);
    ms[1].sd.push_back(ref.kin_sd);
    for (size_t k = 0; k < rows.size(); ++k) {
      ms[2 + k].mean.push_back(rows[k][i].r2d);
      ms[2 + k].sd.push_back(rows[k][i].r2d_sd);
      ms[2 + k].p_deform.push_back(rows[k][i].p_deform);
    }
  }
  if (rover == nullptr || exp_margin == nullptr) return ms;
  exp_margin->assign(recs.size(), NAN);
  for (MethodPredictions& m : ms) {
    m.margin.assign(recs.size(), NAN);
    m.margin_sd.assign(recs.size(), 0);
  }
  const Angles zero{};
  for (size_t i = 0; i < recs.size(); ++i) {
    const double rocker = recs[i].rigid.dem.rocker;
    (*exp_margin)[i] = tip_over_estimate(*rover, recs[i].experienced, zero, rocker).margin.angle;
    for (MethodPredictions& m : ms) {
      const TipOverEstimate t =
          tip_over_estimate(*rover, m.mean[i], m.sd.empty() ? zero : m.sd[i], rocker);
      m.margin[i] = t.margin.angle;
      m.margin_sd[i] = t.sd;
    }
  }
  return ms;
}

double kurtosis(const std::vector<double>& v, double* max_abs) {
  const double n = static_cast<double>(std::max<size_t>(1, v.size()));
  double m = 0;
  for (double x : v) m += x;
  m /= n;
  double m2 = 0, m4 = 0;
  *max_abs = 0;
  for (double x : v) {
    const double d = x - m;
    m2 += d * d;
    m4 += d * d * d * d;
  }
  m2 /= n;
  m4 /= n;
  for (double x : v) *max_abs = std::max(*max_abs, std::fabs(x - m) / std::sqrt(m2));
  return m2 > 0 ? m4 / (m2 * m2) : 0;
}

SeriesData series_of(const std::vector<ExperienceRecord>& recs,
                     const std::vector<StatePrediction>& pred, const std::vector<uint8_t>& valid,
                     double threshold) {
  SeriesData s;
  if (recs.empty()) return s;
  const int64_t t0 = recs.front().utime;
  for (size_t i = 0; i < recs.size(); ++i) {
    if (!valid[i]) continue;
    const ExperienceRecord& r = recs[i];
    const StatePrediction& p = pred[i];
    s.t.push_back(static_cast<double>(r.utime - t0) * 1e-6);
    for (int a = 0; a < kNumAngles; ++a) {
      s.exp[a].push_back(r.experienced[a] * kDeg);
      s.truth[a].push_back(r.has_truth ? r.truth_deformed[a] * kDeg : NAN);
      s.kin[a].push_back(p.kin[a] * kDeg);
      s.r2d[a].push_back(p.r2d[a] * kDeg);
      s.lo[a].push_back((p.r2d[a] - p.r2d_sd[a]) * kDeg);
      s.hi[a].push_back((p.r2d[a] + p.r2d_sd[a]) * kDeg);
    }
    s.p.push_back(p.p_deform);
    s.label.push_back(r.has_truth ? truth_label(r, threshold) : paper_label(r, threshold));
  }
  return s;
}

// PITC against the exact GP: the same hyperparameters and a random subset
// of the reference row's training states; both posteriors built on that
// subset and scored on the first held-out log.
ExactVsSparse exact_vs_sparse(const StudyRowResult& ref, const std::vector<ExperienceRecord>& train,
                              const std::vector<ExperienceRecord>& eval,
                              const std::string& eval_name, int subset, unsigned seed, int threads,
                              const Progress& progress) {
  ExactVsSparse out;
  const auto t0 = std::chrono::steady_clock::now();
  DatasetOptions dop;
  dop.inputs = ref.model.inputs;
  R2dDataset ds = build_dataset(train, dop);
  const int N = static_cast<int>(ds.data.X.rows());
  const int n = std::min(N, subset);
  if (n < 20) return out;
  std::vector<int> rows(N);
  for (int i = 0; i < N; ++i) rows[i] = i;
  std::mt19937 rng(seed);
  std::shuffle(rows.begin(), rows.end(), rng);
  rows.resize(n);
  gp::MoData sub;
  sub.X.resize(n, ds.data.X.cols());
  sub.Y.resize(n, ds.data.Y.cols());
  sub.count.resize(n);
  // The model's own scaling, so that both GPs see what the reference saw.
  for (int i = 0; i < n; ++i) {
    const ExperienceRecord& r = train[ds.row_record[rows[i]]];
    double x[kR2dMaxInputs];
    record_inputs(r, ref.model.inputs, x);
    for (int d = 0; d < ref.model.input_count(); ++d)
      sub.X(i, d) = ref.model.scaling[d].to_gp(x[d]);
    for (int a = 0; a < kNumAngles; ++a)
      sub.Y(i, a) =
          (r.experienced[a] - r.rigid.gp.mean[a] - ref.model.out_mean[a]) / ref.model.out_std[a];
    const int q = kR2dOutputs - 1;
    const LabelSource src =
        ref.model.training.label == "simulator" ? LabelSource::kTruth : LabelSource::kPaper;
    const double lab = deformation_label(r, src, ref.model.deform_threshold) ? 1.0 : 0.0;
    sub.Y(i, q) = (lab - ref.model.out_mean[q]) / ref.model.out_std[q];
    sub.count[i] = ds.data.count[rows[i]];
  }
  if (progress) {
    char b[160];
    std::snprintf(b, sizeof b, "[diagnosis] exact GP on %d states (%d x %d dense) against PITC", n,
                  n * kR2dOutputs, n * kR2dOutputs);
    progress(b);
  }
  const gp::ConvParams& p = ref.model.posterior.params;
  gp::PitcOptions po;
  po.threads = threads;
  out.pitc_lml = gp::mogp_pitc_lml(p, sub, ref.model.posterior.Z, nullptr, po) /
                 (static_cast<double>(n) * kR2dOutputs);
  const gp::MogpExactPosterior exact(p, sub);
  out.exact_lml = exact.lml() / (static_cast<double>(n) * kR2dOutputs);
  std::vector<int> all(n);
  for (int i = 0; i < n; ++i) all[i] = i;
  R2dModel mp = ref.model;
  mp.posterior = posterior_on_rows(sub, all, p, ref.model.posterior.Z, threads);
  gp::PitcEvaluator ev(mp.posterior);
  out.eval_log = eval_name;
  std::array<double, kNumAngles> sk{}, sp{}, se{};
  long long cnt = 0;
  double mean[kR2dOutputs], var[kR2dOutputs], me[kR2dOutputs];
  for (const ExperienceRecord& r : eval) {
    double x[kR2dMaxInputs], u[kR2dMaxInputs];
    if (!r.rigid.dem.valid || !record_inputs(r, ref.model.inputs, x)) continue;
    for (int d = 0; d < ref.model.input_count(); ++d) u[d] = ref.model.scaling[d].to_gp(x[d]);
    ev.predict(u, mean, var);
    exact.mean(u, me);
    for (int a = 0; a < kNumAngles; ++a) {
      const double y = r.experienced[a] - r.rigid.gp.mean[a];
      const double cp = ref.model.out_mean[a] + ref.model.out_std[a] * mean[a];
      const double ce = ref.model.out_mean[a] + ref.model.out_std[a] * me[a];
      sk[a] += y * y;
      sp[a] += (y - cp) * (y - cp);
      se[a] += (y - ce) * (y - ce);
    }
    ++cnt;
  }
  for (int a = 0; a < kNumAngles; ++a) {
    const double c = static_cast<double>(std::max(1LL, cnt));
    out.rmse_kin[a] = std::sqrt(sk[a] / c) * kDeg;
    out.rmse_pitc[a] = std::sqrt(sp[a] / c) * kDeg;
    out.rmse_exact[a] = std::sqrt(se[a] / c) * kDeg;
  }
  out.states = n;
  out.done = true;
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

// How much of the planted bogie signal a row's correction took, on the
// held-out states where it is planted: RMS(correction - planted) /
// RMS(planted), paired on the same blocks.
PlantScore plant_score(const std::string& log, const std::string& row,
                       const std::vector<ExperienceRecord>& recs,
                       const std::vector<StatePrediction>& pred, const ScoreOptions& so) {
  PlantScore ps;
  ps.log = log;
  ps.row = row;
  std::vector<double> miss, planted;
  std::vector<int64_t> t;
  std::vector<int> li;
  constexpr int a = 2;  // the left bogie
  for (size_t i = 0; i < recs.size(); ++i) {
    if (!pred[i].valid || recs[i].planted[a] == 0) continue;
    const double g = recs[i].planted[a];
    miss.push_back(pred[i].r2d[a] - pred[i].kin[a] - g);
    planted.push_back(g);
    t.push_back(recs[i].utime);
    li.push_back(recs[i].log_index);
  }
  ps.n = static_cast<long long>(miss.size());
  if (miss.empty()) return ps;
  const auto blocks = time_blocks(t, li, so.block_seconds);
  ps.planted_rms = bootstrap_rms(planted, blocks, so.boot).value * kDeg;
  ps.left = bootstrap_rms_ratio(miss, planted, blocks, so.boot);
  return ps;
}

InputAuc input_auc(const std::string& name, const std::vector<ExperienceRecord>& recs,
                   double threshold) {
  // The extended set: the paper's inputs, then the terrain descriptors,
  // then the appearance descriptors (where a state has them; each column is
  // scored on its own states).
  constexpr int D = kStudyAucInputs;
  InputAuc ia;
  ia.log = name;
  std::array<std::vector<double>, D> v, av;
  std::array<std::vector<int>, D> lab;
  for (const ExperienceRecord& r : recs) {
    double x[kR2dMaxInputs];
    if (!r.has_truth || !r.rigid.dem.valid || !r2d_features(r.rigid, x)) continue;
    const int l = truth_label(r, threshold) ? 1 : 0;
    const int have =
        record_inputs(r, R2dInputSet::kExtended, x) ? kR2dMaxOnboardInputs : kR2dPaperInputs;
    const auto add = [&](int d, double value) {
      v[d].push_back(value);
      av[d].push_back(std::fabs(value));
      lab[d].push_back(l);
    };
    for (int d = 0; d < have; ++d) add(d, x[d]);
    if (r.rigid.appearance_valid)
      for (int k = 0; k < kAppearanceDescriptors; ++k)
        add(kR2dMaxOnboardInputs + k, r.rigid.appearance[static_cast<size_t>(k)]);
    ia.positives += l;
    ++ia.states;
  }
  ia.negatives = ia.states - ia.positives;
  for (int d = 0; d < D; ++d) {
    ia.signed_auc[d] = lab[d].empty() ? NAN : roc_auc(v[d], lab[d]);
    ia.abs_auc[d] = lab[d].empty() ? NAN : roc_auc(av[d], lab[d]);
  }
  return ia;
}

KinVsDem kin_vs_dem(const std::string& name, const std::vector<ExperienceRecord>& recs,
                    double threshold) {
  KinVsDem k;
  k.log = name;
  std::array<double, kNumAngles> d2{}, dt{}, kt{};
  for (const ExperienceRecord& r : recs) {
    if (!r.has_truth || !r.rigid.dem.valid || r.rigid.gp.samples == 0 || truth_label(r, threshold))
      continue;
    const Angles dem = angles_of(r.rigid.dem);
    for (int a = 0; a < kNumAngles; ++a) {
      d2[a] += (r.rigid.gp.mean[a] - dem[a]) * (r.rigid.gp.mean[a] - dem[a]);
      dt[a] += (dem[a] - r.truth_rigid[a]) * (dem[a] - r.truth_rigid[a]);
      kt[a] += (r.rigid.gp.mean[a] - r.truth_rigid[a]) * (r.rigid.gp.mean[a] - r.truth_rigid[a]);
    }
    ++k.n;
  }
  const double n = static_cast<double>(std::max(1LL, k.n));
  for (int a = 0; a < kNumAngles; ++a) {
    k.rms_diff[a] = std::sqrt(d2[a] / n) * kDeg;
    k.dem_vs_truth_rigid[a] = std::sqrt(dt[a] / n) * kDeg;
    k.kin_vs_truth_rigid[a] = std::sqrt(kt[a] / n) * kDeg;
  }
  return k;
}

// Per material under the wheels (and all ground first): rigid ground only,
// states where DEM-Kin found ground at both poses (and on the true terrain,
// when the log has it).
std::vector<RigidErrorSplit> rigid_error_split(const std::string& name,
                                               const std::vector<ExperienceRecord>& recs,
                                               double threshold) {
  const int materials = split_count(2);
  std::vector<RigidErrorSplit> out(static_cast<size_t>(materials) + 1);
  std::vector<std::array<double, 4 * kNumAngles>> sq(out.size());
  bool has_model = false;
  for (const ExperienceRecord& r : recs) has_model |= r.dem_true_terrain_valid;
  for (size_t m = 0; m < out.size(); ++m) {
    out[m].log = name;
    out[m].material = static_cast<int>(m) - 1;
    out[m].has_model = has_model;
  }
  for (const ExperienceRecord& r : recs) {
    if (!r.has_truth || !r.rigid.dem.valid || !r.dem_true_pose_valid || truth_label(r, threshold))
      continue;
    if (has_model && !r.dem_true_terrain_valid) continue;
    const int mat = split_of(r, true, threshold).material;
    const Angles dem = angles_of(r.rigid.dem);
    const Angles& ref = has_model ? r.dem_true_terrain : r.truth_rigid;
    const size_t bins[2] = {0, static_cast<size_t>(mat + 1)};  // all ground, its material
    for (int b = 0; b < (mat >= 0 && bins[1] < out.size() ? 2 : 1); ++b) {
      const size_t m = bins[b];
      for (int a = 0; a < kNumAngles; ++a) {
        const double e[4] = {dem[a] - r.truth_rigid[a], r.dem_true_terrain[a] - r.truth_rigid[a],
                             r.dem_true_pose[a] - ref[a], dem[a] - r.dem_true_pose[a]};
        for (int k = 0; k < 4; ++k) sq[m][k * kNumAngles + a] += e[k] * e[k];
      }
      ++out[m].n;
    }
  }
  for (size_t m = 0; m < out.size(); ++m) {
    const double n = static_cast<double>(std::max(1LL, out[m].n));
    for (int a = 0; a < kNumAngles; ++a) {
      out[m].total[a] = std::sqrt(sq[m][a] / n) * kDeg;
      out[m].model[a] = has_model ? std::sqrt(sq[m][kNumAngles + a] / n) * kDeg : NAN;
      out[m].map[a] = std::sqrt(sq[m][2 * kNumAngles + a] / n) * kDeg;
      out[m].pose[a] = std::sqrt(sq[m][3 * kNumAngles + a] / n) * kDeg;
    }
  }
  return out;
}

}  // namespace

bool parse_study_row(const std::string& text, const TrainSpec& base, StudyRow* row,
                     std::string* error) {
  const size_t colon = text.find(':');
  row->name = text.substr(0, colon);
  row->spec = colon == std::string::npos ? "" : text.substr(colon + 1);
  row->train = base;
  if (row->name.empty() || row->name.find_first_of(" ,|/") != std::string::npos) {
    *error = "row '" + text + "': a row needs a name without spaces, commas, | or /";
    return false;
  }
  if (row->spec.empty()) return true;
  TrainSpec& t = row->train;
  for (const std::string& kv : split_list(row->spec, ',')) {
    const size_t eq = kv.find('=');
    const std::string k = kv.substr(0, eq), v = eq == std::string::npos ? "" : kv.substr(eq + 1);
    bool ok = true;
    if (k == "latent") {
      ok = to_int(v, 1, 8, &t.fit.latent);
    } else if (k == "inducing") {
      ok = to_int(v, 4, 1024, &t.fit.inducing);
    } else if (k == "opt-points") {
      ok = to_int(v, 10, 1000000, &t.fit.opt_points);
    } else if (k == "opt-spacing") {
      ok = v == "auto" ? (t.fit.opt_spacing = kAutoSpacing, true)
                       : to_double(v, 0, 3600, &t.fit.opt_spacing);
    } else if (k == "min-length") {
      ok = to_double(v, 1e-3, 10, &t.fit.min_length);
    } else if (k == "tie") {
      ok = v == "outputs" || v == "none";
      t.fit.tie_smoothing = v == "outputs";
    } else if (k == "seed") {
      int seed = 0;
      ok = to_int(v, 0, 1000000, &seed);
      t.fit.seed = static_cast<unsigned>(seed);
    } else if (k == "restarts") {
      ok = to_int(v, 1, 100, &t.fit.restarts);
    } else if (k == "max-evals") {
      ok = to_int(v, 1, 100000, &t.fit.max_evals);
    } else if (k == "folds") {
      ok = to_int(v, 2, 20, &t.calibration.folds);
    } else if (k == "inputs") {
      ok = parse_r2d_input_set(v, &t.data.inputs);
    } else if (k == "scaling") {
      ok = v == "robust" || v == "std";
      t.data.robust_scaling = v == "robust";
    } else if (k == "calibration") {
      ok = on_off(v, &t.calibration.calibrate);
    } else if (k == "fallback") {
      ok = on_off(v, &t.calibration.fallback);
    } else if (k == "share-bins") {
      ok = to_int(v, 1, kR2dMaxShareBins, &t.calibration.share_bins);
    } else if (k == "shrink") {
      ok = v == "robust" || v == "pooled";
      t.calibration.robust_shrink = v == "robust";
    } else if (k == "linear") {
      ok = on_off(v, &t.fit.linear_mean);
    } else if (k == "objective") {
      ok = v == "pitc" || v == "exact";
      t.fit.exact_objective = v == "exact";
    } else if (k == "drop") {
      // Names joined by '+', each an input of the row's set (checked when
      // the set is known, below).
      t.data.drop.clear();
      size_t at = 0;
      while (at <= v.size()) {
        const size_t plus = std::min(v.find('+', at), v.size());
        t.data.drop.push_back(v.substr(at, plus - at));
        at = plus + 1;
      }
      ok = !v.empty();
    } else if (k == "select") {
      ok = v == "off" || v == "greedy" || v == "union";
      t.select_inputs = v == "greedy"  ? InputChoice::kGreedy
                        : v == "union" ? InputChoice::kUnion
                                       : InputChoice::kAll;
    } else if (k == "length-prior") {
      ok = to_double(v, 0, 10, &t.fit.length_prior_sd);
    } else if (k == "noise-floor") {
      ok = to_double(v, 1e-4, 0.9, &t.data.noise_floor_share);
    } else if (k == "learner") {
      ok = v == "gp" || v == "trees";
      t.learner = v == "trees" ? Learner::kTrees : Learner::kGp;
    } else if (k == "label") {
      ok = v == "paper" || v == "truth";
      t.data.label = v == "truth" ? LabelSource::kTruth : LabelSource::kPaper;
    } else {
      *error = "row '" + text + "': unknown key '" + k + "'";
      return false;
    }
    if (!ok) {
      *error = "row '" + text + "': bad value for " + k + ": '" + v + "'";
      return false;
    }
  }
  for (const std::string& name : t.data.drop) {
    bool known = false;
    for (int d = 0; d < r2d_input_count(t.data.inputs); ++d)
      known |= name == r2d_input_name(t.data.inputs, d);
    if (!known) {
      *error = "row '" + text + "': drop: '" + name + "' is not an input of that row's set";
      return false;
    }
  }
  return true;
}

bool parse_sensitivity(const std::string& text, SensitivitySet* s, std::string* error) {
  const auto parts = split_list(text, ':');
  if (parts.size() != 3 || parts[0].empty() || parts[1].empty() || parts[2].empty()) {
    *error = "--sensitivity '" + text + "': expected LABEL:TRAIN[,TRAIN...]:EVAL[,EVAL...]";
    return false;
  }
  s->label = parts[0];
  s->train = split_list(parts[1], ',');
  s->eval = split_list(parts[2], ',');
  return true;
}

namespace {

using Say = std::function<void(const std::string&)>;

ScoreOptions score_options(const StudyOptions& o) {
  ScoreOptions so;
  so.block_seconds = o.block_seconds;
  so.boot.replicates = o.replicates;
  so.boot.seed = o.seed;
  so.auc_replicates = std::max(50, o.replicates / 5);
  return so;
}

// Each log's state count and whether it has the simulator's truth.
void count_states(const TrainingData& d, StudyResult* res) {
  for (size_t i = 0; i < res->train.size(); ++i) {
    res->train[i].states = std::count_if(d.train.begin(), d.train.end(), [&](const auto& r) {
      return r.log_index == static_cast<int>(i);
    });
    res->train[i].has_truth = std::all_of(d.train.begin(), d.train.end(), [&](const auto& r) {
      return r.log_index != static_cast<int>(i) || r.has_truth;
    });
    res->train[i].colored = std::count_if(d.train.begin(), d.train.end(), [&](const auto& r) {
      return r.log_index == static_cast<int>(i) && r.rigid.appearance_valid;
    });
  }
  for (size_t i = 0; i < d.eval.size(); ++i) {
    res->eval[i].states = static_cast<long long>(d.eval[i].size());
    res->eval[i].has_truth =
        !d.eval[i].empty() &&
        std::all_of(d.eval[i].begin(), d.eval[i].end(), [](const auto& r) { return r.has_truth; });
    res->eval[i].colored = std::count_if(d.eval[i].begin(), d.eval[i].end(),
                                         [](const auto& r) { return r.rigid.appearance_valid; });
  }
}

// The planted signal (if asked) on every training and held-out state.
void plant_signal(const StudyOptions& o, TrainingData* d, StudyResult* res, const Say& say) {
  if (o.plant.kind == PlantKind::kNone) return;
  res->planted = planted_function(d->train, o.plant);
  plant(res->planted, &d->train, 0);
  for (size_t i = 0; i < d->eval.size(); ++i)
    plant(res->planted, &d->eval[i], static_cast<unsigned>(1 + i));
  char b[240];
  std::snprintf(b, sizeof b,
                "[plant] %s: added to the experienced angles of every training and held-out "
                "state (%lld training states planted)",
                plant_name(o.plant).c_str(), res->planted.planted_states);
  say(b);
}

// The rows: the reference, the extended inputs, the oracle (when every log
// has the truth), the reference learner, the appearance inputs and the
// reference learner on them (when every log has colour), the ablations.
std::vector<StudyRow> study_rows(const StudyOptions& o, bool train_truth, bool eval_truth,
                                 bool colour) {
  std::vector<StudyRow> rows;
  rows.push_back(StudyRow{"paper", "", o.base});
  const auto add = [&](const char* name, const char* spec, R2dInputSet inputs, Learner learner) {
    StudyRow r{name, spec, o.base};
    r.train.data.inputs = inputs;
    r.train.learner = learner;
    rows.push_back(r);
  };
  add("extended", "inputs=extended", R2dInputSet::kExtended, Learner::kGp);
  if (o.oracle && train_truth && eval_truth)
    add("oracle", "inputs=oracle", R2dInputSet::kOracle, Learner::kGp);
  if (o.trees) add("trees", "learner=trees", o.base.data.inputs, Learner::kTrees);
  if (colour) {
    add("appearance", "inputs=appearance", R2dInputSet::kAppearance, Learner::kGp);
    if (o.trees)
      add("trees-appearance", "learner=trees,inputs=appearance", R2dInputSet::kAppearance,
          Learner::kTrees);
  }
  for (const StudyRow& r : o.rows) {
    if (!train_truth &&
        (r.train.data.inputs == R2dInputSet::kOracle || r.train.data.label == LabelSource::kTruth))
      throw std::runtime_error("study: row '" + r.name +
                               "' needs the simulator's truth, which a training log lacks");
    if (!eval_truth && r.train.data.inputs == R2dInputSet::kOracle)
      throw std::runtime_error("study: row '" + r.name +
                               "' needs the simulator's truth, which a held-out log lacks");
    if (!colour && r.train.data.inputs == R2dInputSet::kAppearance)
      throw std::runtime_error("study: row '" + r.name +
                               "' needs colour, which a training or held-out log lacks "
                               "(r2d-sim --color on)");
    rows.push_back(r);
  }
  return rows;
}

// Every row through the training pipeline's last stage; rows whose GP is
// the same (they differ only in calibration) re-calibrate the first fit.
std::vector<StudyRowResult> fit_rows(const TrainingData& d, const std::vector<StudyRow>& rows,
                                     const StudyOptions& o, const Progress& progress) {
  std::vector<StudyRowResult> out;
  std::map<std::string, size_t> fitted;  // fit key -> row index
  for (size_t k = 0; k < rows.size(); ++k) {
    const auto tr0 = std::chrono::steady_clock::now();
    StudyRowResult rr;
    rr.row = rows[k];
    TrainSpec spec = rows[k].train;
    spec.fit.threads = o.threads;
    spec.calibration.threads = o.threads;
    const std::string key = study_fit_key(spec);
    if (progress)
      progress("[row " + rr.row.name + "] " + (rr.row.spec.empty() ? "defaults" : rr.row.spec));
    const auto it = fitted.find(key);
    if (it != fitted.end() && spec.learner == Learner::kGp) {
      const StudyRowResult& base = out[it->second];
      rr.model = base.model;
      rr.fit = base.fit;
      rr.states = base.states;
      rr.unique = base.unique;
      rr.deformed = base.deformed;
      rr.noise_floor = base.noise_floor;
      rr.shared_fit = true;
      rr.selection = base.selection;
      rr.input_mask = base.input_mask;
      spec.calibration.input_mask = base.input_mask;
      spec.data.drop = base.dropped;
      const R2dDataset ds = build_dataset(d.train, spec.data);
      calibrate_model(&rr.model, ds, d.train, spec.calibration, d.train_logs, &rr.calibration,
                      progress);
    } else {
      RowModel t = train_row(d, spec, progress);
      rr.model = std::move(t.gp.model);
      rr.fit = t.gp.fit;
      rr.calibration = t.gp.calibration;
      rr.selection = t.gp.selection;
      rr.input_mask = t.gp.input_mask;
      rr.dropped = t.gp.dropped;
      rr.states = t.gp.ds.states;
      rr.unique = t.gp.ds.unique;
      rr.deformed = t.gp.ds.deformed;
      rr.noise_floor = t.gp.ds.noise_floor;
      rr.trees = t.trees;
      rr.tree_report = t.tree_report;
      fitted.emplace(key, k);
    }
    rr.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - tr0).count();
    out.push_back(std::move(rr));
  }
  return out;
}

// The rover's own experience on top of the extended row, at each
// horizon: derived rows, no fit of their own.
void add_experience_rows(const StudyOptions& o, std::vector<StudyRowResult>* rows) {
  size_t ext_row = rows->size();
  for (size_t k = 0; k < rows->size(); ++k)
    if ((*rows)[k].row.name == "extended") ext_row = k;
  if (ext_row == rows->size() || !(*rows)[ext_row].model.has_experience) return;
  for (double h : o.experience_horizons) {
    StudyRowResult rr = (*rows)[ext_row];
    char name[64], spec[200];
    const auto& sh = rr.model.experience.share;
    std::snprintf(name, sizeof name, "extended+experience@%.1fm", h);
    std::snprintf(spec, sizeof spec,
                  "extended, conditioned on states driven %.1f m before; experience share "
                  "kept %.2f / %.2f / %.2f / %.2f, label %.2f",
                  h, sh[0], sh[1], sh[2], sh[3], sh[4]);
    rr.row.name = name;
    rr.row.spec = spec;
    rr.shared_fit = true;
    rr.seconds = 0;
    rr.experience_horizon = h;
    rr.experience_base = ext_row;
    rows->push_back(std::move(rr));
  }
}

// The rover's experience in appearance space on the reference row: derived
// rows, no fit of their own.
void add_appearance_rows(const StudyOptions& o, std::vector<StudyRowResult>* rows) {
  if (rows->empty() || !(*rows)[0].model.has_appearance_experience) return;
  for (double h : o.appearance_horizons) {
    StudyRowResult rr = (*rows)[0];
    char name[96], spec[240];
    const AppearanceKernel& k = rr.model.appearance_experience;
    std::snprintf(name, sizeof name, "%s+appearance-experience@%.1fm", rr.row.name.c_str(), h);
    std::snprintf(spec, sizeof spec,
                  "%s, conditioned on the appearance experience of states driven %.1f m before "
                  "(empty at the log's start); length %.2f, share kept %.2f / %.2f / %.2f / %.2f, "
                  "label %.2f",
                  rr.row.name.c_str(), h, k.length, k.share[0], k.share[1], k.share[2], k.share[3],
                  k.share[4]);
    rr.row.name = name;
    rr.row.spec = spec;
    rr.shared_fit = true;
    rr.seconds = 0;
    rr.appearance_horizon = h;
    rr.experience_base = 0;
    rows->push_back(std::move(rr));
  }
}

AppearanceReplayOptions appearance_replay(const StudyOptions& o, const ScoreOptions& so,
                                          double horizon) {
  AppearanceReplayOptions a;
  a.horizon = horizon;
  a.threshold = so.threshold;
  a.spacing = o.experience.spacing;
  return a;
}

// The reference row's appearance experience on one held-out log by the
// metres driven there (study_result.hpp).
AppearanceCurve appearance_curve(const std::string& log, const std::vector<ExperienceRecord>& recs,
                                 const std::vector<StatePrediction>& base,
                                 const StudyRowResult& ref, const StudyOptions& o,
                                 const ScoreOptions& so) {
  AppearanceCurve c;
  c.log = log;
  const std::vector<double> d = path_distance(recs);
  c.path_metres = d.empty() ? 0 : d.back();
  const double horizon = o.appearance_horizons.empty() ? 1.0 : o.appearance_horizons[0];
  ExperienceReplayStats st;
  const std::vector<StatePrediction> on =
      replay_with_appearance(recs, base, ref.model.appearance_experience, o.base.appearance,
                             appearance_replay(o, so, horizon), &st);
  c.taken_in = st.taken_in;
  std::vector<int64_t> ut;
  std::vector<int> li;
  for (const ExperienceRecord& r : recs) {
    ut.push_back(r.utime);
    li.push_back(r.log_index);
  }
  const std::vector<long long> blocks = time_blocks(ut, li, so.block_seconds);
  for (size_t k = 0; k < o.appearance_metres.size(); ++k) {
    DrivenPoint pt;
    pt.metres = o.appearance_metres[k];
    pt.until = k + 1 < o.appearance_metres.size() ? o.appearance_metres[k + 1]
                                                  : std::numeric_limits<double>::infinity();
    std::vector<long long> used;
    for (int g = 0; g < 2; ++g) {
      for (int a = 0; a < kNumAngles; ++a) {
        std::vector<double> em, eb, ek;
        std::vector<long long> bl;
        long long in1 = 0;
        for (size_t i = 0; i < recs.size(); ++i) {
          if (!base[i].valid || !recs[i].has_truth || d[i] < pt.metres || d[i] >= pt.until)
            continue;
          if (split_of(recs[i], true, so.threshold).ground != g) continue;
          const double e = on[i].r2d[a] - recs[i].experienced[a];
          em.push_back(e * kDeg);
          eb.push_back((base[i].r2d[a] - recs[i].experienced[a]) * kDeg);
          ek.push_back((base[i].kin[a] - recs[i].experienced[a]) * kDeg);
          bl.push_back(blocks[i]);
          in1 += std::fabs(e) <= on[i].r2d_sd[a];
        }
        if (a == 0) {
          pt.n[static_cast<size_t>(g)] = static_cast<long long>(em.size());
          used.insert(used.end(), bl.begin(), bl.end());
        }
        const Interval none{NAN, NAN, NAN};
        pt.vs_kin[g][a] = em.empty() ? none : bootstrap_rms_ratio(em, ek, bl, so.boot);
        pt.base_vs_kin[g][a] = em.empty() ? none : bootstrap_rms_ratio(eb, ek, bl, so.boot);
        pt.cover1[g][a] =
            em.empty() ? NAN : static_cast<double>(in1) / static_cast<double>(em.size());
      }
    }
    pt.blocks = count_blocks(used);
    c.points.push_back(pt);
  }
  return c;
}

// Every row's predictions on each held-out log, scored.
void score_held_out(const Config& cfg, const TrainingData& d, const StudyOptions& o,
                    const ScoreOptions& so, StudyResult* res, const Say& say) {
  const double side = cfg.map.size_cells * cfg.map.resolution;
  std::vector<std::string> names;
  for (const StudyRowResult& rr : res->rows) names.push_back(rr.row.name);
  for (size_t li = 0; li < d.eval.size(); ++li) {
    const std::vector<ExperienceRecord>& recs = d.eval[li];
    std::vector<std::vector<StatePrediction>> preds;
    for (const StudyRowResult& rr : res->rows) {
      if (rr.appearance_horizon >= 0) {
        ExperienceReplayStats es;
        preds.push_back(replay_with_appearance(
            recs, preds[rr.experience_base], rr.model.appearance_experience, o.base.appearance,
            appearance_replay(o, so, rr.appearance_horizon), &es));
        char b[200];
        std::snprintf(b, sizeof b,
                      "[appearance experience] %s @%.1f m: %lld states taken in, %lld of %lld "
                      "conditioned",
                      o.eval_logs[li].c_str(), rr.appearance_horizon, es.taken_in, es.conditioned,
                      es.predicted);
        say(b);
        continue;
      }
      if (rr.experience_horizon < 0) {
        preds.push_back(predict_row(rr.model, rr.trees.get(), recs, d.kernel.params));
        continue;
      }
      ExperienceReplayStats es;
      preds.push_back(replay_with_experience(recs, preds[rr.experience_base], rr.model.experience,
                                             o.experience, side, rr.experience_horizon,
                                             so.threshold, &es));
      char b[200];
      std::snprintf(b, sizeof b,
                    "[experience] %s @%.1f m: %lld states taken in, %lld of %lld conditioned",
                    o.eval_logs[li].c_str(), rr.experience_horizon, es.taken_in, es.conditioned,
                    es.predicted);
      say(b);
    }
    if (o.plant.kind == PlantKind::kBogie)
      for (size_t k = 0; k < res->rows.size(); ++k)
        res->plant_scores.push_back(
            plant_score(o.eval_logs[li], res->rows[k].row.name, recs, preds[k], so));
    if (!res->rows.empty() && res->rows[0].model.has_appearance_experience &&
        !o.appearance_metres.empty())
      res->appearance_curves.push_back(
          appearance_curve(o.eval_logs[li], recs, preds[0], res->rows[0], o, so));
    std::vector<uint8_t> valid;
    std::vector<const R2dBounds*> bounds;
    for (const StudyRowResult& rr : res->rows)
      bounds.push_back(rr.trees ? nullptr : &rr.model.bounds);
    std::vector<double> exp_margin;
    const auto methods = methods_for(recs, preds, names, bounds, &valid, &cfg.rover, &exp_margin);
    res->scores.push_back(score_log(o.eval_logs[li], recs, valid, methods, so, exp_margin));
    res->series.push_back(series_of(recs, preds[0], valid, so.threshold));
    say("[score] " + o.eval_logs[li] + ": " + std::to_string(res->scores.back().scored) + " of " +
        std::to_string(recs.size()) + " states scored, " +
        std::to_string(res->scores.back().blocks) + " blocks");
  }
}

void diagnose(const TrainingData& d, const StudyOptions& o, const ScoreOptions& so,
              bool train_truth, StudyResult* res, const Progress& progress) {
  if (train_truth)
    res->input_auc.push_back(
        input_auc("train: " + o.train_logs[0] + (o.train_logs.size() > 1 ? " ..." : ""), d.train,
                  so.threshold));
  for (size_t li = 0; li < d.eval.size(); ++li) {
    if (!res->eval[li].has_truth) continue;
    res->input_auc.push_back(input_auc(o.eval_logs[li], d.eval[li], so.threshold));
    res->kin_vs_dem.push_back(kin_vs_dem(o.eval_logs[li], d.eval[li], so.threshold));
    for (RigidErrorSplit& e : rigid_error_split(o.eval_logs[li], d.eval[li], so.threshold))
      res->rigid_error_split.push_back(std::move(e));
  }
  DatasetOptions plain, robust;
  plain.robust_scaling = false;
  const R2dDataset a = build_dataset(d.train, plain), b = build_dataset(d.train, robust);
  for (int k = 0; k < kR2dPaperInputs; ++k) {
    InputTail t;
    t.name = r2d_input_name(R2dInputSet::kPaper, k);
    std::vector<double> va(a.data.X.rows()), vb(b.data.X.rows());
    for (int i = 0; i < a.data.X.rows(); ++i) va[i] = a.data.X(i, k);
    for (int i = 0; i < b.data.X.rows(); ++i) vb[i] = b.data.X(i, k);
    t.kurtosis_plain = kurtosis(va, &t.max_plain);
    t.kurtosis_robust = kurtosis(vb, &t.max_robust);
    res->tails.push_back(t);
  }
  if (o.exact_subset > 0 && !d.eval.empty())
    res->exact = exact_vs_sparse(res->rows[0], d.train, d.eval[0], o.eval_logs[0], o.exact_subset,
                                 o.seed, o.threads, progress);
}

// The reference row refitted and scored on each sensitivity set's logs.
void run_sensitivity(const Config& cfg, const StudyOptions& o, const CollectOptions& co,
                     const ScoreOptions& so, StudyResult* res, const Progress& progress) {
  for (const SensitivitySet& set : o.sensitivity) {
    if (progress)
      progress("[sensitivity " + set.label + "] kernel, experience and the reference row");
    SensitivityResult sr;
    sr.label = set.label;
    sr.train_logs = set.train;
    sr.eval_logs = set.eval;
    const TrainingData sd = prepare_training(cfg, set.train, set.eval, co, o.seed);
    TrainSpec spec = o.base;
    spec.fit.threads = o.threads;
    spec.calibration.threads = o.threads;
    const RowModel t = train_row(sd, spec, progress);
    for (size_t li = 0; li < sd.eval.size(); ++li) {
      std::vector<std::vector<StatePrediction>> preds{
          predict_row(t.gp.model, t.trees.get(), sd.eval[li], sd.kernel.params)};
      std::vector<uint8_t> valid;
      std::vector<double> exp_margin;
      const auto methods = methods_for(sd.eval[li], preds, {"paper"}, {&t.gp.model.bounds}, &valid,
                                       &cfg.rover, &exp_margin);
      sr.scores.push_back(score_log(set.eval[li], sd.eval[li], valid, methods, so, exp_margin));
    }
    res->sensitivity.push_back(sr);
  }
}

}  // namespace

void run_study(const Config& cfg, const StudyOptions& o, const Progress& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  const Say say = [&](const std::string& s) {
    if (progress) progress(s);
  };
  refuse_to_replace(o.out_dir, o.force);
  if (o.train_logs.empty() || o.eval_logs.empty())
    throw std::runtime_error("study: needs --train and --eval logs");
  StudyResult res;
  res.config_hash = hex64(model_relevant_hash(cfg));
  for (const std::string& l : o.train_logs) res.train.push_back(log_info(l));
  for (const std::string& l : o.eval_logs) res.eval.push_back(log_info(l));
  CollectOptions co;
  co.stride = o.stride;
  co.freeze_tracks = o.freeze_tracks;
  co.progress = co.warn = progress;
  const ScoreOptions so = score_options(o);

  say("[study 1-2/5] the Kin-GP-VE kernel from the training logs, then experience with it: "
      "training and held-out logs");
  TrainingData data = prepare_training(cfg, o.train_logs, o.eval_logs, co, o.seed);
  plant_signal(o, &data, &res, say);
  res.kernel = data.kernel;
  res.kernel_report = data.kernel_report;
  count_states(data, &res);
  const bool train_truth =
      !data.train.empty() &&
      std::all_of(data.train.begin(), data.train.end(), [](const auto& r) { return r.has_truth; });
  const bool eval_truth = std::all_of(res.eval.begin(), res.eval.end(),
                                      [](const StudyLogInfo& l) { return l.has_truth; });
  // Colour: some state of every log, training and held out, has the
  // appearance descriptors (a depth-only log has none; count_states).
  const auto colored = [](const StudyLogInfo& l) { return l.colored > 0; };
  const bool colour = !res.eval.empty() &&
                      std::all_of(res.train.begin(), res.train.end(), colored) &&
                      std::all_of(res.eval.begin(), res.eval.end(), colored);
  const std::vector<StudyRow> rows = study_rows(o, train_truth, eval_truth, colour);
  say("[study 3/5] fitting " + std::to_string(rows.size()) + " rows");
  res.rows = fit_rows(data, rows, o, progress);
  add_experience_rows(o, &res.rows);
  add_appearance_rows(o, &res.rows);
  say("[study 4/5] scoring on the held-out logs");
  score_held_out(cfg, data, o, so, &res, say);
  say("[study 5/5] diagnosis");
  diagnose(data, o, so, train_truth, &res, progress);
  run_sensitivity(cfg, o, co, so, &res, progress);
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  say("[study] writing " + o.out_dir);
  write_study(res, o, cfg);
}

}  // namespace r2d
