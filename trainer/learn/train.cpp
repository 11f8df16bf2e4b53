#include "learn/train.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <random>

namespace r2d {

void describe_inputs(R2dModel* m, const R2dDataset& ds, const KinGpVeFile& rigid,
                     const TrainSpec& spec, const std::vector<std::string>& logs) {
  m->rigid = rigid;
  m->inputs = spec.data.inputs;
  m->scaling = ds.scaling;
  m->out_mean = ds.out_mean;
  m->out_std = ds.out_std;
  m->deform_threshold = spec.data.threshold;
  m->training.logs = logs;
  m->training.states = ds.states;
  m->training.unique_inputs = ds.unique;
  m->training.deformed = ds.deformed;
}

std::vector<uint8_t> choose_inputs(const R2dDataset& ds, const std::vector<ExperienceRecord>& recs,
                                   const TrainSpec& spec, const std::vector<std::string>& logs,
                                   const std::vector<std::string>& input_names,
                                   InputSelectionReport* report, const FitProgress& progress) {
  // The folds the calibration holds out, and the decorrelated states the
  // fit would optimise on: the candidates see what the fit will.
  std::vector<std::string> fold_names;
  const std::vector<int> fold = assign_folds(recs, ds, spec.calibration.folds, &fold_names, logs);
  std::mt19937 rng(spec.fit.seed);
  const std::vector<int> rows = decorrelated_subset(ds.row_time, ds.data, spec.fit, rng);
  InputSelectionOptions o = spec.selection;
  o.min_length = spec.fit.min_length;
  o.max_length = spec.fit.max_length;
  o.seed = spec.fit.seed;
  o.threads = spec.fit.threads;
  const std::vector<uint8_t> mask =
      select_inputs(ds.data, fold, spec.calibration.folds, rows, o, report, progress);
  if (progress) {
    char b[200];
    std::snprintf(b, sizeof b,
                  "[select] inputs chosen on %d held-out folds, candidates fitted on %d states: "
                  "%d fits, %.1f s (held-out error / the training mean's after each input)",
                  report->folds, report->points, report->candidates, report->seconds);
    progress(b);
    for (size_t q = 0; q < report->outputs.size(); ++q)
      progress("[select]   " + std::string(kR2dOutputNames[q]) + ": " +
               selection_text(report->outputs[q], input_names));
  }
  return mask;
}

namespace {

// Every output on the inputs any output chose (choose_inputs): the others
// dropped from the data (held constant), so the latent processes too are
// flat along them. Rebuilds t->ds; t->dropped names every dropped input.
void drop_unchosen(const std::vector<ExperienceRecord>& recs, const TrainSpec& spec,
                   const std::vector<std::string>& logs, const std::vector<std::string>& in_names,
                   TrainedModel* t, const FitProgress& progress) {
  const std::vector<uint8_t> mask =
      choose_inputs(t->ds, recs, spec, logs, in_names, &t->selection, progress);
  const int D = static_cast<int>(in_names.size()), Q = static_cast<int>(mask.size()) / D;
  std::vector<std::string> drop = spec.data.drop;
  std::string kept;
  for (int d = 0; d < D; ++d) {
    if (std::find(drop.begin(), drop.end(), in_names[d]) != drop.end()) continue;
    bool any = false;
    for (int q = 0; q < Q; ++q) any |= mask[static_cast<size_t>(q) * D + d] != 0;
    if (any) {
      kept += " " + in_names[d];
    } else {
      drop.push_back(in_names[d]);
    }
  }
  if (kept.empty()) {
    if (progress)
      progress(
          "[select] no input holds out for any output: every input kept, the calibration "
          "decides");
    return;
  }
  DatasetOptions dopt = spec.data;
  dopt.drop = drop;
  t->ds = build_dataset(recs, dopt);
  t->dropped = drop;
  if (progress) progress("[select] inputs kept for every output:" + kept);
}

// Each output's inputs, most relevant first, as ARD left them.
void say_relevance(const R2dFitReport& fit, const std::vector<std::string>& in_names,
                   const std::vector<std::string>& out_names, const FitProgress& progress) {
  const int D = static_cast<int>(in_names.size());
  for (size_t q = 0; q < out_names.size(); ++q) {
    std::vector<int> order(D);
    std::iota(order.begin(), order.end(), 0);
    const double* rel = &fit.relevance[q * static_cast<size_t>(D)];
    std::sort(order.begin(), order.end(), [&](int i, int j) { return rel[i] > rel[j]; });
    std::string line = "[fit] relevance (1 / length) " + out_names[q] + ":";
    for (int d : order) {
      char item[64];
      std::snprintf(item, sizeof item, " %s %.2f", in_names[d].c_str(), rel[d]);
      line += item;
    }
    progress(line);
  }
}

// The appearance experience's kernel from the same held-out residuals,
// when the training states carry appearance (logs with colour).
template <typename Say>
void learn_appearance(const std::vector<ExperienceRecord>& recs,
                      const std::vector<StatePrediction>& held_out, const TrainSpec& spec,
                      TrainedModel* t, const Say& say) {
  long long with = 0;
  for (const ExperienceRecord& r : recs) with += r.rigid.appearance_valid;
  if (with == 0) {
    t->appearance_note = "no training state has appearance (no colour in the logs)";
    return;
  }
  AppearanceReplayOptions o;
  o.horizon = spec.experience_horizon;
  o.threshold = spec.data.threshold;
  o.spacing = spec.experience.spacing;
  try {
    t->model.appearance_experience =
        learn_appearance_kernel(recs, held_out, spec.appearance, o, &t->appearance);
    t->model.has_appearance_experience = true;
    t->appearance_learnt = true;
  } catch (const std::runtime_error& e) {
    t->appearance_note = e.what();
    say(std::string("[appearance experience] not learnt: ") + e.what());
    return;
  }
  const AppearanceKernel& a = t->model.appearance_experience;
  const AppearanceLearnReport& r = t->appearance;
  auto kept = [&](int q) { return r.mse_before[q] > 0 ? r.mse_after[q] / r.mse_before[q] : 1.0; };
  char line[480];
  std::snprintf(line, sizeof line,
                "[appearance experience] replayed on the training logs from an empty store "
                "(%lld of %lld states conditioned): length %.2f; prior count %.0f / %.0f / %.0f "
                "/ %.0f / %.0f; share kept %.2f / %.2f / %.2f / %.2f, label %.2f; residual MSE "
                "left %.3f / %.3f / %.3f / %.3f, label %.3f",
                r.conditioned, r.states, a.length, a.prior_count[0], a.prior_count[1],
                a.prior_count[2], a.prior_count[3], a.prior_count[4], a.share[0], a.share[1],
                a.share[2], a.share[3], a.share[4], kept(0), kept(1), kept(2), kept(3), kept(4));
  say(line);
}

}  // namespace

TrainedModel train_r2d(const std::vector<ExperienceRecord>& recs, const KinGpVeFile& rigid,
                       const TrainSpec& spec, const std::vector<std::string>& logs,
                       const FitProgress& progress) {
  TrainedModel t;
  const auto t0 = std::chrono::steady_clock::now();
  auto say = [&](const std::string& s) {
    if (progress) progress(s);
  };
  t.ds = build_dataset(recs, spec.data);
  char b[240];
  std::snprintf(
      b, sizeof b,
      "[dataset] %s inputs: %lld states, %lld unique inputs, %lld labelled deformed "
      "(%.1f %%, %s label), %lld without inputs",
      r2d_input_set_name(spec.data.inputs), t.ds.states, t.ds.unique, t.ds.deformed,
      100.0 * static_cast<double>(t.ds.deformed) / static_cast<double>(std::max(1LL, t.ds.states)),
      spec.data.label == LabelSource::kTruth ? "simulator" : "paper's", t.ds.without_features);
  say(b);
  if (t.ds.unique < 2) throw std::runtime_error("fit: fewer than two training states with inputs");
  std::vector<std::string> in_names, out_names(kR2dOutputNames.begin(), kR2dOutputNames.end());
  for (int d = 0; d < r2d_input_count(spec.data.inputs); ++d)
    in_names.push_back(r2d_input_name(spec.data.inputs, d));
  t.dropped = spec.data.drop;
  if (spec.select_inputs == InputChoice::kUnion)
    drop_unchosen(recs, spec, logs, in_names, &t, progress);
  const std::vector<double> floor(t.ds.noise_floor.begin(), t.ds.noise_floor.end());
  R2dModel& m = t.model;
  R2dFitOptions fit = spec.fit;
  CalibrationOptions cal = spec.calibration;
  if (spec.select_inputs == InputChoice::kGreedy) {
    t.input_mask = choose_inputs(t.ds, recs, spec, logs, in_names, &t.selection, progress);
    fit.input_mask = cal.input_mask = t.input_mask;
  }
  if (fit.linear_mean) m.linear = fit_linear_mean(t.ds.data, {}, 1.0, fit.input_mask);
  m.posterior = fit_r2d(residual_of(t.ds.data, m.linear), fit, &t.fit, progress, floor, in_names,
                        out_names, t.ds.row_time);
  describe_inputs(&m, t.ds, rigid, spec, logs);
  if (progress) say_relevance(t.fit, in_names, out_names, progress);
  std::vector<R2dGpOutputs> oof;
  calibrate_model(&m, t.ds, recs, cal, logs, &t.calibration, progress, &oof);
  if (!oof.empty()) {
    // The residuals the rover will see: experienced minus the calibrated
    // prediction for states held out of the fit.
    R2dTte tte(m);
    std::vector<std::array<double, kExperienceOutputs>> res(recs.size());
    std::vector<uint8_t> ok(recs.size(), 0);
    std::vector<StatePrediction> held_out(recs.size());
    for (size_t k = 0; k < recs.size(); ++k) {
      const int row = t.ds.record_row[k];
      if (row < 0) continue;
      const ExperienceRecord& r = recs[k];
      R2dPrediction p;
      for (int a = 0; a < kNumAngles; ++a) {
        p.rigid[a] = r.rigid.gp.mean[a];
        p.rigid_sd[a] = std::sqrt(rigid_var(m.rigid.params.kernel[a], r.rigid, a));
      }
      tte.calibrate(oof[static_cast<size_t>(row)], false, &p);
      for (int a = 0; a < kNumAngles; ++a) res[k][a] = r.experienced[a] - p.deform[a];
      res[k][4] =
          (deformation_label(r, spec.data.label, spec.data.threshold) ? 1.0 : 0.0) - p.p_deform;
      ok[k] = 1;
      StatePrediction& h = held_out[k];
      h.valid = true;
      for (int a = 0; a < kNumAngles; ++a) {
        h.r2d[a] = p.deform[a];
        h.r2d_sd[a] = p.deform_sd[a];
      }
      h.p_deform = p.p_deform;
    }
    m.experience = learn_experience_kernel(recs, res, ok, ExperienceLearnOptions{}, &t.experience);
    t.experience_shares =
        learn_experience_shares(recs, held_out, m.experience, spec.experience, spec.layer_side,
                                spec.experience_horizon, spec.data.threshold);
    m.experience.share = t.experience_shares.share;
    m.has_experience = true;
    char line[240];
    std::snprintf(line, sizeof line,
                  "[experience] kernel from %lld held-out residuals, %lld pairs: length %.2f m, "
                  "heading %.2f; correlated share of the pooled variance %.2f",
                  t.experience.samples, t.experience.pairs, m.experience.length_xy,
                  m.experience.length_yaw, t.experience.correlated_share);
    say(line);
    const auto& sh = m.experience.share;
    std::snprintf(line, sizeof line,
                  "[experience] replayed on the training logs (%lld states conditioned): share "
                  "kept roll %.2f, pitch %.2f, bogie L %.2f, bogie R %.2f, label %.2f",
                  t.experience_shares.conditioned, sh[0], sh[1], sh[2], sh[3], sh[4]);
    say(line);
    learn_appearance(recs, held_out, spec, &t, say);
  }
  m.training.optimised_on = t.fit.optimised_on;
  m.training.lml_per_point = t.fit.lml_per_point;
  m.training.fit_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  m.training.restarts = spec.fit.restarts;
  m.training.seed = spec.fit.seed;
  m.training.label = spec.data.label == LabelSource::kTruth ? "simulator" : "paper";
  return t;
}

}  // namespace r2d
