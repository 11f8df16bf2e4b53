// r2d-train: the ground station's offline trainer.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "core/config.hpp"
#include "core/file_output.hpp"
#include "core/gp/pitc_evaluator.hpp"
#include "core/model/kin_gp_ve_file.hpp"
#include "core/model/r2d_model.hpp"
#include "core/rover_experience.hpp"
#include "data/dataset.hpp"
#include "data/log_states.hpp"
#include "data/state_table.hpp"
#include "eval/r2d_eval.hpp"
#include "eval/rigid_eval.hpp"
#include "learn/fit.hpp"
#include "learn/kernel_learning.hpp"
#include "learn/pipeline.hpp"
#include "learn/train.hpp"
#include "output/planned_paths.hpp"
#include "output/report.hpp"
#include "study/study.hpp"

namespace {

const char* kUsage =
    "usage: r2d-train <command> [options]\n"
    "\n"
    "commands:\n"
    "  kernel      learn the Kin-GP-VE kernel from experienced configurations\n"
    "              --log LOG (repeatable) --config C --out FILE [--force]\n"
    "  rigid-eval  RMSE of DEM-Kin and Kin-GP-VE against the experienced configuration,\n"
    "              per angle, over rigid and deformable ground\n"
    "              --kernel FILE --log LOG --config C\n"
    "  fit         learn the Kin-GP-VE kernel and the R2D-TTE multi-output GP; write a\n"
    "              model directory\n"
    "              --log LOG (repeatable) --config C --out MODEL_DIR [--force]\n"
    "              [--latent N] [--inducing M] [--opt-points K] [--opt-spacing S]\n"
    "              [--min-length L] [--restarts R]\n"
    "              [--max-evals E] [--threads T] [--inputs paper|extended|oracle|appearance]\n"
    "              [--folds K]\n"
    "              [--no-calibration] [--no-fallback]\n"
    "  eval        DEM-Kin, Kin-GP-VE and R2D-TTE against experience on a held-out log\n"
    "              --model MODEL_DIR --log LOG --config C\n"
    "  export      one CSV row per experienced state: every GP input, each method's\n"
    "              prediction and sigma, P(deform), experience, simulator truth\n"
    "              (columns: README, \"Per-state export\")\n"
    "              --model MODEL_DIR --log LOG (repeatable) --config C --out FILE.csv [--force]\n"
    "  study       train on --train logs, evaluate on held-out --eval logs: RMSE with\n"
    "              block-bootstrap intervals per log, split and angle, paired reductions,\n"
    "              coverage, P(deform) AUC / Brier / reliability, ablation rows, the\n"
    "              oracle ceiling and a diagnosis, into DIR/study.md + PNG + CSV\n"
    "              --train LOG... --eval LOG... --config C --out DIR [--quick] [--force]\n"
    "              [--row NAME:key=value,...]... [--sensitivity LABEL:TRAIN,..:EVAL,..]...\n"
    "              [--block-seconds S] [--replicates B] [--exact-subset N] [--no-oracle]\n"
    "              [--no-trees] [--plant bogie[:RMS_DEG]|noise[:SIGMA_DEG]]\n"
    "              [fit options: the reference row]\n"
    "              row keys: latent inducing opt-points opt-spacing min-length restarts\n"
    "              max-evals folds inputs=paper|extended|oracle|appearance\n"
    "              scaling=robust|std\n"
    "              calibration=on|off fallback=on|off label=paper|truth\n"
    "              linear=on|off objective=pitc|exact shrink=robust|pooled\n"
    "              share-bins=K (shares per bin of the GP's confidence, 1-3, default 3)\n"
    "              seed=N (the fit's seed: its subset, inducing inputs, restarts)\n"
    "              tie=outputs|none (one smoothing length per latent and input, shared)\n"
    "              drop=NAME+NAME (inputs held constant: an ablation)\n"
    "              learner=gp|trees (trees: the reference learner, trainer only)\n"
    "              noise-floor=SHARE (smallest noise variance of each output, default 0.02)\n"
    "              length-prior=SD (log-normal prior on the length scales, MAP; default 0)\n"
    "              select=off|greedy|union (each output's inputs chosen on the held-out\n"
    "              folds, held per output; union: those pooled, the rest dropped for all)\n"
    "              rows always run: paper, extended, extended+experience@H for each\n"
    "              horizon H, oracle (unless --no-oracle), trees (unless --no-trees);\n"
    "              appearance and trees-appearance when every log has colour\n"
    "              --plant: a known left-bogie signal of pitch and its curvature\n"
    "              (default RMS 2 deg where planted), or pure noise (default 1 deg),\n"
    "              added to every training and held-out state: does the fit find it?\n"
    "  sweep       fit on --log for each N in --latent LIST and evaluate on --eval-log\n"
    "              --log LOG --eval-log LOG --config C --latent 1,2,3 [fit options]\n"
    "  report      eval tables, PNG figures and a Markdown summary for held-out logs;\n"
    "              with --onboard (r2d-onboard's replay output for the log of the same\n"
    "              position) also maps of predicted roll, pitch and P(deform) and of the\n"
    "              hazard layer's verdicts; --plans (planner_stub --plans-out) draws a\n"
    "              planner's paths on the hazard map of the --log before it\n"
    "              --model MODEL_DIR --log LOG (repeatable) [--onboard OUT.log ...]\n"
    "              [--plans PLANS.csv ...]\n"
    "              --config C --out REPORT_DIR [--force]\n"
    "\n"
    "common options:\n"
    "  --stride N     use every N-th pose (default 1)\n"
    "  --seed N       seed of the optimiser's restarts (default 1)\n"
    "  --no-freeze    let depth seen after the wheels passed reach predictions\n"
    "                 (only to measure what freezing the tracks changes)\n"
    "  --quiet        no progress\n"
    "  fit defaults:  --latent 2 --inducing 64 --opt-points 3000 --restarts 3\n"
    "                 --max-evals 120 --threads 2 --folds 3; --inputs: the config's\n"
    "                 model.inputs (paper: the paper's; extended: + terrain descriptors)\n"
    "                 --opt-spacing auto (s between the states the hyperparameters are\n"
    "                 fitted on; auto: the time the training residuals take to\n"
    "                 decorrelate; 0: a random subset) --min-length 0.3\n"
    "                 (normalised input units)\n"
    "                 (--inputs oracle adds the simulator's truth under the wheels: a\n"
    "                 study's ceiling, which r2d-onboard refuses to load; --inputs\n"
    "                 appearance adds the colour under the wheels and the chassis,\n"
    "                 which the onboard region does not compute yet)\n"
    "\n"
    "Every log is replayed in-process through the rover's own mapper; each\n"
    "state's prediction uses only depth seen before the wheels got there.\n";

struct Args {
  std::string command, config, out, kernel, model, eval_log;
  std::vector<std::string> logs, onboard_logs, train_logs, eval_logs, rows, sensitivity;
  std::vector<std::pair<size_t, std::string>> plans;  // (the --log before it, file)
  bool quick = false, oracle = true, trees = true;
  std::string plant;
  double block_seconds = 5;
  int replicates = 1000, exact_subset = 3000;
  std::string command_line;
  std::vector<int> latent_list;
  r2d::R2dFitOptions fit;
  int stride = 1;
  unsigned seed = 1;
  bool force = false, quiet = false, freeze = true;
  r2d::R2dInputSet inputs = r2d::R2dInputSet::kPaper;
  bool inputs_given = false;  // else the configuration's model.inputs
  int folds = 3;
  bool calibrate = true, fallback = true;
};

[[noreturn]] void usage_error(const std::string& m) {
  std::fprintf(stderr, "r2d-train: %s\n\n%s", m.c_str(), kUsage);
  std::exit(2);
}

Args parse(int argc, char** argv) {
  Args a;
  if (argc < 2) usage_error("no command");
  a.command = argv[1];
  if (a.command == "--help" || a.command == "-h") {
    std::fputs(kUsage, stdout);
    std::exit(0);
  }
  for (int i = 2; i < argc; ++i) {
    const std::string o = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage_error(o + " needs a value");
      return argv[++i];
    };
    if (o == "--log") {
      a.logs.push_back(value());
    } else if (o == "--train") {
      a.train_logs.push_back(value());
    } else if (o == "--eval") {
      a.eval_logs.push_back(value());
    } else if (o == "--row") {
      a.rows.push_back(value());
    } else if (o == "--sensitivity") {
      a.sensitivity.push_back(value());
    } else if (o == "--quick") {
      a.quick = true;
    } else if (o == "--no-oracle") {
      a.oracle = false;
    } else if (o == "--no-trees") {
      a.trees = false;
    } else if (o == "--plant") {
      a.plant = value();
    } else if (o == "--block-seconds") {
      a.block_seconds = std::atof(value().c_str());
      if (!(a.block_seconds >= 0.02 && a.block_seconds <= 3600))
        usage_error("--block-seconds must be in [0.02, 3600]");
    } else if (o == "--replicates") {
      a.replicates = std::atoi(value().c_str());
      if (a.replicates < 50 || a.replicates > 100000)
        usage_error("--replicates must be in 50..100000");
    } else if (o == "--exact-subset") {
      a.exact_subset = std::atoi(value().c_str());
      if (a.exact_subset < 0 || a.exact_subset > 6000)
        usage_error("--exact-subset must be in 0..6000");
    } else if (o == "--onboard") {
      a.onboard_logs.push_back(value());
    } else if (o == "--plans") {
      if (a.logs.empty()) usage_error("--plans follows the --log it was planned on");
      a.plans.emplace_back(a.logs.size() - 1, value());
    } else if (o == "--config") {
      a.config = value();
    } else if (o == "--out") {
      a.out = value();
    } else if (o == "--kernel") {
      a.kernel = value();
    } else if (o == "--model") {
      a.model = value();
    } else if (o == "--eval-log") {
      a.eval_log = value();
    } else if (o == "--latent") {
      const std::string v = value();
      a.latent_list.clear();
      size_t at = 0;
      while (at < v.size()) {
        const size_t c = v.find(',', at);
        a.latent_list.push_back(std::atoi(v.substr(at, c - at).c_str()));
        if (a.latent_list.back() < 1 || a.latent_list.back() > 8)
          usage_error("--latent values must be in 1..8");
        if (c == std::string::npos) break;
        at = c + 1;
      }
      a.fit.latent = a.latent_list.front();
    } else if (o == "--inducing") {
      a.fit.inducing = std::atoi(value().c_str());
      if (a.fit.inducing < 4 || a.fit.inducing > 1024) usage_error("--inducing must be in 4..1024");
    } else if (o == "--opt-points") {
      a.fit.opt_points = std::atoi(value().c_str());
      if (a.fit.opt_points < 10) usage_error("--opt-points must be >= 10");
    } else if (o == "--opt-spacing") {
      const std::string v = value();
      a.fit.opt_spacing = v == "auto" ? r2d::kAutoSpacing : std::atof(v.c_str());
      if (v != "auto" && !(a.fit.opt_spacing >= 0 && a.fit.opt_spacing <= 3600))
        usage_error("--opt-spacing must be auto or in [0, 3600] s");
    } else if (o == "--min-length") {
      a.fit.min_length = std::atof(value().c_str());
      if (!(a.fit.min_length > 0 && a.fit.min_length < a.fit.max_length))
        usage_error("--min-length must be in (0, 20)");
    } else if (o == "--restarts") {
      a.fit.restarts = std::atoi(value().c_str());
      if (a.fit.restarts < 1) usage_error("--restarts must be >= 1");
    } else if (o == "--max-evals") {
      a.fit.max_evals = std::atoi(value().c_str());
      if (a.fit.max_evals < 1) usage_error("--max-evals must be >= 1");
    } else if (o == "--threads") {
      a.fit.threads = std::atoi(value().c_str());
      if (a.fit.threads < 1) usage_error("--threads must be >= 1");
    } else if (o == "--stride") {
      a.stride = std::atoi(value().c_str());
      if (a.stride < 1) usage_error("--stride must be >= 1");
    } else if (o == "--seed") {
      a.seed = static_cast<unsigned>(std::strtoul(value().c_str(), nullptr, 10));
      a.fit.seed = a.seed;
    } else if (o == "--inputs") {
      const std::string v = value();
      if (!r2d::parse_r2d_input_set(v, &a.inputs))
        usage_error("--inputs must be paper, extended, oracle or appearance");
      a.inputs_given = true;
    } else if (o == "--folds") {
      a.folds = std::atoi(value().c_str());
      if (a.folds < 2 || a.folds > 20) usage_error("--folds must be in 2..20");
    } else if (o == "--no-calibration") {
      a.calibrate = false;
    } else if (o == "--no-fallback") {
      a.fallback = false;
    } else if (o == "--force") {
      a.force = true;
    } else if (o == "--quiet") {
      a.quiet = true;
    } else if (o == "--no-freeze") {
      a.freeze = false;
    } else if (o == "--help" || o == "-h") {
      std::fputs(kUsage, stdout);
      std::exit(0);
    } else {
      usage_error("unknown option " + o);
    }
  }
  if (a.config.empty()) usage_error("--config is required");
  if (a.command == "study") {
    if (a.train_logs.empty() || a.eval_logs.empty())
      usage_error("study: at least one --train and one --eval log are required");
  } else if (a.logs.empty()) {
    usage_error("at least one --log is required");
  }
  for (int i = 0; i < argc; ++i) {
    const std::string w = argv[i];
    a.command_line +=
        (i ? " " : "") + (w.find_first_of(" '\"$") == std::string::npos ? w : "'" + w + "'");
  }
  return a;
}

