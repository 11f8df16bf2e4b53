// r2d-train: the ground station's offline trainer.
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
#include "dataset.hpp"
#include "experience.hpp"
#include "fit.hpp"
#include "kernel_learning.hpp"
#include "r2d_eval.hpp"
#include "report.hpp"
#include "rigid_eval.hpp"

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
    "              [--latent N] [--inducing M] [--opt-points K] [--restarts R]\n"
    "              [--max-evals E] [--threads T]\n"
    "  eval        DEM-Kin, Kin-GP-VE and R2D-TTE against experience on a held-out log\n"
    "              --model MODEL_DIR --log LOG --config C\n"
    "  sweep       fit on --log for each N in --latent LIST and evaluate on --eval-log\n"
    "              --log LOG --eval-log LOG --config C --latent 1,2,3 [fit options]\n"
    "  report      eval tables, PNG figures and a Markdown summary for held-out logs;\n"
    "              with --onboard (r2d-onboard's replay output for the log of the same\n"
    "              position) also maps of predicted roll, pitch and P(deform)\n"
    "              --model MODEL_DIR --log LOG (repeatable) [--onboard OUT.log ...]\n"
    "              --config C --out REPORT_DIR [--force]\n"
    "\n"
    "common options:\n"
    "  --stride N     use every N-th pose (default 1)\n"
    "  --seed N       seed of the optimiser's restarts (default 1)\n"
    "  --no-freeze    let depth seen after the wheels passed reach predictions\n"
    "                 (only to measure what freezing the tracks changes)\n"
    "  --quiet        no progress\n"
    "  fit defaults:  --latent 2 --inducing 64 --opt-points 3000 --restarts 3\n"
    "                 --max-evals 120 --threads 2\n"
    "\n"
    "Every log is replayed in-process through the rover's own mapper; each\n"
    "state's prediction uses only depth seen before the wheels got there.\n";

struct Args {
  std::string command, config, out, kernel, model, eval_log;
  std::vector<std::string> logs, onboard_logs;
  std::vector<int> latent_list;
  r2d::R2dFitOptions fit;
  int stride = 1;
  unsigned seed = 1;
  bool force = false, quiet = false, freeze = true;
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
    } else if (o == "--onboard") {
      a.onboard_logs.push_back(value());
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
  if (a.logs.empty()) usage_error("at least one --log is required");
  return a;
}

std::vector<r2d::ExperienceRecord> collect(const r2d::Config& cfg,
                                           const std::optional<r2d::KinGpVeParams>& gp,
                                           const Args& a, const char* stage) {
  std::vector<r2d::ExperienceRecord> all;
  r2d::ExperienceOptions opt;
  opt.stride = a.stride;
  opt.freeze_tracks = a.freeze;
  for (size_t i = 0; i < a.logs.size(); ++i) {
    r2d::ExperienceStats st;
    auto recs = r2d::collect_experience(cfg, gp, a.logs[i], static_cast<int>(i), opt, &st,
                                        [&](const std::string& line) {
                                          if (!a.quiet)
                                            std::fprintf(stderr, "[%s] %s\n", stage, line.c_str());
                                        });
    if (!a.quiet) {
      std::fprintf(stderr,
                   "[%s] %s: %lld poses, %lld states, %lld without encoders, %lld frames fused, "
                   "%.1f s\n",
                   stage, a.logs[i].c_str(), st.poses, st.states, st.no_encoders, st.frames_fused,
                   st.wall_s);
    }
    all.insert(all.end(), recs.begin(), recs.end());
  }
  return all;
}

