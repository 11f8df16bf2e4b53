// r2d-onboard: the rover-side process. See --help.
#include <cstdio>
#include <cstring>
#include <string>

#include "core/config.hpp"
#include "core/config_keys.hpp"
#include "core/model/kin_gp_ve_file.hpp"
#include "core/model/r2d_model.hpp"
#include "runners.hpp"

namespace {

const char* kUsage =
    "usage: r2d-onboard --config FILE [options]\n"
    "\n"
    "Consumes depth frames, poses and chassis encoders over LCM, validates every\n"
    "message, and publishes status (counts of accepted and rejected messages by\n"
    "reason, stage timings) every onboard.status_period seconds and once more on\n"
    "exit.\n"
    "\n"
    "modes:\n"
    "  (default)            live: subscribe on the LCM URL until SIGINT/SIGTERM\n"
    "  --replay IN.log      replay IN.log in-process (deterministic: log time drives\n"
    "                       the clock) and write the outputs to --out\n"
    "\n"
    "options:\n"
    "  --config FILE        configuration (YAML or JSON), e.g. config/r2d-default.yaml\n"
    "  --lcm-url URL        live mode: LCM URL (default: onboard.lcm_url from config)\n"
    "  --image-lcm-url URL  live mode: depth and colour frames' LCM URL (default:\n"
    "                       onboard.image_lcm_url; empty: the --lcm-url one)\n"
    "  --model DIR          R2D-TTE model directory (default: model.path from config;\n"
    "                       none: rigid predictions only, flagged as such)\n"
    "  --out OUT.log        replay mode: output log (written atomically)\n"
    "  --force              replay mode: replace an existing --out\n"
    "  --quiet              no start-up, rejection or summary messages\n"
    "  --version            the release, and the model file formats it reads\n"
    "  --check-config FILE  list every key FILE lacks (with the default's value and\n"
    "                       comment) or holds that this release does not read, then\n"
    "                       load it; exit 0 only if nothing required is missing,\n"
    "                       nothing is unknown and it loads (no --config needed)\n"
    "  --default-config     print this release's default configuration\n"
    "  -h, --help           this text\n"
    "\n"
    "exit codes: 0 ok, 1 usage, 2 configuration or I/O error,\n"
    "            3 replay input log ended early (corrupt record)\n";

// --check-config: the whole key report, then the loader's own verdict.
int check_config(const std::string& path) {
  try {
    const r2d::ConfigKeyReport r = r2d::compare_config_keys(path);
    std::fputs(r2d::format_config_key_report(r).c_str(), stdout);
    r2d::load_config(path);
    std::printf("%s: loads%s\n", path.c_str(),
                r.complete() ? "" : ", but not as this release's complete configuration");
    return r.complete() ? 0 : 2;
  } catch (const r2d::ConfigError& e) {
    std::printf("config error: %s\n", e.what());
    return 2;
  }
}

int usage_error(const char* msg) {
  std::fprintf(stderr, "r2d-onboard: %s\n(see r2d-onboard --help)\n", msg);
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  std::string config_path, lcm_url, image_lcm_url, replay_in, replay_out, model_dir;
  bool have_model = false;
  bool force = false, quiet = false, have_url = false, have_image_url = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](std::string* dst) {
      if (i + 1 >= argc) return false;
      *dst = argv[++i];
      return true;
    };
    if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      return 0;
    } else if (a == "--version") {
      std::printf("r2d-onboard %s (model directory format %d, Kin-GP-VE kernel file format %d)\n",
                  R2D_VERSION, r2d::kR2dModelFormatVersion, r2d::kKinGpVeFormatVersion);
      return 0;
    } else if (a == "--check-config") {
      std::string path;
      if (!value(&path)) return usage_error("--check-config needs a file");
      return check_config(path);
    } else if (a == "--default-config") {
      std::fputs(r2d::default_config_text().c_str(), stdout);
      return 0;
    } else if (a == "--config") {
      if (!value(&config_path)) return usage_error("--config needs a file");
    } else if (a == "--lcm-url") {
      if (!value(&lcm_url)) return usage_error("--lcm-url needs a URL");
      have_url = true;
    } else if (a == "--image-lcm-url") {
      if (!value(&image_lcm_url)) return usage_error("--image-lcm-url needs a URL");
      have_image_url = true;
    } else if (a == "--model") {
      if (!value(&model_dir)) return usage_error("--model needs a directory");
      have_model = true;
    } else if (a == "--replay") {
      if (!value(&replay_in)) return usage_error("--replay needs a log file");
    } else if (a == "--out") {
      if (!value(&replay_out)) return usage_error("--out needs a file");
    } else if (a == "--force") {
      force = true;
    } else if (a == "--quiet") {
      quiet = true;
    } else {
      return usage_error(("unknown argument '" + a + "'").c_str());
    }
  }
  if (config_path.empty()) return usage_error("--config is required");
  if (!replay_in.empty() && replay_out.empty()) return usage_error("--replay needs --out");
  if (replay_in.empty() && !replay_out.empty()) return usage_error("--out is only for --replay");
  if (!replay_in.empty() && have_url) return usage_error("--lcm-url is only for live mode");
  if (!replay_in.empty() && have_image_url)
    return usage_error("--image-lcm-url is only for live mode");

  r2d::Config cfg;
  try {
    cfg = r2d::load_config(config_path);
  } catch (const r2d::ConfigError& e) {
    std::fprintf(stderr, "r2d-onboard: config error: %s\n", e.what());
    if (e.problem().rfind("missing", 0) == 0)
      std::fprintf(stderr,
                   "r2d-onboard: (r2d-onboard --check-config %s lists every key it lacks, with "
                   "the default's value)\n",
                   config_path.c_str());
    return 2;
  }

  if (!have_model) model_dir = cfg.model_path;
  r2d::R2dModel model;
  const r2d::R2dModel* mp = nullptr;
  if (!model_dir.empty()) {
    try {
      model = r2d::load_r2d_model(model_dir, cfg);
      mp = &model;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "r2d-onboard: model refused: %s\n", e.what());
      return 2;
    }
    if (!quiet)
      std::fprintf(stderr, "r2d-onboard: model %s from %s\n", model.id.c_str(), model_dir.c_str());
  } else if (!quiet) {
    std::fprintf(stderr, "r2d-onboard: no model: rigid predictions only (flagged rigid-only)\n");
  }
  if (!replay_in.empty()) {
    return r2d::run_replay(cfg, r2d::ReplayOptions{replay_in, replay_out, force, quiet, mp});
  }
  return r2d::run_live(
      cfg, r2d::LiveOptions{have_url ? lcm_url : cfg.onboard.lcm_url,
                            have_image_url ? image_lcm_url : cfg.onboard.image_lcm_url, quiet, mp});
}