r2d::CollectOptions collect_options(const Args& a) {
  r2d::CollectOptions o;
  o.stride = a.stride;
  o.freeze_tracks = a.freeze;
  if (!a.quiet)
    o.progress = [](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); };
  o.warn = [](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); };
  return o;
}

std::vector<r2d::ExperienceRecord> collect(const r2d::Config& cfg,
                                           const std::optional<r2d::KinGpVeParams>& gp,
                                           const Args& a, const char* stage) {
  return r2d::collect_logs(cfg, gp, a.logs, 0, collect_options(a), stage);
}

int cmd_kernel(const Args& a) {
  if (a.out.empty()) usage_error("kernel: --out is required");
  r2d::refuse_to_replace(a.out, a.force);
  const r2d::Config cfg = r2d::load_config(a.config);
  const auto t0 = std::chrono::steady_clock::now();
  r2d::KinGpVeLearnReport rep;
  const r2d::KinGpVeFile kf = r2d::learn_kernel(cfg, a.logs, collect_options(a), a.seed, &rep);
  const r2d::KinGpVeParams& p = kf.params;
  const r2d::KinGpVeLearnOptions lo;  // learn_kernel's restarts
  r2d::write_kin_gp_ve(a.out, kf, cfg, a.force);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("Kin-GP-VE kernel from %lld states, %lld pairs, %lld DEM-Kin residuals (%.1f s)\n",
              rep.states, rep.pairs, rep.residuals, secs);
  for (int k = 0; k < r2d::kNumAngles; ++k) {
    const r2d::StateKernel& s = p.kernel[k];
    std::printf(
        "  %-11s mean %6.2f deg  sigma %5.2f deg  length_xy %5.3f m  length_yaw %6.3f  noise %5.2f "
        "deg  (misfit %.3g, %d/%d restarts converged, %d evaluations)\n",
        r2d::kAngleNames[k], s.mean * 180 / M_PI, std::sqrt(s.signal_var) * 180 / M_PI, s.length_xy,
        s.length_yaw, std::sqrt(s.noise_var) * 180 / M_PI, rep.fit[k].objective,
        rep.fit[k].restarts_converged, lo.fit.restarts, rep.fit[k].evaluations);
    std::printf(
        "  %-11s sigma: constant %5.2f deg, map gain %.3g, footprint gain %.3g, pose gain %.3g "
        "m^2 (mean -log likelihood %.4f, constant alone %.4f)\n",
        "", std::sqrt(s.base_var()) * 180 / M_PI, s.map_gain, s.footprint_gain, s.pose_gain,
        rep.sd[k].nll, rep.sd[k].nll_constant);
  }
  std::printf("wrote %s\n", a.out.c_str());
  return 0;
}