int cmd_kernel(const Args& a) {
  if (a.out.empty()) usage_error("kernel: --out is required");
  r2d::refuse_to_replace(a.out, a.force);
  const r2d::Config cfg = r2d::load_config(a.config);
  const auto t0 = std::chrono::steady_clock::now();
  const auto recs = collect(cfg, std::nullopt, a, "experience");
  r2d::KinGpVeLearnOptions lo;
  lo.fit.seed = a.seed;
  r2d::KinGpVeLearnReport rep;
  const r2d::KinGpVeParams p = r2d::learn_kin_gp_ve(recs, lo, &rep);
  r2d::KinGpVeFile f;
  f.params = p;
  f.config_hash = r2d::model_relevant_hash(cfg);
  f.logs = a.logs;
  f.states = rep.states;
  f.pairs = rep.pairs;
  f.residuals = rep.residuals;
  r2d::write_kin_gp_ve(a.out, f, cfg, a.force);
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
  r2d::R2dModel model;
  r2d::R2dDataset ds;
  r2d::R2dFitReport rep;
  double kernel_seconds = 0, experience_seconds = 0;
};

// Kin-GP-VE kernel, then experience with it, then the multi-output GP.
Trained train(const r2d::Config& cfg, const Args& a, const r2d::R2dFitOptions& fo) {
  Trained t;
  const auto t0 = std::chrono::steady_clock::now();
  auto secs = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  auto say = [&](const std::string& s) {
    if (!a.quiet) std::fprintf(stderr, "%s\n", s.c_str());
  };
  say("[stage 1/4] experience and DEM-Kin, for the Kin-GP-VE kernel");
  const auto first = collect(cfg, std::nullopt, a, "experience");
  r2d::KinGpVeLearnOptions lo;
  lo.fit.seed = a.seed;
  r2d::KinGpVeLearnReport krep;
  const r2d::KinGpVeParams kp = r2d::learn_kin_gp_ve(first, lo, &krep);
  t.model.rigid.params = kp;
  t.model.rigid.config_hash = r2d::model_relevant_hash(cfg);
  t.model.rigid.logs = a.logs;
  t.model.rigid.states = krep.states;
  t.model.rigid.pairs = krep.pairs;
  t.model.rigid.residuals = krep.residuals;
  t.kernel_seconds = secs();
  say("[stage 2/4] experience with Kin-GP-VE and curvature features");
  const auto recs = collect(cfg, kp, a, "features");
  t.experience_seconds = secs() - t.kernel_seconds;
  say("[stage 3/4] dataset");
  t.ds = r2d::build_dataset(recs, 0.1);
  char b[200];
  std::snprintf(
      b, sizeof b,
      "[dataset] %lld states, %lld unique inputs, %lld labelled deformed (%.1f %%), %lld without "
      "features",
      t.ds.states, t.ds.unique, t.ds.deformed,
      100.0 * static_cast<double>(t.ds.deformed) / static_cast<double>(std::max(1LL, t.ds.states)),
      t.ds.without_features);
  say(b);
  say("[stage 4/4] multi-output GP (PITC, NLopt)");
  const auto progress = [&](const std::string& s) { say(s); };
  const std::vector<double> floor(t.ds.noise_floor.begin(), t.ds.noise_floor.end());
  t.model.posterior =
      r2d::fit_r2d(t.ds.data, fo, &t.rep, a.quiet ? r2d::FitProgress{} : progress, floor);
  {
    // The deformation link, on the training inputs.
    r2d::gp::PitcEvaluator ev(t.model.posterior);
    const int N = static_cast<int>(t.ds.data.X.rows()), Q = r2d::kR2dOutputs;
    std::vector<double> score(N), label(N), weight(N);
    const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> X = t.ds.data.X;
    double mean[r2d::kR2dOutputs];
    for (int i = 0; i < N; ++i) {
      ev.predict(X.row(i).data(), mean, nullptr);
      score[i] = t.ds.out_mean[Q - 1] + t.ds.out_std[Q - 1] * mean[Q - 1];
      label[i] = t.ds.out_mean[Q - 1] + t.ds.out_std[Q - 1] * t.ds.data.Y(i, Q - 1);
      weight[i] = t.ds.data.count[i];
    }
    const auto ab = r2d::fit_platt(score, label, weight);
    t.model.link_a = ab.first;
    t.model.link_b = ab.second;
  }
  t.model.in_mean = t.ds.in_mean;
  t.model.in_std = t.ds.in_std;
  t.model.out_mean = t.ds.out_mean;
  t.model.out_std = t.ds.out_std;
  t.model.deform_threshold = 0.1;
  t.model.training.logs = a.logs;
  t.model.training.states = t.ds.states;
  t.model.training.unique_inputs = t.ds.unique;
  t.model.training.deformed = t.ds.deformed;
  t.model.training.optimised_on = t.rep.optimised_on;
  t.model.training.lml_per_point = t.rep.lml_per_point;
  t.model.training.fit_seconds = t.rep.seconds;
  t.model.training.restarts = fo.restarts;
  t.model.training.seed = fo.seed;
  return t;
}

