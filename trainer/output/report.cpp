#include "output/report.hpp"

#include <algorithm>
#include <climits>
#include <cmath>
#include <map>
#include <r2d/pose_t.hpp>
#include <r2d/traversability_map_t.hpp>
#include <stdexcept>

#include "core/experience/experience_residual.hpp"
#include "core/file_output.hpp"
#include "core/kinematics/rigid_predictor.hpp"
#include "core/rocker_bogie.hpp"
#include "io/log_reader.hpp"
#include "output/planned_paths.hpp"
#include "output/plot.hpp"

namespace r2d {

namespace {

constexpr double kDegPerRad = 180.0 / M_PI;
const char* const kShort[kNumAngles] = {"roll", "pitch", "bogie L", "bogie R"};

std::string stem_of(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  std::string s = slash == std::string::npos ? path : path.substr(slash + 1);
  const size_t dot = s.find('.');
  return dot == std::string::npos ? s : s.substr(0, dot);
}

// Per state, what the figures draw.
struct Track {
  std::vector<double> t;
  std::array<std::vector<double>, kNumAngles> exp, dem, kin, r2d, r2d_lo, r2d_hi;
  std::vector<double> p_deform, label;
};

Track track_of(const std::vector<ExperienceRecord>& recs, R2dTte& tte, double threshold) {
  Track k;
  if (recs.empty()) return k;
  const int64_t t0 = recs.front().utime;
  R2dPrediction p;
  for (const ExperienceRecord& r : recs) {
    if (!r.rigid.dem.valid) continue;
    tte.predict(r.rigid, true, &p);
    if (!p.valid) continue;
    k.t.push_back(static_cast<double>(r.utime - t0) * 1e-6);
    const Angles dem = angles_of(r.rigid.dem);
    for (int a = 0; a < kNumAngles; ++a) {
      k.exp[a].push_back(r.experienced[a] * kDegPerRad);
      k.dem[a].push_back(dem[a] * kDegPerRad);
      k.kin[a].push_back(p.rigid[a] * kDegPerRad);
      k.r2d[a].push_back(p.deform[a] * kDegPerRad);
      k.r2d_lo[a].push_back((p.deform[a] - p.deform_sd[a]) * kDegPerRad);
      k.r2d_hi[a].push_back((p.deform[a] + p.deform_sd[a]) * kDegPerRad);
    }
    k.p_deform.push_back(p.p_deform);
    const bool def = r.has_truth ? deformation_observed(r.truth_rigid, r.truth_deformed, threshold)
                                 : deformation_observed(p.rigid, r.experienced, threshold);
    k.label.push_back(def ? 1.0 : 0.0);
  }
  return k;
}

void prediction_figure(const std::string& path, const std::string& name, const Track& k) {
  std::vector<plot::Panel> panels;
  for (int a = 0; a < kNumAngles; ++a) {
    plot::Panel p;
    p.ylabel = std::string(kAngleNames[a]) + " [deg]";
    p.series.push_back({"experienced", k.exp[a], plot::kBlack, 1, {}, {}});
    p.series.push_back({"Kin-GP-VE (rigid)", k.kin[a], plot::kBlue, 1, {}, {}});
    p.series.push_back({"R2D-TTE +-1 sigma", k.r2d[a], plot::kRed, 1, k.r2d_lo[a], k.r2d_hi[a]});
    panels.push_back(std::move(p));
  }
  plot::line_panels(path, name + ": predicted vs experienced configuration", "time [s]", k.t,
                    panels);
}

void rmse_figure(const std::string& path, const std::string& name, const R2dEval& e) {
  std::vector<std::string> groups;
  std::vector<std::vector<double>> v;
  const char* split[2] = {"rigid", "deform"};
  for (int a = 0; a < kNumAngles; ++a) {
    for (int s = 0; s < kNumSplits; ++s) {
      groups.push_back(std::string(kShort[a]) + " " + split[s]);
      v.push_back({e.rmse[kEvDemKin][s][a], e.rmse[kEvKinGpVe][s][a], e.rmse[kEvR2dTte][s][a]});
    }
  }
  plot::grouped_bars(path, name + ": RMSE against the experienced configuration", "RMSE [deg]",
                     groups, {"DEM-Kin", "Kin-GP-VE", "R2D-TTE"},
                     {plot::kGrey, plot::kBlue, plot::kRed}, v, 1300);
}

void pdeform_figure(const std::string& path, const std::string& name, const Track& k, bool truth) {
  plot::Panel p;
  p.ylabel = "P(deform)";
  p.series.push_back({truth ? "deformed (simulator truth)" : "deformed (paper's label)",
                      k.label,
                      plot::kGrey,
                      1,
                      {},
                      {}});
  p.series.push_back({"P(deform), R2D-TTE", k.p_deform, plot::kRed, 2, {}, {}});
  plot::line_panels(path, name + ": deformation probability", "time [s]", k.t, {p}, 1400, 260);
}

// The latest prediction at each published node, at the heading bin nearest
// the rover's heading when that map was made.
struct Mosaic {
  plot::MapImage roll, pitch, p, verdict;
};

Mosaic mosaic_of(const std::vector<traversability_map_t>& maps, const std::vector<pose_t>& poses) {
  Mosaic out;
  if (maps.empty()) return out;
  const double res = maps.front().resolution;
  long ix0 = LONG_MAX, iy0 = LONG_MAX, ix1 = LONG_MIN, iy1 = LONG_MIN;
  for (const auto& m : maps) {
    const long ox = std::lround(m.origin_x / res), oy = std::lround(m.origin_y / res);
    ix0 = std::min(ix0, ox), iy0 = std::min(iy0, oy);
    ix1 = std::max(ix1, ox + m.cols - 1), iy1 = std::max(iy1, oy + m.rows - 1);
  }
  for (plot::MapImage* im : {&out.roll, &out.pitch, &out.p, &out.verdict}) {
    im->cols = static_cast<int>(ix1 - ix0 + 1);
    im->rows = static_cast<int>(iy1 - iy0 + 1);
    im->x0 = static_cast<double>(ix0) * res;
    im->y0 = static_cast<double>(iy0) * res;
    im->res = res;
    im->value.assign(static_cast<size_t>(im->rows) * im->cols, NAN);
  }
  size_t pi = 0;
  for (const auto& m : maps) {
    while (pi + 1 < poses.size() && poses[pi + 1].utime <= m.utime) ++pi;
    if (poses.empty()) break;
    const pose_t& q = poses[pi];
    const double yaw = attitude_from_quaternion(q.orientation[0], q.orientation[1],
                                                q.orientation[2], q.orientation[3])
                           .yaw;
    const double bin = 2 * M_PI / m.nheadings;
    const long h = ((std::lround(yaw / bin) % m.nheadings) + m.nheadings) % m.nheadings;
    const long ox = std::lround(m.origin_x / res) - ix0, oy = std::lround(m.origin_y / res) - iy0;
    for (int r = 0; r < m.rows; ++r) {
      for (int c = 0; c < m.cols; ++c) {
        const size_t k = (static_cast<size_t>(h) * m.rows + r) * m.cols + c;
        if (m.roll[k] == -32768) continue;
        const size_t o = static_cast<size_t>(oy + r) * out.roll.cols + static_cast<size_t>(ox + c);
        out.roll.value[o] = m.roll[k] * m.angle_scale * kDegPerRad;
        out.pitch.value[o] = m.pitch[k] * m.angle_scale * kDegPerRad;
        out.p.value[o] = m.p_deform[k] / 255.0;
        // Maps from before the hazard layer have no verdicts.
        if (k < m.verdict.size()) out.verdict.value[o] = m.verdict[k];
      }
    }
  }
  return out;
}

// What a map's verdicts were judged on.
std::string bound_label(const traversability_map_t& m) {
  char s[80];
  std::snprintf(s, sizeof s, "bounds at %.0f %%%s", 100.0 * m.bound_confidence,
                m.bounds == traversability_map_t::BOUNDS_NORMAL ? ", normal" : "");
  return s;
}

double robust_extent(const std::vector<double>& v) {
  std::vector<double> a;
  for (double x : v)
    if (std::isfinite(x)) a.push_back(std::fabs(x));
  if (a.empty()) return 1;
  std::nth_element(a.begin(), a.begin() + static_cast<long>(a.size() * 98 / 100), a.end());
  return std::max(a[a.size() * 98 / 100], 0.5);
}

std::string md_table(const R2dEval& e) {
  std::string o;
  char line[400];
  const char* split[2] = {"rigid", "deformable"};
  o += "| ground | angle | DEM-Kin | Kin-GP-VE | R2D-TTE | vs Kin-GP-VE | vs DEM-Kin | 1σ / 2σ "
       "coverage |\n";
  o += "|---|---|---|---|---|---|---|---|\n";
  for (int s = 0; s < kNumSplits; ++s) {
    for (int a = 0; a < kNumAngles; ++a) {
      std::snprintf(
          line, sizeof line,
          "| %s (%lld) | %s | %.2f | %.2f | %.2f | %+.1f %% | %+.1f %% | %.0f %% / %.0f %% |\n",
          split[s], e.states[s], kAngleNames[a], e.rmse[kEvDemKin][s][a], e.rmse[kEvKinGpVe][s][a],
          e.rmse[kEvR2dTte][s][a], 100 * (1 - e.rmse[kEvR2dTte][s][a] / e.rmse[kEvKinGpVe][s][a]),
          100 * (1 - e.rmse[kEvR2dTte][s][a] / e.rmse[kEvDemKin][s][a]), 100 * e.cover1[s][a],
          100 * e.cover2[s][a]);
      o += line;
    }
  }
  return o;
}

}  // namespace

ReportResult write_report(const Config& cfg, const R2dModel& model, const std::string& model_dir,
                          const std::vector<ReportLog>& logs, const std::string& out_dir,
                          bool force, const Progress& progress) {
  ReportResult res;
  std::string md =
      "# r2d report\n\nModel `" + model.id + "` (" + model_dir +
      "): N = " + std::to_string(model.posterior.params.R) + " latent functions, " +
      std::to_string(model.posterior.Z.rows()) + " inducing inputs, trained on " +
      std::to_string(model.training.states) + " states.\n\n" +
      "RMSE in degrees against the configuration the rover experienced (pose roll and pitch, "
      "bogie encoders), split by the simulator's truth (deformable: the deformed and rigid "
      "configurations differ by more than 0.1 rad). The vs columns are R2D-TTE's RMSE reduction "
      "against "
      "each baseline, 100 (1 - RMSE_R2D / RMSE_baseline): positive = R2D-TTE better. The paper's "
      "headline "
      "on its data: roll 55 % (rigid) and 73 % (deformable) against Kin-GP-VE, 61 % and 78 % "
      "against "
      "DEM-Kin.\n";
  write_directory_atomically(out_dir, force, [&](const std::string& tmp) {
    R2dTte tte(model);
    for (size_t i = 0; i < logs.size(); ++i) {
      const std::string name = stem_of(logs[i].log);
      if (progress) progress("report: " + name + ": replaying through the mapper");
      ExperienceStats st;
      const auto recs = collect_experience(cfg, model.rigid.params, logs[i].log,
                                           static_cast<int>(i), ExperienceOptions{}, &st, {});
      const R2dEval e = evaluate_r2d(recs, tte, model.deform_threshold);
      res.evals.push_back(e);
      const Track k = track_of(recs, tte, model.deform_threshold);
      std::vector<std::string> figs = {name + "-prediction.png", name + "-rmse.png",
                                       name + "-pdeform.png"};
      prediction_figure(tmp + "/" + figs[0], name, k);
      rmse_figure(tmp + "/" + figs[1], name, e);
      pdeform_figure(tmp + "/" + figs[2], name, k, e.split_by_truth);
      md += "\n## " + name + " (`" + logs[i].log + "`)\n\n" + md_table(e);
      char line[300];
      std::snprintf(
          line, sizeof line,
          "\nP(deform): AUC %.3f, Brier %.4f against the paper's label; AUC %.3f, Brier %.4f "
          "against "
          "the simulator's truth. %lld states without a prediction (ground not yet seen).\n\n",
          e.auc, e.brier, e.auc_truth, e.brier_truth, e.without_prediction);
      md += line;
      md += "![prediction](" + figs[0] + ")\n\n![RMSE](" + figs[1] + ")\n\n![P(deform)](" +
            figs[2] + ")\n";
      if (!logs[i].onboard_log.empty()) {
        if (progress) progress("report: " + name + ": maps from " + logs[i].onboard_log);
        const auto maps =
            read_channel<traversability_map_t>(logs[i].onboard_log, cfg.channels.traversability);
        const auto poses = read_channel<pose_t>(logs[i].log, cfg.channels.pose);
        if (maps.empty())
          throw std::runtime_error(logs[i].onboard_log + ": no traversability maps");
        const Mosaic m = mosaic_of(maps, poses);
        std::vector<std::array<double, 2>> path;
        for (const auto& q : poses) path.push_back({q.position[0], q.position[1]});
        const double er = robust_extent(m.roll.value), ep = robust_extent(m.pitch.value);
        const std::string src =
            maps.back().source == traversability_map_t::SOURCE_R2D ? "R2D-TTE" : "rigid only";
        plot::colour_map(tmp + "/" + name + "-map-roll.png",
                         name + ": predicted roll (" + src + ")", "deg", m.roll, -er, er, path);
        plot::colour_map(tmp + "/" + name + "-map-pitch.png",
                         name + ": predicted pitch (" + src + ")", "deg", m.pitch, -ep, ep, path);
        plot::colour_map(tmp + "/" + name + "-map-pdeform.png", name + ": P(deform)", "P", m.p, 0,
                         1, path);
        for (const char* f : {"-map-roll.png", "-map-pitch.png", "-map-pdeform.png"})
          figs.push_back(name + f);
        // The hazard layer, with what a planner made of it.
        std::vector<PlannedPath> plans;
        if (!logs[i].plans.empty()) plans = read_planned_paths(logs[i].plans);
        std::vector<std::vector<std::array<double, 2>>> planned;
        size_t planned_poses = 0;
        for (const PlannedPath& pp : plans) {
          planned.emplace_back();
          for (const auto& q : pp.poses) planned.back().push_back({q[0], q[1]});
          planned_poses += pp.poses.size();
        }
        plot::category_map(
            tmp + "/" + name + "-map-hazard.png",
            name + ": verdicts (" + src + ", " + bound_label(maps.back()) + ")", m.verdict,
            {{"safe", plot::kGreen}, {"unsafe", plot::kRed}, {"unknown", plot::kGrey}}, path,
            planned);
        figs.push_back(name + "-map-hazard.png");
        std::snprintf(
            line, sizeof line,
            "\nFrom r2d-onboard's replay (`%s`, %zu traversability maps, model %s): the latest "
            "prediction at each published node, at the heading bin nearest the rover's "
            "heading.\n\n",
            logs[i].onboard_log.c_str(), maps.size(), maps.back().model_id.c_str());
        md += line;
        md += "![roll](" + name + "-map-roll.png) ![pitch](" + name +
              "-map-pitch.png) ![P(deform)](" + name + "-map-pdeform.png)\n";
        std::snprintf(line, sizeof line,
                      "\nThe hazard layer: each node's latest verdict against the configured "
                      "limits on its bounds, the rover's path in black%s.\n\n",
                      logs[i].plans.empty() ? "" : ", a planner's paths in blue");
        md += line;
        if (!logs[i].plans.empty())
          md += "Planned paths: " + std::to_string(plans.size()) + " (" +
                std::to_string(planned_poses) + " poses) from `" + logs[i].plans +
                "`, planned live on r2d-onboard's maps of the same log.\n\n";
        md += "![hazard](" + name + "-map-hazard.png)\n";
      }
      res.files.insert(res.files.end(), figs.begin(), figs.end());
    }
    write_file_atomically(tmp + "/report.md", md, true);
    res.files.push_back("report.md");
  });
  return res;
}

}  // namespace r2d