int cmd_rigid_eval(const Args& a) {
  if (a.kernel.empty()) usage_error("rigid-eval: --kernel is required");
  const r2d::Config cfg = r2d::load_config(a.config);
  const r2d::KinGpVeFile f = r2d::load_kin_gp_ve(a.kernel, cfg);
  const auto recs = collect(cfg, f.params, a, "rigid-eval");
  const r2d::RigidEval e = r2d::evaluate_rigid(recs, f.params, 0.1);
  std::fputs(r2d::format_rigid_eval(e).c_str(), stdout);
  return 0;
}

struct Trained {
  r2d::TrainedModel t;
  double kernel_seconds = 0, experience_seconds = 0;
};

// The training pipeline on --log: the Kin-GP-VE kernel, experience with it,
// then the multi-output GP and its calibration.
Trained train(const r2d::Config& cfg, const Args& a, const r2d::R2dFitOptions& fo) {
  auto say = [&](const std::string& s) {
    if (!a.quiet) std::fprintf(stderr, "%s\n", s.c_str());
  };
  say("[stage 1/4] experience and DEM-Kin, for the Kin-GP-VE kernel; [stage 2/4] experience with "
      "Kin-GP-VE and curvature features");
  const r2d::TrainingData d = r2d::prepare_training(cfg, a.logs, {}, collect_options(a), a.seed);
  say("[stage 3/4] dataset; [stage 4/4] multi-output GP (PITC, NLopt) and its calibration");
  r2d::TrainSpec spec;
  spec.fit = fo;
  spec.data.inputs = a.inputs;
  if (!a.inputs_given) r2d::parse_r2d_input_set(cfg.model_inputs, &spec.data.inputs);
  spec.calibration.folds = a.folds;
  spec.calibration.calibrate = a.calibrate;
  spec.calibration.fallback = a.fallback;
  spec.calibration.threads = fo.threads;
  spec.experience = r2d::experience_spec(cfg);
  spec.appearance = r2d::appearance_spec(cfg);
  spec.layer_side = cfg.map.size_cells * cfg.map.resolution;
  spec.calibration.has_rover = true;
  spec.calibration.rover = cfg.rover;
  Trained t;
  t.t = r2d::train_row(d, spec, a.quiet ? r2d::Progress{} : r2d::Progress(say)).gp;
  t.kernel_seconds = d.kernel_seconds;
  t.experience_seconds = d.features_seconds;
  return t;
}

