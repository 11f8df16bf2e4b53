// r2d-logtool: make and inspect r2d LCM logs. See --help.

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <r2d/chassis_t.hpp>
#include <r2d/color_frame_t.hpp>
#include <r2d/depth_frame_t.hpp>
#include <r2d/elevation_map_t.hpp>
#include <r2d/pose_t.hpp>
#include <r2d/sim_truth_t.hpp>
#include <r2d/status_t.hpp>
#include <string>

#include "color_separability.hpp"
#include "core/config.hpp"
#include "core/mapping/frame_aligner.hpp"
#include "core/model/r2d_model.hpp"
#include "hazard_check.hpp"
#include "io/log_reader.hpp"
#include "io/status_report.hpp"
#include "map_accuracy.hpp"
#include "map_export.hpp"
#include "map_score.hpp"
#include "synth_log.hpp"

namespace {

const char* kUsage =
    "usage: r2d-logtool synth   --config FILE --out LOG [--duration S] [--seed N]\n"
    "                           [--png] [--color] [--faults] [--force]\n"
    "       r2d-logtool summary --config FILE LOG\n"
    "       r2d-logtool map-accuracy --config FILE LOG\n"
    "       r2d-logtool color-separability --config FILE LOG\n"
    "       r2d-logtool score-maps --config FILE --truth SIM.LOG ONBOARD.LOG\n"
    "       r2d-logtool hazard-check --config FILE [--model DIR] [--horizon M] SIM.LOG\n"
    "       r2d-logtool export --config FILE LOG [--octomap F.bt] [--png F.png]\n"
    "                          [--mesh F.ply|F.obj|F.stl] [--color-png F.png] [--force]\n"
    "\n"
    "synth    write a deterministic input log: the rover drives straight over flat\n"
    "         ground at 0.2 m/s; depth at camera.rate, pose and chassis at 50 Hz.\n"
    "         --png compresses frames; --color adds the colour frame registered to\n"
    "         each depth frame (channels.color; the ground in 0.5 m tiles of two tones);\n"
    "         --faults appends five malformed\n"
    "         messages (garbage on each input channel, a NaN pose, a chassis\n"
    "         sample older than the last). Refuses to replace LOG without --force.\n"
    "summary  count the events per channel, check each r2d message decodes, and\n"
    "         print the last status report found; exit 3 if a record is damaged\n"
    "         or the log ends inside one.\n"
    "map-accuracy  replay a simulated LOG through the elevation mapper and score\n"
    "         it against LOG.before.r2dterrain once per second: RMSE of known\n"
    "         cells ahead in view that the wheels have not reached, by range from\n"
    "         the camera, over rigid ground and over all ground, with coverage;\n"
    "         and within 3 m, bias and RMSE by material, at rock edges and at the\n"
    "         edges of what the camera could not see.\n"
    "color-separability  replay a simulated LOG with colour through the mapper and\n"
    "         say how well colour alone tells its materials apart: a per-cell\n"
    "         Gaussian classifier (chromaticity, normalised intensity, texture) fitted\n"
    "         on half the ground (1 m checkerboard) and tested on the other half;\n"
    "         confusion, accuracy, balanced accuracy, loose sand against the rest.\n"
    "score-maps  r2d-onboard's published maps against the simulator's truth:\n"
    "         for each true state, the latest map resting on an earlier pose, at\n"
    "         the node nearest it - RMSE per angle and the share within the map's\n"
    "         1 sigma, on rigid and on deformable ground; the maps' age.\n"
    "hazard-check  replay a simulated LOG through the onboard process and, after\n"
    "         each refresh, ask about the poses the rover will truly drive over the\n"
    "         next --horizon metres (default 4): the predicted tip-over margin\n"
    "         against the truth's when the wheels get there, by distance ahead;\n"
    "         verdicts against the limits the truth broke; how far ahead the first\n"
    "         limit broken was called unsafe. --model: R2D-TTE (default: none,\n"
    "         rigid predictions only).\n"
    "export   replay LOG through the onboard mapper and write the traverse as an\n"
    "         OctoMap (octovis), a colour-mapped elevation PNG with scale bars, and\n"
    "         a mesh (assimp, format by extension) for MeshLab or Blender.\n";

int fail(const std::string& msg) {
  std::fprintf(stderr, "r2d-logtool: %s\n", msg.c_str());
  return 2;
}

// Decodes a payload as T; true if it is a well-formed T.
template <typename T>
bool decodes_as(const r2d::LogEvent& ev) {
  T m;
  return m.decode(ev.data, 0, static_cast<int>(ev.size)) == static_cast<int>(ev.size);
}

int summary(const r2d::Config& cfg, const std::string& path) {
  std::unique_ptr<r2d::LogReader> reader;
  try {
    reader = std::make_unique<r2d::LogReader>(path);
  } catch (const std::runtime_error& e) {
    return fail(e.what());
  }
  r2d::LogReader& in = *reader;
  struct Count {
    long long events = 0, bad = 0;
    int64_t first = 0, last = 0;
  };
  std::map<std::string, Count> per_channel;
  r2d::status_t last_status;
  bool have_status = false;
  r2d::LogEvent ev;
  while (in.next(&ev)) {
    const std::string ch(ev.channel);
    Count& c = per_channel[ch];
    if (c.events++ == 0) c.first = ev.timestamp;
    c.last = ev.timestamp;
    bool ok = true;
    if (ch == cfg.channels.depth) ok = decodes_as<r2d::depth_frame_t>(ev);
    if (!cfg.channels.color.empty() && ch == cfg.channels.color)
      ok = decodes_as<r2d::color_frame_t>(ev);
    if (ch == cfg.channels.pose) ok = decodes_as<r2d::pose_t>(ev);
    if (ch == cfg.channels.chassis) ok = decodes_as<r2d::chassis_t>(ev);
    if (ch == cfg.channels.elevation) ok = decodes_as<r2d::elevation_map_t>(ev);
    if (ch == cfg.channels.truth) ok = decodes_as<r2d::sim_truth_t>(ev);
    if (ch == cfg.channels.status) {
      r2d::status_t s;
      ok = s.decode(ev.data, 0, static_cast<int>(ev.size)) == static_cast<int>(ev.size);
      if (ok) {
        last_status = s;
        have_status = true;
      }
    }
    if (!ok) ++c.bad;
  }
  std::printf("%s\n%-22s %8s %10s %10s\n", path.c_str(), "channel", "events", "undecodable",
              "span [s]");
  for (const auto& [name, c] : per_channel) {
    std::printf("%-22s %8lld %10lld %10.2f\n", name.c_str(), c.events, c.bad,
                static_cast<double>(c.last - c.first) * 1e-6);
  }
  if (have_status) {
    std::printf("\nlast status report (%s):\n", last_status.shutting_down ? "final" : "periodic");
    r2d::print_status_table(last_status, stdout);
  }
  if (in.skipped_bytes() > 0)
    std::printf("\ndamaged: %lld bytes between records skipped\n",
                static_cast<long long>(in.skipped_bytes()));
  if (in.ended_early()) std::printf("\nended early: %s\n", in.error().c_str());
  return in.ended_early() || in.skipped_bytes() > 0 ? 3 : 0;
}

double deg(double rad) { return rad * 180 / M_PI; }

int hazard_check(const r2d::Config& cfg, const std::string& model_dir, const std::string& log,
                 const r2d::HazardCheckOptions& opt) {
  r2d::R2dModel model;
  const r2d::R2dModel* mp = nullptr;
  try {
    if (!model_dir.empty()) {
      model = r2d::load_r2d_model(model_dir, cfg);
      mp = &model;
    }
    const r2d::HazardCheck h = r2d::check_hazards(cfg, mp, log, opt);
    std::printf(
        "%s: %lld truth states over %.2f m, %s; %lld refreshes, %lld answers about the path "
        "ahead (%lld queries unanswered)\n",
        log.c_str(), h.truth_states, h.path_length,
        mp ? ("model " + model.id).c_str() : "rigid predictions only", h.refreshes, h.answers,
        h.queries_refused);
    std::printf(
        "the truth: worst tip-over margin %.1f deg; %lld states broke a limit (tilt %lld, bogie "
        "left %lld, right %lld, rocker %lld, tip-over margin %lld)\n",
        deg(h.worst_truth_margin), h.broken_states, h.broken_by[0], h.broken_by[1], h.broken_by[2],
        h.broken_by[3], h.broken_by[4]);
    std::printf("%-9s %8s %7s %14s %10s %10s %12s %16s %18s\n", "ahead [m]", "answers", "known",
                "margin RMSE", "bias", "mean sd", "below lower", "safe / broken", "unsafe / held");
    for (int b = 0; b < r2d::HazardCheck::kBins; ++b) {
      const r2d::HazardCheck::Bin& n = h.bins[static_cast<size_t>(b)];
      std::printf(
          "%d - %-5s %8lld %7lld %10.2f deg %6.2f deg %6.2f deg %11.1f%% %8lld / %-7lld %9lld / "
          "%lld\n",
          b, b + 1 < r2d::HazardCheck::kBins ? std::to_string(b + 1).c_str() : "", n.answers,
          n.known, deg(n.margin_rmse), deg(n.margin_bias), deg(n.margin_sd), 100 * n.below_lower,
          n.safe_on_broken, n.truth_broken, n.unsafe_on_held, n.truth_held);
    }
    std::printf(
        "%-9s   angles against the truth, RMSE (bias) {mean sigma} [deg] <%% outside the "
        "bound>: roll, pitch, bogie left, right\n",
        "ahead [m]");
    for (int b = 0; b < r2d::HazardCheck::kBins; ++b) {
      const r2d::HazardCheck::Bin& n = h.bins[static_cast<size_t>(b)];
      std::printf("%d - %-5s", b,
                  b + 1 < r2d::HazardCheck::kBins ? std::to_string(b + 1).c_str() : "");
      for (int q = 0; q < 4; ++q)
        std::printf("   %5.2f (%+5.2f) {%5.2f} <%4.1f>", deg(n.angle_rmse[static_cast<size_t>(q)]),
                    deg(n.angle_bias[static_cast<size_t>(q)]),
                    deg(n.angle_sd[static_cast<size_t>(q)]),
                    100 * n.outside_bound[static_cast<size_t>(q)]);
      std::printf("\n");
    }
    if (h.first_broken < 0) {
      std::printf("no limit broken on the path\n");
    } else {
      std::printf(
          "first limit broken %.2f m along the path: the stretch there (0.25 m) first called "
          "unsafe %.2f m ahead, unsafe in "
          "every refresh from %.2f m ahead (%lld answers about it); over every state that broke a "
          "limit: %lld answers safe, the first unsafe answer a median %.2f m ahead\n",
          h.first_broken_at, h.first_unsafe_ahead, h.always_unsafe_ahead, h.answers_on_first,
          h.safe_on_broken, h.median_first_unsafe_ahead);
    }
  } catch (const std::exception& e) {
    return fail(e.what());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || !std::strcmp(argv[1], "-h") || !std::strcmp(argv[1], "--help")) {
    std::fputs(kUsage, argc < 2 ? stderr : stdout);
    return argc < 2 ? 1 : 0;
  }
  const std::string cmd = argv[1];
  std::string config_path, out, positional, truth, model_dir;
  r2d::HazardCheckOptions hz;
  r2d::ExportOptions ex;
  r2d::SynthOptions opt;
  bool force = false;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--config" && has_value) {
      config_path = argv[++i];
    } else if (a == "--out" && has_value) {
      out = argv[++i];
    } else if (a == "--duration" && has_value) {
      opt.duration_s = std::atof(argv[++i]);
    } else if (a == "--seed" && has_value) {
      opt.seed = std::strtoull(argv[++i], nullptr, 10);
    } else if (a == "--png" && cmd == "export" && has_value) {
      ex.png = argv[++i];
    } else if (a == "--color-png" && has_value) {
      ex.color_png = argv[++i];
    } else if (a == "--octomap" && has_value) {
      ex.octomap = argv[++i];
    } else if (a == "--mesh" && has_value) {
      ex.mesh = argv[++i];
    } else if (a == "--model" && has_value) {
      model_dir = argv[++i];
    } else if (a == "--horizon" && has_value) {
      hz.horizon = std::atof(argv[++i]);
    } else if (a == "--truth" && i + 1 < argc) {
      truth = argv[++i];
    } else if (a == "--png") {
      opt.png = true;
    } else if (a == "--color") {
      opt.color = true;
    } else if (a == "--faults") {
      opt.inject_faults = true;
    } else if (a == "--force") {
      force = true;
    } else if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      return 0;
    } else if (a[0] != '-' && positional.empty()) {
      positional = a;
    } else {
      std::fprintf(stderr, "r2d-logtool: bad argument '%s'\n%s", a.c_str(), kUsage);
      return 1;
    }
  }
  if (config_path.empty()) return fail("--config is required");
  r2d::Config cfg;
  try {
    cfg = r2d::load_config(config_path);
  } catch (const r2d::ConfigError& e) {
    return fail(std::string("config error: ") + e.what());
  }

  if (cmd == "synth") {
    if (out.empty()) return fail("synth needs --out");
    if (!(opt.duration_s > 0 && opt.duration_s <= 3600))
      return fail("--duration must be in (0, 3600]");
    if (opt.color && cfg.channels.color.empty()) return fail("--color needs channels.color");
    try {
      const r2d::SynthCounts n = r2d::write_synthetic_log(cfg, opt, out, force);
      std::printf(
          "wrote %s: %lld depth (%s), %lld colour, %lld pose, %lld chassis, %lld malformed\n",
          out.c_str(), n.depth, opt.png ? "png" : "raw", n.color, n.pose, n.chassis, n.faults);
    } catch (const std::exception& e) {
      return fail(e.what());
    }
    return 0;
  }
  if (cmd == "export") {
    if (positional.empty()) return fail("export needs a log file");
    if (ex.octomap.empty() && ex.png.empty() && ex.mesh.empty() && ex.color_png.empty())
      return fail("export needs --octomap, --png, --mesh or --color-png");
    ex.force = force;
    try {
      const r2d::ExportReport r = r2d::export_map(cfg, positional, ex);
      std::printf("%lld frames mapped, %zu cells in the traverse mosaic\n", r.frames,
                  r.mosaic_cells);
      if (!ex.octomap.empty()) {
        std::printf("octomap %s: %zu nodes from %lld frames\n", ex.octomap.c_str(), r.octomap_nodes,
                    r.octomap_frames);
      }
      if (!ex.png.empty()) {
        std::printf("png %s: %d x %d px, heights %.2f .. %.2f m\n", ex.png.c_str(), r.png_width,
                    r.png_height, r.min_height, r.max_height);
      }
      if (!ex.mesh.empty()) {
        std::printf("mesh %s: %zu vertices, %zu triangles\n", ex.mesh.c_str(), r.mesh_vertices,
                    r.mesh_faces);
      }
      if (!ex.color_png.empty())
        std::printf("colour png %s: %zu cells with a colour\n", ex.color_png.c_str(),
                    r.color_cells);
    } catch (const std::exception& e) {
      return fail(e.what());
    }
    return 0;
  }
  if (cmd == "color-separability") {
    if (positional.empty()) return fail("color-separability needs a log file");
    try {
      using S = r2d::ColorSeparability;
      const S a = r2d::evaluate_color_separability(cfg, positional);
      long long n = 0;
      for (long long c : a.cells) n += c;
      std::printf("%s: %lld labelled cells from %lld snapshots (%lld of mixed ground left out)\n",
                  positional.c_str(), n, a.snapshots, a.cells_mixed);
      std::printf("%-13s %7s", "truth", "cells");
      for (int f = 0; f < S::kFeatures; ++f) std::printf(" %16s", S::feature_name(f));
      std::printf("   predicted as:");
      for (int p = 0; p < S::kClasses; ++p) std::printf(" %12s", S::class_name(p));
      std::printf("\n");
      for (int t = 0; t < S::kClasses; ++t) {
        std::printf("%-13s %7lld", S::class_name(t), a.cells[static_cast<size_t>(t)]);
        for (int f = 0; f < S::kFeatures; ++f)
          std::printf(" %7.3f +- %5.3f", a.mean[static_cast<size_t>(t)][static_cast<size_t>(f)],
                      a.sd[static_cast<size_t>(t)][static_cast<size_t>(f)]);
        long long row = 0;
        for (long long v : a.confusion[static_cast<size_t>(t)]) row += v;
        std::printf("                ");
        for (int p = 0; p < S::kClasses; ++p)
          std::printf(" %11.1f%%",
                      row ? 100.0 *
                                static_cast<double>(
                                    a.confusion[static_cast<size_t>(t)][static_cast<size_t>(p)]) /
                                static_cast<double>(row)
                          : 0.0);
        std::printf("\n");
      }
      std::printf(
          "accuracy %.1f%%, balanced accuracy %.1f%% (4 classes); loose sand against the rest: "
          "balanced accuracy %.1f%%\n",
          a.accuracy * 100, a.balanced_accuracy * 100, a.sand_balanced_accuracy * 100);
    } catch (const std::exception& e) {
      return fail(e.what());
    }
    return 0;
  }
  if (cmd == "map-accuracy") {
    if (positional.empty()) return fail("map-accuracy needs a log file");
    try {
      const r2d::MapAccuracy a = r2d::evaluate_map_accuracy(cfg, positional);
      std::printf("%s: %lld snapshots\n%-12s %12s %10s %12s %10s %10s %10s %10s %10s\n",
                  positional.c_str(), a.snapshots, "range [m]", "rigid RMSE", "coverage",
                  "all RMSE", "all bias", "all shape", "cell sd", "in 1/2 sd", "cells");
      for (int b = 0; b < r2d::MapAccuracy::kBands; ++b) {
        std::printf(
            "%4.1f - %-5.1f %9.2f cm %9.1f%% %9.2f cm %7.2f cm %7.2f cm %7.2f cm %4.0f/%3.0f%% "
            "%10lld\n",
            r2d::MapAccuracy::kEdges[b], r2d::MapAccuracy::kEdges[b + 1], a.rms_rigid[b] * 100,
            a.coverage[b] * 100, a.rms_all[b] * 100, a.bias_all[b] * 100, a.shape_all[b] * 100,
            a.sd_rms[b] * 100, a.within_1sd[b] * 100, a.within_2sd[b] * 100, a.cells_all[b]);
      }
      std::printf("rigid ground 0.5-3 m: RMSE %.2f cm, coverage %.1f%%\n", a.rms_rigid_05_3 * 100,
                  a.coverage_05_3 * 100);
      std::printf("0.5-3 m by cell: %-14s %10s %10s %10s\n", "", "bias", "RMSE", "cells");
      for (int k = 0; k < r2d::MapAccuracy::kClasses; ++k)
        std::printf("                 %-14s %7.2f cm %7.2f cm %10lld\n",
                    r2d::MapAccuracy::class_name(k), a.bias[k] * 100, a.rms[k] * 100, a.cells[k]);
      std::printf("registration: %lld frames tried", a.frames_tried);
      for (int v = 0; v < r2d::kAlignVerdicts; ++v)
        std::printf(", %s %lld", r2d::align_verdict_name(static_cast<r2d::AlignVerdict>(v)),
                    a.frames_by_verdict[static_cast<size_t>(v)]);
      if (a.frames_scored > 0) {
        std::printf(
            "\n  camera error from the pose, RMS over %lld frames: height %.2f cm, tilt x %.3f "
            "deg, "
            "tilt y %.3f deg; ground 1.5 m ahead %.2f cm\n"
            "  left after registration:                      height %.2f cm, tilt x %.3f deg, "
            "tilt y %.3f deg; ground 1.5 m ahead %.2f cm\n",
            a.frames_scored, a.offset_true_rms[0] * 100, a.offset_true_rms[1] * 180 / M_PI,
            a.offset_true_rms[2] * 180 / M_PI, a.offset_true_rms[3] * 100,
            a.offset_left_rms[0] * 100, a.offset_left_rms[1] * 180 / M_PI,
            a.offset_left_rms[2] * 180 / M_PI, a.offset_left_rms[3] * 100);
      } else {
        std::printf("\n");
      }
    } catch (const std::exception& e) {
      return fail(e.what());
    }
    return 0;
  }
  if (cmd == "score-maps") {
    if (positional.empty() || truth.empty()) return fail("score-maps needs --truth and a log file");
    try {
      const r2d::MapScore m = r2d::score_maps(cfg, positional, truth);
      std::printf("%s: %lld maps, age mean %.3f s, max %.3f s, %lld refreshes skipped\n",
                  positional.c_str(), m.maps, m.age_mean, m.age_max, m.refreshes_skipped);
      const char* names[4] = {"roll", "pitch", "bogie_left", "bogie_right"};
      for (int g = 0; g < 2; ++g) {
        std::printf("%s ground, %lld states: RMSE [deg] (within 1 sigma)\n",
                    g ? "deformable" : "rigid", m.states[g]);
        for (int a = 0; a < 4; ++a)
          std::printf("  %-12s %6.3f  (%5.1f%%)\n", names[a], m.rmse[g][a] * 180 / M_PI,
                      100 * m.within_1sd[g][a]);
      }
    } catch (const std::exception& e) {
      return fail(e.what());
    }
    return 0;
  }
  if (cmd == "hazard-check") {
    if (positional.empty()) return fail("hazard-check needs a log file");
    if (!(hz.horizon > 0 && hz.horizon <= 20)) return fail("--horizon must be in (0, 20] m");
    return hazard_check(cfg, model_dir, positional, hz);
  }
  if (cmd == "summary") {
    if (positional.empty()) return fail("summary needs a log file");
    return summary(cfg, positional);
  }
  std::fprintf(stderr, "r2d-logtool: unknown command '%s'\n%s", cmd.c_str(), kUsage);
  return 1;
}
