// r2d-train: the ground station's offline trainer.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "core/config.hpp"
#include "core/file_output.hpp"
#include "core/model/kin_gp_ve_file.hpp"
#include "experience.hpp"
#include "kernel_learning.hpp"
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
    "\n"
    "common options:\n"
    "  --stride N     use every N-th pose (default 1)\n"
    "  --seed N       seed of the optimiser's restarts (default 1)\n"
    "  --no-freeze    let depth seen after the wheels passed reach predictions\n"
    "                 (only to measure what freezing the tracks changes)\n"
    "  --quiet        no progress\n"
    "\n"
    "Every log is replayed in-process through the rover's own mapper; each\n"
    "state's prediction uses only depth seen before the wheels got there.\n";

struct Args {
  std::string command, config, out, kernel;
  std::vector<std::string> logs;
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
    } else if (o == "--config") {
      a.config = value();
    } else if (o == "--out") {
      a.out = value();
    } else if (o == "--kernel") {
      a.kernel = value();
    } else if (o == "--stride") {
      a.stride = std::atoi(value().c_str());
      if (a.stride < 1) usage_error("--stride must be >= 1");
    } else if (o == "--seed") {
      a.seed = static_cast<unsigned>(std::strtoul(value().c_str(), nullptr, 10));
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

}  // namespace

int main(int argc, char** argv) {
  const Args a = parse(argc, argv);
  try {
    if (a.command == "kernel") return cmd_kernel(a);
    if (a.command == "rigid-eval") return cmd_rigid_eval(a);
    usage_error("unknown command " + a.command);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "r2d-train: %s\n", e.what());
    return 1;
  }
}