int cmd_fit(const Args& a) {
  if (a.out.empty()) usage_error("fit: --out is required");
  r2d::refuse_to_replace(a.out, a.force);
  const r2d::Config cfg = r2d::load_config(a.config);
  const auto t0 = std::chrono::steady_clock::now();
  Trained tr = train(cfg, a, a.fit);
  r2d::TrainedModel& t = tr.t;
  r2d::write_r2d_model(a.out, &t.model, cfg, a.force);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf(
      "model %s (%s inputs): %lld states (%lld unique inputs, %lld deformed), N = %d latent, %d "
      "inducing\n",
      t.model.id.c_str(), r2d::r2d_input_set_name(t.model.inputs), t.ds.states, t.ds.unique,
      t.ds.deformed, a.fit.latent, static_cast<int>(t.model.posterior.Z.rows()));
  std::printf(
      "fit: lml/point %.4f on %lld of %lld inputs (%.1f per hyperparameter%s; %.2g s apart, the "
      "residuals decorrelate in %.2g s), %d evaluations, "
      "%.1f s (kernel %.1f s, features %.1f s); %zu of %d hyperparameters at a bound; total %.1f "
      "s\n",
      t.fit.lml_per_point, t.fit.optimised_on, t.fit.rows,
      static_cast<double>(t.fit.optimised_on) / std::max(1, t.fit.hyperparameters),
      t.fit.too_few ? ": too few" : "", t.fit.spacing, t.fit.decorrelation, t.fit.evaluations,
      t.fit.seconds, tr.kernel_seconds, tr.experience_seconds, t.fit.pinned.size(),
      t.fit.hyperparameters, secs);
  for (const auto& ph : t.fit.pinned)
    std::printf("  at its %s bound: %s = %.4g\n", ph.at_upper ? "upper" : "lower", ph.name.c_str(),
                ph.value);
  for (size_t k = 0; k < t.calibration.folds.size(); ++k) {
    const r2d::FoldResult& f = t.calibration.folds[k];
    std::printf("  held-out fold %zu (%s, %lld rows): RMSE Kin-GP-VE / R2D-TTE [deg]", k + 1,
                f.what.c_str(), f.rows);
    for (int q = 0; q < r2d::kNumAngles; ++q)
      std::printf(" %s %.2f/%.2f", r2d::kAngleNames[q], f.rmse_kin[q], f.rmse_r2d[q]);
    std::printf("; AUC %.3f\n", f.auc);
  }
  std::printf("  calibration (held-out folds): share kept of the linear / GP part");
  for (int q = 0; q < r2d::kNumAngles; ++q)
    std::printf(" %s %s/%s", r2d::kAngleNames[q],
                r2d::share_text(t.model.calibration[q], true).c_str(),
                r2d::share_text(t.model.calibration[q], false).c_str());
  std::printf("; P(deform) link a_linear %.3g a %.3g b %.3g\n", t.model.link_a_linear,
              t.model.link_a, t.model.link_b);
  std::printf("wrote %s/{model.yaml,posterior.bin,kin_gp_ve.yaml}\n", a.out.c_str());
  return 0;
}

