#include "learn/train.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>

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
  const std::vector<double> floor(t.ds.noise_floor.begin(), t.ds.noise_floor.end());
  std::vector<std::string> in_names, out_names(kR2dOutputNames.begin(), kR2dOutputNames.end());
  for (int d = 0; d < r2d_input_count(spec.data.inputs); ++d)
    in_names.push_back(r2d_input_name(spec.data.inputs, d));
  R2dModel& m = t.model;
  if (spec.fit.linear_mean) m.linear = fit_linear_mean(t.ds.data, {});
  const gp::MoData gp_data = residual_of(t.ds.data, m.linear);
  m.posterior =
      fit_r2d(gp_data, spec.fit, &t.fit, progress, floor, in_names, out_names, t.ds.row_time);
  describe_inputs(&m, t.ds, rigid, spec, logs);
  std::vector<R2dGpOutputs> oof;
  calibrate_model(&m, t.ds, recs, spec.calibration, logs, &t.calibration, progress, &oof);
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