int cmd_fit(const Args& a) {
  if (a.out.empty()) usage_error("fit: --out is required");
  r2d::refuse_to_replace(a.out, a.force);
  const r2d::Config cfg = r2d::load_config(a.config);
  const auto t0 = std::chrono::steady_clock::now();
  Trained t = train(cfg, a, a.fit);
  r2d::write_r2d_model(a.out, &t.model, cfg, a.force);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf(
      "model %s: %lld states (%lld unique inputs, %lld deformed), N = %d latent, %d inducing\n",
      t.model.id.c_str(), t.ds.states, t.ds.unique, t.ds.deformed, a.fit.latent,
      static_cast<int>(t.model.posterior.Z.rows()));
  std::printf(
      "fit: lml/point %.4f on %lld inputs, %d evaluations, %.1f s (kernel %.1f s, features %.1f "
      "s); total %.1f s\n",
      t.rep.lml_per_point, t.rep.optimised_on, t.rep.evaluations, t.rep.seconds, t.kernel_seconds,
      t.experience_seconds, secs);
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
  std::printf("model %s (N = %d latent functions, %d inducing inputs) on %s\n", m.id.c_str(),
              m.posterior.params.R, static_cast<int>(m.posterior.Z.rows()), a.logs.front().c_str());
  std::fputs(r2d::format_r2d_eval(e).c_str(), stdout);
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
    logs.push_back({a.logs[i], i < a.onboard_logs.size() ? a.onboard_logs[i] : ""});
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

int cmd_sweep(const Args& a) {
  if (a.eval_log.empty()) usage_error("sweep: --eval-log is required");
  if (a.latent_list.empty()) usage_error("sweep: --latent LIST is required");
  const r2d::Config cfg = r2d::load_config(a.config);
  std::printf("%-3s | %-22s | %-22s | %-7s | %s\n", "N", "roll RMSE rigid [deg]",
              "roll RMSE deform [deg]", "AUC", "fit [s]");
  for (int R : a.latent_list) {
    r2d::R2dFitOptions fo = a.fit;
    fo.latent = R;
    Trained t = train(cfg, a, fo);
    r2d::R2dTte tte(t.model);
    Args ea = a;
    ea.logs = {a.eval_log};
    const auto recs = collect(cfg, t.model.rigid.params, ea, "eval");
    const r2d::R2dEval e = r2d::evaluate_r2d(recs, tte, 0.1);
    std::printf("%-3d | %5.2f (Kin-GP-VE %5.2f) | %5.2f (Kin-GP-VE %5.2f) | %7.3f | %.1f\n", R,
                e.rmse[r2d::kEvR2dTte][0][0], e.rmse[r2d::kEvKinGpVe][0][0],
                e.rmse[r2d::kEvR2dTte][1][0], e.rmse[r2d::kEvKinGpVe][1][0], e.auc, t.rep.seconds);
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
    if (a.command == "report") return cmd_report(a);
    usage_error("unknown command " + a.command);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "r2d-train: %s\n", e.what());
    return 1;
  }
}