int cmd_eval(const Args& a) {
  if (a.model.empty()) usage_error("eval: --model is required");
  const r2d::Config cfg = r2d::load_config(a.config);
  const r2d::R2dModel m = r2d::load_r2d_model(a.model, cfg);
  r2d::R2dTte tte(m);
  const auto recs = collect(cfg, m.rigid.params, a, "eval");
  const r2d::R2dEval e = r2d::evaluate_r2d(recs, tte, m.deform_threshold);
  std::string names;
  for (const std::string& l : a.logs) names += (names.empty() ? "" : ", ") + l;
  std::printf("model %s (N = %d latent functions, %d inducing inputs) on %s\n", m.id.c_str(),
              m.posterior.params.R, static_cast<int>(m.posterior.Z.rows()), names.c_str());
  std::fputs(r2d::format_r2d_eval(e).c_str(), stdout);
  return 0;
}

int cmd_export(const Args& a) {
  if (a.model.empty()) usage_error("export: --model is required");
  if (a.out.empty()) usage_error("export: --out is required");
  r2d::refuse_to_replace(a.out, a.force);
  const r2d::Config cfg = r2d::load_config(a.config);
  const r2d::R2dModel m = r2d::load_r2d_model(a.model, cfg, /*for_onboard=*/false);
  r2d::R2dTte tte(m);
  const auto recs = collect(cfg, m.rigid.params, a, "export");
  const auto pred = r2d::predict_states(recs, &tte, m.rigid.params);
  r2d::write_state_csv(a.out, recs, pred, a.logs, m.deform_threshold, a.force);
  std::printf("wrote %s: %zu states from %zu log(s), %zu columns\n", a.out.c_str(), recs.size(),
              a.logs.size(), r2d::state_csv_columns().size());
  return 0;
}

int cmd_report(const Args& a) {
  if (a.model.empty()) usage_error("report: --model is required");
  if (a.out.empty()) usage_error("report: --out is required");
  if (a.onboard_logs.size() > a.logs.size()) usage_error("report: more --onboard than --log");
  const r2d::Config cfg = r2d::load_config(a.config);
  const r2d::R2dModel m = r2d::load_r2d_model(a.model, cfg);
  std::vector<r2d::ReportLog> logs;
  for (size_t i = 0; i < a.logs.size(); ++i)
    logs.push_back({a.logs[i], i < a.onboard_logs.size() ? a.onboard_logs[i] : "", ""});
  for (const auto& [i, file] : a.plans) {
    if (logs[i].onboard_log.empty())
      usage_error("report: --plans for " + logs[i].log + " needs its --onboard output");
    if (!logs[i].plans.empty()) usage_error("report: two --plans for " + logs[i].log);
    r2d::read_planned_paths(file);  // refused now, not after the replays
    logs[i].plans = file;
  }
  const r2d::ReportResult r =
      r2d::write_report(cfg, m, a.model, logs, a.out, a.force, [&](const std::string& line) {
        if (!a.quiet) std::fprintf(stderr, "[report] %s\n", line.c_str());
      });
  for (size_t i = 0; i < a.logs.size(); ++i) {
    std::printf("== %s\n", a.logs[i].c_str());
    std::fputs(r2d::format_r2d_eval(r.evals[i]).c_str(), stdout);
  }
  std::printf("report: %s/report.md (%zu files)\n", a.out.c_str(), r.files.size());
  return 0;
}

int cmd_study(const Args& a) {
  if (a.out.empty()) usage_error("study: --out is required");
  const r2d::Config cfg = r2d::load_config(a.config);
  r2d::StudyOptions so;
  so.train_logs = a.train_logs;
  so.eval_logs = a.eval_logs;
  so.config_path = a.config;
  so.out_dir = a.out;
  so.command_line = a.command_line;
  so.quick = a.quick;
  so.force = a.force;
  so.oracle = a.oracle;
  so.trees = a.trees;
  if (!a.plant.empty()) {
    std::string err;
    if (!r2d::parse_plant(a.plant, &so.plant, &err)) usage_error(err);
    so.plant.seed = a.seed;
  }
  so.block_seconds = a.block_seconds;
  so.replicates = a.replicates;
  so.seed = a.seed;
  so.threads = a.fit.threads;
  so.stride = a.stride;
  so.freeze_tracks = a.freeze;
  so.exact_subset = a.exact_subset;
  so.base.fit = a.fit;
  so.base.experience = so.experience = r2d::experience_spec(cfg);
  so.base.appearance = r2d::appearance_spec(cfg);
  so.base.layer_side = cfg.map.size_cells * cfg.map.resolution;
  so.base.calibration.has_rover = true;
  so.base.calibration.rover = cfg.rover;
  // The reference row is the paper's inputs; other input sets are rows.
  so.base.data.inputs = r2d::R2dInputSet::kPaper;
  if (a.inputs_given) usage_error("study: choose input sets with --row NAME:inputs=...");
  so.base.calibration.folds = a.folds;
  so.base.calibration.calibrate = a.calibrate;
  so.base.calibration.fallback = a.fallback;
  if (a.quick) {
    // A small fit, for CI and a first look: same procedure, less work.
    so.base.fit.inducing = std::min(so.base.fit.inducing, 16);
    so.base.fit.opt_points = std::min(so.base.fit.opt_points, 300);
    so.base.fit.restarts = 1;
    so.base.fit.max_evals = std::min(so.base.fit.max_evals, 30);
    so.replicates = std::min(so.replicates, 200);
    so.block_seconds = std::min(so.block_seconds, 1.0);
    so.exact_subset = std::min(so.exact_subset, 200);
  }
  for (const std::string& t : a.rows) {
    r2d::StudyRow row;
    std::string err;
    if (!r2d::parse_study_row(t, so.base, &row, &err)) usage_error(err);
    so.rows.push_back(row);
  }
  for (const std::string& t : a.sensitivity) {
    r2d::SensitivitySet set;
    std::string err;
    if (!r2d::parse_sensitivity(t, &set, &err)) usage_error(err);
    so.sensitivity.push_back(set);
  }
  r2d::run_study(cfg, so, [&](const std::string& line) {
    if (!a.quiet) std::fprintf(stderr, "%s\n", line.c_str());
  });
  std::printf("study: %s/study.md\n", a.out.c_str());
  return 0;
}

int cmd_sweep(const Args& a) {
  if (a.eval_log.empty()) usage_error("sweep: --eval-log is required");
  if (a.latent_list.empty()) usage_error("sweep: --latent LIST is required");
  const r2d::Config cfg = r2d::load_config(a.config);
  std::printf("%-3s | %-22s | %-22s | %-7s | %s\n", "N", "roll RMSE rigid [deg]",
              "roll RMSE deform [deg]", "AUC", "fit [s]");
  for (int R : a.latent_list) {
    r2d::R2dFitOptions fo = a.fit;
    fo.latent = R;
    Trained tr = train(cfg, a, fo);
    r2d::R2dTte tte(tr.t.model);
    Args ea = a;
    ea.logs = {a.eval_log};
    const auto recs = collect(cfg, tr.t.model.rigid.params, ea, "eval");
    const r2d::R2dEval e = r2d::evaluate_r2d(recs, tte, 0.1);
    std::printf("%-3d | %5.2f (Kin-GP-VE %5.2f) | %5.2f (Kin-GP-VE %5.2f) | %7.3f | %.1f\n", R,
                e.rmse[r2d::kEvR2dTte][0][0], e.rmse[r2d::kEvKinGpVe][0][0],
                e.rmse[r2d::kEvR2dTte][1][0], e.rmse[r2d::kEvKinGpVe][1][0], e.auc,
                tr.t.fit.seconds);
    std::fflush(stdout);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const Args a = parse(argc, argv);
  try {
    if (a.command == "kernel") return cmd_kernel(a);
    if (a.command == "rigid-eval") return cmd_rigid_eval(a);
    if (a.command == "fit") return cmd_fit(a);
    if (a.command == "eval") return cmd_eval(a);
    if (a.command == "sweep") return cmd_sweep(a);
    if (a.command == "export") return cmd_export(a);
    if (a.command == "study") return cmd_study(a);
    if (a.command == "report") return cmd_report(a);
    usage_error("unknown command " + a.command);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "r2d-train: %s\n", e.what());
    return 1;
  }
}
