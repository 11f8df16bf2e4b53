// The study's outputs: study.md (tables and figures), study.csv (every
// score cell), deform.csv and reliability.csv, study.yaml (the record).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <functional>
#include <sstream>

#include "core/file_output.hpp"
#include "core/model/kin_gp_ve_file.hpp"
#include "output/plot.hpp"
#include "study/study_result.hpp"

namespace r2d {

namespace {

const char* const kShort[kNumAngles] = {"roll", "pitch", "bogie L", "bogie R"};

std::string f2(double v, const char* fmt = "%.2f") {
  if (!std::isfinite(v)) return "–";
  char b[48];
  std::snprintf(b, sizeof b, fmt, v);
  return b;
}

std::string ci(const Interval& i, const char* fmt = "%.2f") {
  if (!std::isfinite(i.value)) return "–";
  return f2(i.value, fmt) + " [" + f2(i.lo, fmt) + ", " + f2(i.hi, fmt) + "]";
}

std::string pct(double v) { return std::isfinite(v) ? f2(100 * v, "%.0f") + " %" : "–"; }

// The log's file name without its directory and a ".log" ending.
std::string stem_of(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  std::string s = slash == std::string::npos ? path : path.substr(slash + 1);
  if (s.size() > 4 && s.compare(s.size() - 4, 4, ".log") == 0) s.resize(s.size() - 4);
  return s;
}

// Distinct file stems for the logs (a suffix where two share one).
std::vector<std::string> stems(const std::vector<std::string>& logs) {
  std::vector<std::string> out;
  for (size_t i = 0; i < logs.size(); ++i) {
    std::string s = stem_of(logs[i]);
    if (std::count(out.begin(), out.end(), s) > 0) s += "-" + std::to_string(i + 1);
    out.push_back(s);
  }
  return out;
}

const DeformScore* find_deform(const LogScore& s, const std::string& m, bool truth) {
  for (const DeformScore& d : s.deform)
    if (d.method == m && d.against_truth == truth) return &d;
  return nullptr;
}

// The criteria of the study issue, checked on the reference row.
struct Criteria {
  std::vector<std::string> harm, calibration, deform;
  long long harm_checked = 0, cal_checked = 0;
  double worst_ratio = 0, worst_hi = 0;
  double cover1_lo = 1, cover1_hi = 0, cover2_lo = 1, cover2_hi = 0;
};

constexpr size_t kMinBlocks = 3;  // fewer and a split's interval says nothing

Criteria check(const StudyResult& r, const std::string& method) {
  Criteria c;
  for (const LogScore& s : r.scores) {
    for (const ScoreCell& x : s.cells) {
      if (x.method != method || x.target != Target::kExperienced || x.family == 0) continue;
      if (x.blocks < kMinBlocks) continue;
      const std::string where =
          stem_of(s.log) + " " + split_name(x.family, x.split) + " " + kShort[x.angle];
      ++c.harm_checked;
      c.worst_ratio = std::max(c.worst_ratio, x.vs_kin.value);
      c.worst_hi = std::max(c.worst_hi, x.vs_kin.hi);
      if (x.vs_kin.value > 1.02 || x.vs_kin.hi > 1.05) c.harm.push_back(where + " " + ci(x.vs_kin));
      ++c.cal_checked;
      c.cover1_lo = std::min(c.cover1_lo, x.cover1);
      c.cover1_hi = std::max(c.cover1_hi, x.cover1);
      c.cover2_lo = std::min(c.cover2_lo, x.cover2);
      c.cover2_hi = std::max(c.cover2_hi, x.cover2);
      if (x.cover1 < 0.62 || x.cover1 > 0.74 || x.cover2 < 0.92 || x.cover2 > 0.98)
        c.calibration.push_back(where + " " + pct(x.cover1) + " / " + pct(x.cover2));
    }
    const DeformScore* d = find_deform(s, method, true);
    if (d) {
      if (!(d->auc.value >= 0.8))
        c.deform.push_back(stem_of(s.log) + " AUC " + ci(d->auc, "%.3f") + " < 0.80");
      if (!(d->brier < d->brier_base))
        c.deform.push_back(stem_of(s.log) + " Brier " + f2(d->brier, "%.4f") +
                           " not below the base rate's " + f2(d->brier_base, "%.4f"));
    }
  }
  return c;
}

// The reference learner against the reference row, per log x split (all
// states, rigid, deformable) x angle: wherever the trees gain >= 10 %,
// the share of that gain `paper` takes (>= 0.70 asked); wherever they
// harm, whether `paper` stays <= 1.02.
void reference_learner_section(const StudyResult& r, const std::vector<std::string>& st,
                               std::ostringstream& md) {
  const Target exp = Target::kExperienced;
  bool any = false;
  for (const StudyRowResult& rr : r.rows) any |= rr.row.name == "trees";
  if (!any) return;
  md << "- **Reference learner** (`trees`: gradient-boosted trees on the same rows, inputs and "
        "folds; rounds chosen on the held-out folds, 0 = a constant): wherever `trees` gains >= "
        "10 % on an angle and split, `paper` should take >= 70 % of that gain; wherever `trees` "
        "harms (> 1.02), `paper` should stay <= 1.02.\n\n"
     << "| log | split | angle | trees / Kin-GP-VE | paper / Kin-GP-VE | share of the trees' gain "
        "taken | verdict |\n|---|---|---|---|---|---|---|\n";
  int checked = 0, failed = 0;
  for (size_t li = 0; li < r.scores.size(); ++li) {
    const LogScore& s = r.scores[li];
    for (int fam = 0; fam < 2; ++fam) {
      for (int sp = 0; sp < (fam == 0 ? 1 : 2); ++sp) {
        for (int a = 0; a < kNumAngles; ++a) {
          const ScoreCell* t = find_cell(s, "trees", fam, sp, a, exp);
          const ScoreCell* p = find_cell(s, "paper", fam, sp, a, exp);
          if (!t || !p || t->blocks < kMinBlocks) continue;
          const double tg = 1 - t->vs_kin.value, pg = 1 - p->vs_kin.value;
          std::string share = "–", verdict = "–";
          if (tg >= 0.10) {
            share = f2(pg / tg, "%.2f");
            verdict = pg / tg >= 0.70 ? "met" : "**not met**";
          } else if (t->vs_kin.value > 1.02) {
            verdict = p->vs_kin.value <= 1.02 ? "met (trees harm)" : "**not met** (trees harm)";
          }
          if (verdict != "–") {
            ++checked;
            failed += verdict.find("not met") != std::string::npos;
          }
          md << "| " << st[li] << " | " << (fam == 0 ? std::string("all") : split_name(fam, sp))
             << " | " << kShort[a] << " | " << ci(t->vs_kin, "%.3f") << " | "
             << ci(p->vs_kin, "%.3f") << " | " << share << " | " << verdict << " |\n";
        }
      }
    }
  }
  md << "\n  " << checked << " cells where the trees gain >= 10 % or harm; "
     << (checked == 0  ? std::string("nothing to check")
         : failed == 0 ? std::string("**met** in all")
                       : "not met in " + std::to_string(failed))
     << ".\n";
}

// A planted signal: how much of it each row recovered (bogie), and that
// nothing else moved (every unplanted angle, or every angle under noise).
void planted_section(const StudyResult& r, const std::vector<std::string>& st,
                     std::ostringstream& md) {
  const PlantSpec& ps = r.planted.spec;
  if (ps.kind == PlantKind::kNone) return;
  const Target exp = Target::kExperienced;
  md << "\n## Planted signal (`--plant " << plant_name(ps) << "`)\n\n";
  if (ps.kind == PlantKind::kBogie) {
    md << "Added to the left bogie of every training and held-out state: g = "
       << f2(r.planted.gain * 180 / M_PI, "%.3g") << " deg x clamp((pitch - "
       << f2(r.planted.pitch_median * 180 / M_PI, "%.3g") << " deg) / "
       << f2(r.planted.pitch_mad * 180 / M_PI, "%.3g") << " deg, 0, 1) x tanh(pitch_curv / "
       << f2(r.planted.curv_scale, "%.3g") << ") (Kin-GP-VE's pitch and its curvature; RMS "
       << f2(ps.rms * 180 / M_PI) << " deg over the " << r.planted.planted_states
       << " training states where it is not zero); nothing on roll, pitch or the right bogie. "
          "Recovered = 1 - RMS(correction - g) / RMS(g) on the held-out states where g != 0 "
          "(paired interval; >= 80 % asked).\n\n"
       << "| log | row | states planted | planted RMS [deg] | recovered |\n|---|---|---|---|---|\n";
    for (const PlantScore& p : r.plant_scores) {
      const Interval rec{1 - p.left.value, 1 - p.left.hi, 1 - p.left.lo};
      md << "| " << stem_of(p.log) << " | " << p.row << " | " << p.n << " | " << f2(p.planted_rms)
         << " | " << (p.n ? ci(rec, "%.2f") : "–") << " |\n";
    }
  } else {
    md << "Independent Gaussian noise of sigma " << f2(ps.rms * 180 / M_PI)
       << " deg added to every angle of every training and held-out state: nothing learnable, "
          "so every row should stay at Kin-GP-VE (ratio <= 1.01 asked).\n";
  }
  const double limit = ps.kind == PlantKind::kBogie ? 1.02 : 1.01;
  md << "\nUnplanted angles, all held-out states: RMSE / RMSE(Kin-GP-VE) (<= " << f2(limit)
     << " asked)\n\n| log | row | roll | pitch | bogie L | bogie R |\n|---|---|---|---|---|---|\n";
  for (size_t li = 0; li < r.scores.size(); ++li) {
    for (const StudyRowResult& rr : r.rows) {
      if (rr.experience_horizon >= 0) continue;
      md << "| " << st[li] << " | " << rr.row.name;
      for (int a = 0; a < kNumAngles; ++a) {
        const ScoreCell* x = find_cell(r.scores[li], rr.row.name, 0, 0, a, exp);
        const bool planted = ps.kind == PlantKind::kBogie && a == 2;
        md << " | "
           << (!x ? std::string("–")
               : planted
                   ? "(planted) " + f2(x->vs_kin.value, "%.3f")
                   : f2(x->vs_kin.value, "%.3f") + (x->vs_kin.value <= limit ? "" : " **>**"));
      }
      md << " |\n";
    }
  }
}

void csv_cells(const StudyResult& r, std::string* o) {
  *o +=
      "log,method,family,split,angle,target,n,blocks,rmse_deg,rmse_lo,rmse_hi,p95_deg,"
      "ratio_kin,ratio_kin_lo,ratio_kin_hi,ratio_dem,ratio_dem_lo,ratio_dem_hi,cover1,cover2,"
      "outside95,outside95_lo,outside95_hi,half_width95_deg,outside99,outside99_lo,outside99_hi,"
      "half_width99_deg,worst_outside95,worst_outside95_lo,worst_outside95_hi,worst_half_width95_"
      "deg,worst_outside99,worst_outside99_lo,worst_outside99_hi,worst_half_width99_deg,two_sd_"
      "deg\n";
  auto num = [&](double v) {
    *o += ',';
    if (std::isfinite(v)) *o += f2(v, "%.6g");
  };
  for (const LogScore& s : r.scores) {
    std::vector<const ScoreCell*> cells;
    for (const ScoreCell& c : s.cells) cells.push_back(&c);
    for (const ScoreCell& c : s.margin_cells) cells.push_back(&c);
    for (const ScoreCell* cp : cells) {
      const ScoreCell& c = *cp;
      *o += s.log + "," + c.method + "," + split_family_name(c.family) + "," +
            split_name(c.family, c.split) + "," + kBoundQuantityNames[c.angle] + "," +
            (c.target == Target::kTruth ? "truth" : "experienced");
      *o += "," + std::to_string(c.n) + "," + std::to_string(c.blocks);
      for (double v : {c.rmse.value, c.rmse.lo, c.rmse.hi, c.p95, c.vs_kin.value, c.vs_kin.lo,
                       c.vs_kin.hi, c.vs_dem.value, c.vs_dem.lo, c.vs_dem.hi, c.cover1, c.cover2})
        num(v);
      for (int k = 0; k < kBoundKinds; ++k)
        for (int l = 0; l < kBoundLevels; ++l) {
          const Interval& i = c.outside[k][l];
          for (double v : {i.value, i.lo, i.hi, c.half_width[k][l]}) num(c.has_bounds ? v : NAN);
        }
      num(c.has_bounds ? c.two_sd : NAN);
      *o += '\n';
    }
  }
}

void csv_deform(const StudyResult& r, std::string* o, std::string* rel) {
  *o += "log,method,label,positives,negatives,auc,auc_lo,auc_hi,brier,brier_base_rate\n";
  *rel += "log,method,label,bin_lo,bin_hi,n,mean_p,observed\n";
  for (const LogScore& s : r.scores) {
    for (const DeformScore& d : s.deform) {
      const std::string lab = d.against_truth ? "truth" : "paper";
      *o += s.log + "," + d.method + "," + lab + "," + std::to_string(d.positives) + "," +
            std::to_string(d.negatives);
      for (double v : {d.auc.value, d.auc.lo, d.auc.hi, d.brier, d.brier_base})
        *o += "," + (std::isfinite(v) ? f2(v, "%.6g") : std::string());
      *o += '\n';
      for (const ReliabilityBin& b : d.bins) {
        *rel += s.log + "," + d.method + "," + lab + "," + f2(b.lo, "%.1f") + "," +
                f2(b.hi, "%.1f") + "," + std::to_string(b.n) + "," +
                (std::isfinite(b.mean_p) ? f2(b.mean_p, "%.6g") : "") + "," +
                (std::isfinite(b.observed) ? f2(b.observed, "%.6g") : "") + "\n";
      }
    }
  }
}

std::string record_yaml(const StudyResult& r, const StudyOptions& o) {
  std::ostringstream y;
  y << "%YAML:1.0\n---\n# The record of an r2d-train study: enough to run it again.\n"
    << "format: r2d-study\nformat_version: 1\n"
    << "command: " << yaml_quoted(o.command_line) << "\n"
    << "config: " << yaml_quoted(o.config_path) << "\nconfig_hash: \"" << r.config_hash << "\"\n"
    << "seed: " << o.seed << "\nquick: " << (o.quick ? 1 : 0) << "\n"
    << "freeze_tracks: " << (o.freeze_tracks ? 1 : 0) << "\n"
    << "block_seconds: " << o.block_seconds << "\nreplicates: " << o.replicates << "\n"
    << "seconds: " << f2(r.seconds, "%.1f") << "\nlogs:\n";
  for (const auto* set : {&r.train, &r.eval}) {
    for (const StudyLogInfo& l : *set) {
      y << "  - { role: " << (set == &r.train ? "train" : "eval")
        << ", path: " << yaml_quoted(l.path) << ", bytes: " << l.bytes << ", fnv1a64: \""
        << l.fnv1a64 << "\", states: " << l.states << " }\n";
    }
  }
  y << "rows:\n";
  for (const StudyRowResult& rr : r.rows)
    y << "  - { name: " << rr.row.name << ", spec: " << yaml_quoted(rr.row.spec) << ", model: \""
      << rr.model.id << "\" }\n";
  const std::string body = y.str();
  return body + checksum_line(body);
}

void figures(const StudyResult& r, const std::string& dir, size_t li, const std::string& stem,
             std::vector<std::string>* files) {
  const LogScore& s = r.scores[li];
  const Target exp = Target::kExperienced;
  std::vector<std::string> groups;
  for (int sp = 0; sp < 2; ++sp)
    for (int a = 0; a < kNumAngles; ++a)
      groups.push_back(std::string(kShort[a]) + (sp ? " def" : " rigid"));
  const std::vector<plot::Rgb> palette = {plot::kGrey,   plot::kBlue,   plot::kRed,   plot::kGreen,
                                          plot::kOrange, plot::kPurple, plot::kBrown, plot::kPink,
                                          plot::kOlive,  plot::kCyan,   plot::kBlack};
  // One bar per method and ground split x angle: an interval (value, lo,
  // hi) from each score cell, or a plain value.
  auto bars = [&](const std::vector<std::string>& ms, Target target,
                  const std::function<Interval(const ScoreCell&)>& get, plot::BarExtras* ex) {
    std::vector<std::vector<double>> v;
    for (int sp = 0; sp < 2; ++sp) {
      for (int a = 0; a < kNumAngles; ++a) {
        std::vector<double> row, lo, hi;
        for (const std::string& m : ms) {
          const ScoreCell* c = find_cell(s, m, 1, sp, a, target);
          const Interval i = c ? get(*c) : Interval{NAN, NAN, NAN};
          row.push_back(i.value);
          lo.push_back(i.lo);
          hi.push_back(i.hi);
        }
        v.push_back(row);
        if (ex) {
          ex->lo.push_back(lo);
          ex->hi.push_back(hi);
        }
      }
    }
    return v;
  };
  auto colours = [&](size_t n, size_t first) {
    std::vector<plot::Rgb> col;
    for (size_t k = 0; k < n; ++k) col.push_back(palette[(first + k) % palette.size()]);
    return col;
  };
  std::vector<std::string> rows;
  for (const StudyRowResult& rr : r.rows) rows.push_back(rr.row.name);
  // RMSE with intervals: DEM-Kin, Kin-GP-VE, the reference, the oracle;
  // against experience, and against the noise-free truth where there is one.
  for (int t = 0; t < 2; ++t) {
    const Target target = static_cast<Target>(t);
    if (target == Target::kTruth && !s.has_truth) continue;
    std::vector<std::string> ms = {"DEM-Kin", "Kin-GP-VE", "paper"};
    if (std::count(rows.begin(), rows.end(), "oracle")) ms.push_back("oracle");
    plot::BarExtras ex;
    const auto v = bars(
        ms, target, [](const ScoreCell& c) { return c.rmse; }, &ex);
    const std::string name = stem + (target == Target::kTruth ? "-rmse-truth.png" : "-rmse.png");
    plot::grouped_bars(dir + "/" + name,
                       stem + ": RMSE against " +
                           (target == Target::kTruth ? "the noise-free truth" : "experience") +
                           " with 95 % block-bootstrap intervals",
                       "RMSE [deg]", groups, ms, colours(ms.size(), 0), v, ex, 1300, 440);
    files->push_back(name);
  }
  // Ratio against Kin-GP-VE, every row.
  {
    plot::BarExtras ex;
    ex.reference = {1.0};
    const auto v = bars(
        rows, exp, [](const ScoreCell& c) { return c.vs_kin; }, &ex);
    plot::grouped_bars(dir + "/" + stem + "-ratio.png",
                       stem + ": RMSE / RMSE(Kin-GP-VE), paired 95 % intervals (< 1: better)",
                       "ratio", groups, rows, colours(rows.size(), 2), v, ex, 1300, 440);
    files->push_back(stem + "-ratio.png");
  }
  // 1 sigma coverage.
  {
    std::vector<std::string> ms = {"Kin-GP-VE"};
    ms.insert(ms.end(), rows.begin(), rows.end());
    plot::BarExtras ex;
    ex.reference = {0.62, 0.74};
    const auto v = bars(
        ms, exp,
        [](const ScoreCell& c) {
          return Interval{c.cover1, c.cover1, c.cover1};
        },
        nullptr);
    plot::grouped_bars(dir + "/" + stem + "-coverage.png",
                       stem + ": share of errors within 1 sigma (target 62-74 %, dashed)",
                       "coverage", groups, ms, colours(ms.size(), 1), v, ex, 1300, 440);
    files->push_back(stem + "-coverage.png");
  }
  // Reliability of P(deform) against the simulator's truth.
  if (s.has_truth) {
    std::vector<double> x;
    for (int b = 0; b < 10; ++b) x.push_back(0.05 + 0.1 * b);
    plot::Panel pan;
    pan.ylabel = "observed share deformed";
    pan.series.push_back({"perfectly calibrated", x, plot::kGrey, 1, {}, {}});
    size_t k = 0;
    for (const StudyRowResult& rr : r.rows) {
      const DeformScore* d = find_deform(s, rr.row.name, true);
      if (!d) continue;
      std::vector<double> y;
      for (const ReliabilityBin& b : d->bins) y.push_back(b.n >= 5 ? b.observed : NAN);
      pan.series.push_back({rr.row.name + " (AUC " + f2(d->auc.value, "%.2f") + ")",
                            y,
                            palette[(2 + k++) % palette.size()],
                            2,
                            {},
                            {}});
    }
    plot::line_panels(dir + "/" + stem + "-reliability.png",
                      stem +
                          ": P(deform) reliability against the simulator's truth (bins >= 5 "
                          "states)",
                      "predicted P(deform)", x, {pan}, 900, 420);
    files->push_back(stem + "-reliability.png");
  }
  // Prediction against experience over time, the reference row.
  const SeriesData& sd = r.series[li];
  if (sd.t.size() > 1) {
    std::vector<plot::Panel> panels;
    for (int a = 0; a < kNumAngles; ++a) {
      plot::Panel p;
      p.ylabel = std::string(kShort[a]) + " [deg]";
      p.series.push_back({"experienced", sd.exp[a], plot::kBlack, 1, {}, {}});
      if (s.has_truth)
        p.series.push_back({"noise-free truth", sd.truth[a], plot::kGreen, 1, {}, {}});
      p.series.push_back({"Kin-GP-VE", sd.kin[a], plot::kBlue, 1, {}, {}});
      p.series.push_back(
          {"R2D-TTE (paper) +- 1 sigma", sd.r2d[a], plot::kRed, 2, sd.lo[a], sd.hi[a]});
      panels.push_back(p);
    }
    plot::Panel pd;
    pd.ylabel = "P(deform)";
    pd.series.push_back({"deformed (truth)", sd.label, plot::kGrey, 1, {}, {}});
    pd.series.push_back({"P(deform)", sd.p, plot::kRed, 2, {}, {}});
    panels.push_back(pd);
    plot::line_panels(dir + "/" + stem + "-prediction.png",
                      stem + ": prediction against experience, reference row", "time [s]", sd.t,
                      panels, 1500, 200);
    files->push_back(stem + "-prediction.png");
  }
}

// The command, what the intervals are, the logs and the Kin-GP-VE kernel.
void header_section(const StudyResult& r, const StudyOptions& o, std::ostringstream& md) {
  const std::time_t now = std::time(nullptr);
  char date[64];
  std::strftime(date, sizeof date, "%Y-%m-%d %H:%M UTC", std::gmtime(&now));
  md << "# R2D-TTE study\n\n"
     << "Command (also in `study.yaml`, with every log's size and checksum):\n\n```\n"
     << o.command_line << "\n```\n\n"
     << "Written " << date << " in " << f2(r.seconds, "%.0f") << " s"
     << (o.quick ? " (--quick)" : "")
     << (o.freeze_tracks ? ""
                         : ". Tracks not frozen (--no-freeze): predictions also rest on depth "
                           "seen after the wheels passed, as on the rover")
     << ". Config `" << o.config_path << "` (model hash " << r.config_hash << "); seed " << o.seed
     << ". Intervals: 95 %, block bootstrap, " << f2(o.block_seconds, "%.0f") << " s blocks, "
     << o.replicates << " replicates (AUC: " << std::max(50, o.replicates / 5)
     << "); ratios are paired (both methods on the same resampled blocks). "
     << "Splits with fewer than " << kMinBlocks
     << " blocks are shown but left out of the criteria. Ground is split by the simulator's "
        "truth (deformable: the configuration on the deformed terrain differs from the one on "
        "the undeformed terrain by more than 0.1 rad in some angle) where the log has it.\n\n";
  // Colour: the share of a log's states with colour under the rover (none:
  // a depth-only log, whose appearance rows are not run).
  md << "## Logs\n\n| role | log | MB | FNV-1a | states | truth | colour |\n"
     << "|---|---|---|---|---|---|---|\n";
  for (const auto* set : {&r.train, &r.eval})
    for (const StudyLogInfo& l : *set)
      md << "| " << (set == &r.train ? "train" : "held out") << " | `" << l.path << "` | "
         << f2(static_cast<double>(l.bytes) / 1e6, "%.1f") << " | " << l.fnv1a64 << " | "
         << l.states << " | " << (l.has_truth ? "yes" : "no") << " | "
         << (l.colored == 0 ? std::string("none")
                            : pct(static_cast<double>(l.colored) / static_cast<double>(l.states)))
         << " |\n";
  md << "\nKin-GP-VE kernel (learnt once from the training logs: " << r.kernel_report.states
     << " states, " << r.kernel_report.pairs << " pairs):\n\n"
     << "| angle | signal sd [deg] | length xy [m] | length yaw | sample noise sd [deg] | "
        "sigma: constant sd [deg] | map gain | footprint gain | pose gain [cm^2] |\n"
     << "|---|---|---|---|---|---|---|---|---|\n";
  for (int a = 0; a < kNumAngles; ++a) {
    const StateKernel& k = r.kernel.params.kernel[a];
    md << "| " << kShort[a] << " | " << f2(std::sqrt(k.signal_var) * 180 / M_PI) << " | "
       << f2(k.length_xy, "%.3f") << " | " << f2(k.length_yaw, "%.3f") << " | "
       << f2(std::sqrt(k.noise_var) * 180 / M_PI) << " | "
       << f2(std::sqrt(k.base_var()) * 180 / M_PI) << " | " << f2(k.map_gain) << " | "
       << f2(k.footprint_gain) << " | " << f2(k.pose_gain * 1e4) << " |\n";
  }
}

// Every row: its spec, inputs, fit and shares (the trees: their rounds).
void rows_section(const StudyResult& r, std::ostringstream& md) {
  md << "\n## Rows\n\nEvery row is fitted on the same training states and scored on the same "
        "held-out states. `paper` is the reference (the paper's inputs; this build's fitting, "
        "calibration on held-out folds and fallback); `oracle` also sees the simulator's truth "
        "under the wheels (sinkage of each wheel, share on loose sand and on unstable rock) and "
        "cannot run onboard; `trees` is the reference learner (gradient-boosted trees, XGBoost, "
        "on the same rows, scaled inputs, weights and folds as `paper`; Kin-GP-VE's sigma; "
        "trainer only). The shares are per bin of the GP's confidence at the state (its "
        "variance over its prior; equal thirds of the held-out fold rows, most confident "
        "first, e.g. 0.80·0.40·0.00), each the smallest any fold supports.\n\n"
     << "| row | spec | inputs | states (deformed, paper's label) | hyperparameters at a bound | "
        "share kept, linear part: roll / pitch / L / R | GP part | fit [s] |\n"
        "|---|---|---|---|---|---|---|---|\n";
  for (const StudyRowResult& rr : r.rows) {
    md << "| " << rr.row.name << " | "
       << (rr.row.spec.empty() ? "defaults" : "`" + rr.row.spec + "`") << " | "
       << r2d_input_set_name(rr.model.inputs) << " | " << rr.states << " (" << rr.deformed
       << ") | ";
    if (rr.trees) {
      // No hyperparameters or shares: the rounds each output's folds chose.
      const TreeFitReport& t = rr.tree_report;
      md << "trees | rounds chosen " << t.rounds[0] << " / " << t.rounds[1] << " / " << t.rounds[2]
         << " / " << t.rounds[3] << ", label " << t.rounds[4] << " | held-out loss / constant's "
         << f2(t.cv_ratio[0]) << " / " << f2(t.cv_ratio[1]) << " / " << f2(t.cv_ratio[2]) << " / "
         << f2(t.cv_ratio[3]) << " | " << f2(rr.seconds, "%.0f") << " |\n";
      continue;
    }
    md << rr.fit.pinned.size() << " of " << rr.fit.hyperparameters << " | ";
    for (int a = 0; a < kNumAngles; ++a)
      md << (a ? " / " : "")
         << (rr.model.linear.empty() ? std::string("–")
                                     : share_text(rr.model.calibration[a], true));
    md << " | ";
    for (int a = 0; a < kNumAngles; ++a)
      md << (a ? " / " : "") << share_text(rr.model.calibration[a], false);
    md << " | " << f2(rr.seconds, "%.0f") << (rr.shared_fit ? " (fit shared)" : "") << " |\n";
  }
}

// The issue's criteria on the reference row, and the gain next to the oracle and the trees.
void criteria_section(const StudyResult& r, const std::vector<std::string>& st,
                      std::ostringstream& md) {
  const Target exp = Target::kExperienced;
  md << "\n## Criteria (reference row `paper`, against the experienced angles)\n\n";
  const Criteria c = check(r, "paper");
  md << "- **Do no harm** (RMSE / RMSE(Kin-GP-VE) <= 1.02, upper end of its paired interval "
        "<= 1.05) on "
     << c.harm_checked << " log x split x angle cells: worst ratio " << f2(c.worst_ratio, "%.3f")
     << ", worst upper end " << f2(c.worst_hi, "%.3f") << ": "
     << (c.harm_checked == 0 ? std::string("nothing to check")
         : c.harm.empty()    ? std::string("**met**")
                             : "not met in " + std::to_string(c.harm.size()))
     << ".\n";
  for (const std::string& s : c.harm) md << "  - " << s << "\n";
  md << "- Do no harm, every row (cells missed of those checked, worst ratio, worst upper end):";
  for (size_t k = 0; k < r.rows.size(); ++k) {
    const Criteria rc = check(r, r.rows[k].row.name);
    md << (k ? ";" : "") << " `" << r.rows[k].row.name << "` " << rc.harm.size() << " of "
       << rc.harm_checked << ", " << f2(rc.worst_ratio, "%.3f") << ", " << f2(rc.worst_hi, "%.3f");
  }
  md << ".\n";
  md << "- **Calibration** (1 sigma 62-74 %, 2 sigma 92-98 %) on " << c.cal_checked
     << " cells: 1 sigma " << (c.cal_checked ? pct(c.cover1_lo) : "–") << " to "
     << (c.cal_checked ? pct(c.cover1_hi) : "–") << ", 2 sigma "
     << (c.cal_checked ? pct(c.cover2_lo) : "–") << " to "
     << (c.cal_checked ? pct(c.cover2_hi) : "–") << ": "
     << (c.cal_checked == 0      ? std::string("nothing to check")
         : c.calibration.empty() ? std::string("**met**")
                                 : "not met in " + std::to_string(c.calibration.size()))
     << ".\n";
  for (const std::string& s : c.calibration) md << "  - " << s << "\n";
  md << "- **P(deform)** (AUC against the truth >= 0.80, Brier below the base rate's): "
     << (c.deform.empty() ? std::string("**met**") : "not met") << ".\n";
  for (const std::string& s : c.deform) md << "  - " << s << "\n";
  md << "- **Gain** on deformable ground (RMSE reduction against Kin-GP-VE, 100 (1 - ratio), "
        "with its interval), next to the oracle:\n\n"
     << "| log | angle | paper | oracle | trees |\n|---|---|---|---|---|\n";
  for (size_t li = 0; li < r.scores.size(); ++li) {
    for (int a = 1; a < kNumAngles; ++a) {
      auto red = [&](const std::string& m) {
        const ScoreCell* x = find_cell(r.scores[li], m, 1, 1, a, exp);
        if (!x) return std::string("–");
        return f2(100 * (1 - x->vs_kin.value), "%+.0f") + " % [" +
               f2(100 * (1 - x->vs_kin.hi), "%+.0f") + ", " +
               f2(100 * (1 - x->vs_kin.lo), "%+.0f") + "]";
      };
      md << "| " << st[li] << " | " << kShort[a] << " | " << red("paper") << " | " << red("oracle")
         << " | " << red("trees") << " |\n";
    }
  }
}

// Per held-out log: every split and angle against experience and truth, the
// ablations, the other splits, ground driven again, P(deform), the figures.
// The bounds' violation rates (issue 25): per held-out log, ground split
// (by the truth) and quantity, against the experienced configuration, for
// every row with bounds and Kin-GP-VE, both kinds of bound. Targets: at
// 95 %, 3-7 % of states outside; at 99 %, at most 2 %.
bool bound_ok(const Interval& i, int level) {
  return level == 0 ? i.value >= 0.03 && i.value <= 0.07 : i.value <= 0.02;
}

std::string bound_rate(const Interval& i, int level) {
  const std::string t = f2(100 * i.value, "%.1f") + " [" + f2(100 * i.lo, "%.1f") + ", " +
                        f2(100 * i.hi, "%.1f") + "]";
  return bound_ok(i, level) ? t : "**" + t + "**";
}

// The cell of a quantity (an angle, or kBoundMargin) of one method.
const ScoreCell* bound_cell(const LogScore& s, const std::string& method, int split, int q) {
  const int family = split < 0 ? 0 : 1, sp = std::max(split, 0);
  return q == kBoundMargin ? find_margin_cell(s, method, family, sp)
                           : find_cell(s, method, family, sp, q, Target::kExperienced);
}

void bounds_section(const StudyResult& r, const std::vector<std::string>& st,
                    std::ostringstream& md) {
  const R2dBounds* b = r.rows.empty() ? nullptr : &r.rows[0].model.bounds;
  if (b == nullptr) return;
  md << "\n## Bounds\n\nA bound is the mean +- k sigma (angles) or margin - k sigma (the "
        "static tip-over margin, one-sided), k split-conformal on the training logs' held-out "
        "folds per group of the model's own P(deform) (below / at or above 0.5; "
        "`core/model/r2d_bounds.hpp`). `marginal` holds its confidence over ground mixed as "
        "in training; `worst_ground` on each kind of ground (the largest k of the states "
        "labelled deformed and of the others). The reference row's bounds are "
     << (b->calibrated ? "calibrated" : "**not calibrated** (the normal distribution's)") << " on "
     << b->rows[0] << " + " << b->rows[1] << " held-out states (P(deform) < 0.5, >= 0.5; "
     << b->deformed_rows[0] << " + " << b->deformed_rows[1]
     << " labelled deformed). Multipliers k at 95 % / 99 %:\n\n"
     << "| | roll | pitch | bogie left | bogie right | tip margin |\n"
        "|---|---|---|---|---|---|\n";
  auto krow = [&](const std::string& what, auto get) {
    md << "| " << what;
    for (int q = 0; q < kBoundQuantities; ++q)
      md << " | " << f2(get(0)[q]) << " / " << f2(get(1)[q]);
    md << " |\n";
  };
  for (int k = 0; k < kBoundKinds; ++k) {
    const std::string kind = bound_kind_name(static_cast<BoundKind>(k));
    for (int g = 0; g < kBoundGroups; ++g)
      krow("`paper` " + kind + (g ? ", P(deform) >= 0.5" : ", P(deform) < 0.5"),
           [&](int l) { return b->deform[k][l][g]; });
    krow("Kin-GP-VE " + kind, [&](int l) { return b->rigid[k][l]; });
  }
  // Every row with bounds: the cells (log x ground x quantity x level) each
  // kind meets.
  md << "\nCells (held-out log x ground: all, rigid, deformable x the five quantities x the two "
        "levels) where the share of states outside meets its target (95 %: 3-7 %; 99 %: <= 2 "
        "%), and the worst share on each ground at 95 %:\n\n"
     << "| row | bound | cells met | worst at 95 %, rigid | worst at 95 %, deformable | mean "
        "half-width / 2 sigma, bogies at 95 % |\n|---|---|---|---|---|---|\n";
  std::vector<std::string> methods = {"Kin-GP-VE"};
  for (const StudyRowResult& rr : r.rows)
    if (!rr.trees) methods.push_back(rr.row.name);
  for (const std::string& m : methods) {
    for (int k = 0; k < kBoundKinds; ++k) {
      int met = 0, checked = 0;
      double worst[2] = {0, 0}, hw = 0, two = 0;
      int nw = 0;
      for (const LogScore& s : r.scores)
        for (int split = -1; split < 2; ++split)
          for (int q = 0; q < kBoundQuantities; ++q) {
            const ScoreCell* c = bound_cell(s, m, split, q);
            if (c == nullptr || !c->has_bounds) continue;
            for (int l = 0; l < kBoundLevels; ++l) {
              ++checked;
              met += bound_ok(c->outside[k][l], l);
            }
            if (split >= 0) worst[split] = std::max(worst[split], c->outside[k][0].value);
            if (split < 0 && (q == 2 || q == 3)) {
              hw += c->half_width[k][0];
              two += c->two_sd;
              ++nw;
            }
          }
      if (checked == 0) continue;
      md << "| " << (m == "Kin-GP-VE" ? m : "`" + m + "`") << " | "
         << bound_kind_name(static_cast<BoundKind>(k)) << " | " << met << " of " << checked << " | "
         << pct(worst[0]) << " | " << pct(worst[1]) << " | "
         << (nw ? f2(hw / nw) + " / " + f2(two / nw) : "–") << " |\n";
    }
  }
  md << "\nThe reference row and Kin-GP-VE per held-out log, ground and quantity: the share "
        "of states outside (%, block-bootstrap interval; **bold**: target missed) for each "
        "kind at 95 % and 99 %, the mean half-width at 95 % (degrees) of each kind, and 2 "
        "sigma:\n\n"
     << "| log | ground | quantity | method | n | marginal 95 % | marginal 99 % | worst_ground "
        "95 % | worst_ground 99 % | half-width 95 %: marginal / worst | 2 sigma |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (size_t li = 0; li < r.scores.size(); ++li)
    for (int split = -1; split < 2; ++split)
      for (int q = 0; q < kBoundQuantities; ++q)
        for (const char* m : {"paper", "Kin-GP-VE"}) {
          const ScoreCell* c = bound_cell(r.scores[li], m, split, q);
          if (c == nullptr || !c->has_bounds) continue;
          md << "| " << st[li] << " | " << (split < 0 ? "all" : split_name(1, split)) << " | "
             << kBoundQuantityNames[q] << " | " << m << " | " << c->n;
          for (int k = 0; k < kBoundKinds; ++k)
            for (int l = 0; l < kBoundLevels; ++l) md << " | " << bound_rate(c->outside[k][l], l);
          md << " | " << f2(c->half_width[0][0]) << " / " << f2(c->half_width[1][0]) << " | "
             << f2(c->two_sd) << " |\n";
        }
  md << "\nThe tip-over margin (rover.com_xyz, DEM-Kin's rocker) against the experienced "
        "configuration's, RMSE in degrees:";
  for (size_t li = 0; li < r.scores.size(); ++li)
    for (const char* m : {"DEM-Kin", "Kin-GP-VE", "paper"}) {
      const ScoreCell* c = find_margin_cell(r.scores[li], m, 0, 0);
      if (c != nullptr)
        md << (li || std::string(m) != "DEM-Kin" ? "; " : " ") << st[li] << " " << m << " "
           << ci(c->rmse);
    }
  md << ".\n";
}

void held_out_section(const StudyResult& r, const std::vector<std::string>& st,
                      std::ostringstream& md) {
  const Target exp = Target::kExperienced, tru = Target::kTruth;
  for (size_t li = 0; li < r.scores.size(); ++li) {
    const LogScore& s = r.scores[li];
    long long nr = 0, nd = 0;
    size_t br = 0, bd = 0;
    if (const ScoreCell* x = find_cell(s, "paper", 1, 0, 0, exp)) nr = x->n, br = x->blocks;
    if (const ScoreCell* x = find_cell(s, "paper", 1, 1, 0, exp)) nd = x->n, bd = x->blocks;
    md << "\n## Held out: `" << s.log << "`\n\n"
       << s.scored << " of " << s.states << " states scored (every method predicts them), "
       << s.blocks << " blocks; rigid ground " << nr << " states (" << br << " blocks), deformable "
       << nd << " (" << bd << " blocks).\n";
    for (int t = 0; t < 2; ++t) {
      const Target target = static_cast<Target>(t);
      if (target == tru && !s.has_truth) continue;
      md << "\n**Against the " << target_name(target) << "**"
         << (target == tru ? " (the sigmas are of the experienced angle, so they cover more here)"
                           : "")
         << ": RMSE [deg] with 95 % intervals, ratios to Kin-GP-VE and DEM-Kin (paired), coverage "
            "1 sigma / 2 sigma\n\n"
         << "| split | angle | DEM-Kin | Kin-GP-VE | paper | paper / Kin-GP-VE | paper / DEM-Kin | "
            "cover Kin-GP-VE | cover paper | oracle | oracle / Kin-GP-VE |\n"
         << "|---|---|---|---|---|---|---|---|---|---|---|\n";
      for (int sp = 0; sp < 2; ++sp) {
        for (int a = 0; a < kNumAngles; ++a) {
          const ScoreCell* dm = find_cell(s, "DEM-Kin", 1, sp, a, target);
          const ScoreCell* kn = find_cell(s, "Kin-GP-VE", 1, sp, a, target);
          const ScoreCell* pp = find_cell(s, "paper", 1, sp, a, target);
          const ScoreCell* oc = find_cell(s, "oracle", 1, sp, a, target);
          if (!pp) continue;
          md << "| " << split_name(1, sp) << " | " << kShort[a] << " | " << ci(dm->rmse) << " | "
             << ci(kn->rmse) << " | " << ci(pp->rmse) << " | " << ci(pp->vs_kin, "%.3f") << " | "
             << ci(pp->vs_dem, "%.3f") << " | " << pct(kn->cover1) << " / " << pct(kn->cover2)
             << " | " << pct(pp->cover1) << " / " << pct(pp->cover2) << " | "
             << (oc ? ci(oc->rmse) : "–") << " | " << (oc ? ci(oc->vs_kin, "%.3f") : "–") << " |\n";
        }
      }
    }
    // Ablations.
    md << "\n**Every row** against the experienced angles: ratio to Kin-GP-VE [95 %] on deformable "
          "ground, the worst on rigid ground, 1 sigma coverage range over both, P(deform) AUC "
          "against the truth\n\n"
       << "| row | def. pitch | def. bogie L | def. bogie R | def. roll | worst rigid | 1 sigma "
          "range | AUC (truth) | Brier (base) |\n|---|---|---|---|---|---|---|---|---|\n";
    for (const StudyRowResult& rr : r.rows) {
      const std::string& m = rr.row.name;
      auto cell = [&](int sp, int a) { return find_cell(s, m, 1, sp, a, exp); };
      double worst = 0, clo = 1, chi = 0;
      for (int sp = 0; sp < 2; ++sp) {
        for (int a = 0; a < kNumAngles; ++a) {
          const ScoreCell* x = cell(sp, a);
          if (!x) continue;
          if (sp == 0) worst = std::max(worst, x->vs_kin.value);
          clo = std::min(clo, x->cover1);
          chi = std::max(chi, x->cover1);
        }
      }
      const DeformScore* d = find_deform(s, m, true);
      md << "| " << m;
      for (int a : {1, 2, 3, 0}) md << " | " << (cell(1, a) ? ci(cell(1, a)->vs_kin, "%.3f") : "–");
      md << " | " << f2(worst, "%.3f") << " | " << pct(clo) << " - " << pct(chi) << " | "
         << (d ? ci(d->auc, "%.3f") : "–") << " | "
         << (d ? f2(d->brier, "%.4f") + " (" + f2(d->brier_base, "%.4f") + ")" : "–") << " |\n";
    }
    // Other splits, the reference row.
    md << "\n**By material under the wheels, by how far ahead the ground was last seen, and "
          "ground driven before** (reference row, against the experienced angles): ratio to "
          "Kin-GP-VE [95 %], 1 sigma coverage\n\n| split | states (blocks) | roll | pitch | bogie "
          "L | bogie R |\n|---|---|---|---|---|---|\n";
    for (int fam = 2; fam < kSplitFamilies; ++fam) {
      for (int sp = 0; sp < split_count(fam); ++sp) {
        const ScoreCell* x0 = find_cell(s, "paper", fam, sp, 0, exp);
        if (!x0) continue;
        md << "| " << split_family_name(fam) << ": " << split_name(fam, sp) << " | " << x0->n
           << " (" << x0->blocks << ") ";
        for (int a = 0; a < kNumAngles; ++a) {
          const ScoreCell* x = find_cell(s, "paper", fam, sp, a, exp);
          md << "| " << ci(x->vs_kin, "%.3f") << ", " << pct(x->cover1) << " ";
        }
        md << "|\n";
      }
    }
    // Every row on ground the rover drives a second time.
    if (find_cell(s, "paper", 4, 1, 0, exp)) {
      const ScoreCell* x0 = find_cell(s, "paper", 4, 1, 0, exp);
      md << "\n**Ground driven before** (an earlier state at least 6 s before within 0.15 m; "
         << x0->n << " states, " << x0->blocks
         << " blocks), every row: ratio to Kin-GP-VE [95 %], 1 sigma coverage\n\n| row | roll | "
            "pitch | bogie L | bogie R |\n|---|---|---|---|---|\n";
      for (const StudyRowResult& rr : r.rows) {
        md << "| " << rr.row.name;
        for (int a = 0; a < kNumAngles; ++a) {
          const ScoreCell* x = find_cell(s, rr.row.name, 4, 1, a, exp);
          md << " | " << (x ? ci(x->vs_kin, "%.3f") + ", " + pct(x->cover1) : "–");
        }
        md << " |\n";
      }
    }
    // P(deform), both labels.
    md << "\n**P(deform)**\n\n| row | label | deformed / not | AUC [95 %] | Brier | Brier of the "
          "base rate |\n|---|---|---|---|---|---|\n";
    for (const DeformScore& d : s.deform)
      md << "| " << d.method << " | " << (d.against_truth ? "simulator's truth" : "paper's")
         << " | " << d.positives << " / " << d.negatives << " | " << ci(d.auc, "%.3f") << " | "
         << f2(d.brier, "%.4f") << " | " << f2(d.brier_base, "%.4f") << " |\n";
    md << "\n";
    for (const char* k : {"rmse", "rmse-truth", "ratio", "coverage", "reliability", "prediction"})
      if ((std::string(k) != "reliability" && std::string(k) != "rmse-truth") || s.has_truth)
        md << "![" << st[li] << " " << k << "](" << st[li] << "-" << k << ".png)\n";
  }
}

// The appearance experience by metres driven on each held-out log.
void appearance_section(const StudyResult& r, std::ostringstream& md) {
  if (r.appearance_curves.empty()) return;
  const AppearanceKernel& k = r.rows[0].model.appearance_experience;
  md << "\n## Appearance experience by metres driven\n\nThe reference row alone and "
        "conditioned on the experience in appearance space (length "
     << f2(k.length) << ", share kept " << f2(k.share[0]) << " / " << f2(k.share[1]) << " / "
     << f2(k.share[2]) << " / " << f2(k.share[3]) << ", label " << f2(k.share[4])
     << ") of the states driven before, from an empty store at each held-out log's start, as "
        "onboard; the states by the metres of path driven there. Ratio to Kin-GP-VE [95 %] "
        "against the experienced angles, the row alone then with the experience (its 1 sigma "
        "coverage).\n\n| log (path, states taken in) | metres | ground (states) | pitch | "
        "bogie L | bogie R | roll |\n|---|---|---|---|---|---|---|\n";
  for (const AppearanceCurve& c : r.appearance_curves) {
    for (const DrivenPoint& pt : c.points) {
      for (int g : {1, 0}) {
        const size_t gi = static_cast<size_t>(g);
        md << "| " << stem_of(c.log) << " (" << f2(c.path_metres, "%.1f") << " m, " << c.taken_in
           << ") | " << f2(pt.metres, "%.0f") << "–"
           << (std::isfinite(pt.until) ? f2(pt.until, "%.0f") : std::string("")) << " | "
           << (g ? "deformable" : "rigid") << " (" << pt.n[gi] << ")";
        for (int a : {1, 2, 3, 0}) {
          const size_t ai = static_cast<size_t>(a);
          md << " | " << ci(pt.base_vs_kin[gi][ai], "%.3f") << " → "
             << ci(pt.vs_kin[gi][ai], "%.3f") << " (" << pct(pt.cover1[gi][ai]) << ")";
        }
        md << " |\n";
      }
    }
  }
}

// The reference row on the sensitivity sets.
void sensitivity_section(const StudyResult& r, std::ostringstream& md) {
  const Target exp = Target::kExperienced;
  if (!r.sensitivity.empty()) {
    md << "\n## Sensitivity\n\nThe reference row fitted and scored again on other logs (each set "
          "learns its own Kin-GP-VE kernel). Ratio to Kin-GP-VE [95 %] against the experienced "
          "angles, 1 sigma coverage, AUC against the truth.\n\n"
       << "| set | held out | ground | roll | pitch | bogie L | bogie R | Kin-GP-VE RMSE roll / "
          "pitch [deg] | AUC |\n|---|---|---|---|---|---|---|---|---|\n";
    for (const SensitivityResult& sr : r.sensitivity) {
      for (const LogScore& s : sr.scores) {
        const DeformScore* d = find_deform(s, "paper", true);
        for (int sp = 0; sp < 2; ++sp) {
          md << "| " << sr.label << " | `" << stem_of(s.log) << "` | " << split_name(1, sp);
          for (int a = 0; a < kNumAngles; ++a) {
            const ScoreCell* x = find_cell(s, "paper", 1, sp, a, exp);
            md << " | " << (x ? ci(x->vs_kin, "%.3f") + ", " + pct(x->cover1) : "–");
          }
          const ScoreCell* k0 = find_cell(s, "Kin-GP-VE", 1, sp, 0, exp);
          const ScoreCell* k1 = find_cell(s, "Kin-GP-VE", 1, sp, 1, exp);
          md << " | " << (k0 ? f2(k0->rmse.value) : "–") << " / " << (k1 ? f2(k1->rmse.value) : "–")
             << " | " << (d && sp == 0 ? f2(d->auc.value, "%.3f") : "") << " |\n";
        }
      }
    }
  }
}

// Why the rows score as they do: bounds, folds, inputs, tails, Kin-GP-VE, PITC.
void diagnosis_section(const StudyResult& r, const StudyOptions& o, std::ostringstream& md) {
  md << "\n## Diagnosis\n\n### Hyperparameters at their bounds\n\n"
        "Length scales are in the GP's normalised input units (bounds "
     << f2(o.base.fit.min_length) << " to " << f2(o.base.fit.max_length)
     << " unless a row says otherwise); noise in normalised output variance (floors: the "
        "localisation's attitude variance for roll and pitch, 2 % for the rest).\n\n";
  for (const StudyRowResult& rr : r.rows) {
    if (rr.shared_fit || rr.trees) continue;
    md << "- `" << rr.row.name << "`: " << rr.fit.pinned.size() << " of " << rr.fit.hyperparameters
       << "; lml/point " << f2(rr.fit.lml_per_point, "%.4f") << " on " << rr.fit.optimised_on
       << " of " << rr.fit.rows << " states ("
       << f2(static_cast<double>(rr.fit.optimised_on) / std::max(1, rr.fit.hyperparameters), "%.1f")
       << " per hyperparameter" << (rr.fit.too_few ? ": **too few**" : "") << "; "
       << (rr.fit.spacing > 0 ? f2(rr.fit.spacing, "%.2g") + " s apart" : "a random subset")
       << ", the residuals decorrelate in " << f2(rr.fit.decorrelation, "%.2g") << " s)";
    if (!rr.fit.pinned.empty()) {
      md << ":";
      for (size_t k = 0; k < rr.fit.pinned.size(); ++k)
        md << (k ? "," : "") << " " << rr.fit.pinned[k].name << " = "
           << f2(rr.fit.pinned[k].value, "%.3g") << (rr.fit.pinned[k].at_upper ? " (upper)" : "");
    }
    md << "\n";
    if (!rr.selection.outputs.empty()) {
      // select=...: what the held-out folds let each output use.
      std::vector<std::string> names;
      for (int d = 0; d < r2d_input_count(rr.row.train.data.inputs); ++d)
        names.push_back(r2d_input_name(rr.row.train.data.inputs, d));
      md << "  - inputs chosen on " << rr.selection.folds << " held-out folds (candidates on "
         << rr.selection.points << " states, " << f2(rr.selection.seconds, "%.0f")
         << " s; held-out error / the training mean's after each input):";
      for (size_t q = 0; q < rr.selection.outputs.size(); ++q)
        md << (q ? ";" : "") << " " << kR2dOutputNames[q] << ": "
           << selection_text(rr.selection.outputs[q], names);
      if (!rr.dropped.empty()) {
        md << "; held constant for every output:";
        for (const std::string& n : rr.dropped) md << " " << n;
      }
      md << "\n";
    }
  }
  md << "\n### Held-out folds of the training logs (what the correction is worth on ground the "
        "fit did not see; the calibration is fitted on these)\n\n"
     << "| row | fold | rows | RMSE Kin-GP-VE / R2D-TTE uncalibrated: roll | pitch | bogie L | "
        "bogie R | AUC (paper's label) |\n|---|---|---|---|---|---|---|---|\n";
  for (const StudyRowResult& rr : r.rows) {
    if (rr.row.name != "paper" && rr.row.name != "oracle") continue;
    for (size_t k = 0; k < rr.calibration.folds.size(); ++k) {
      const FoldResult& f = rr.calibration.folds[k];
      md << "| " << rr.row.name << " | " << f.what << " | " << f.rows;
      for (int a = 0; a < kNumAngles; ++a)
        md << " | " << f2(f.rmse_kin[a]) << " / " << f2(f.rmse_r2d[a]);
      md << " | " << f2(f.auc, "%.3f") << " |\n";
    }
  }
  md << "\n### How well each input alone ranks deformation (AUC against the simulator's "
        "truth; 0.5 = no information; the paper's inputs, then the extended set's terrain "
        "descriptors)\n\n| log | deformed / not |";
  for (int d = 0; d < kR2dMaxOnboardInputs; ++d)
    md << " " << r2d_input_name(R2dInputSet::kExtended, d) << " |";
  md << "\n|---|---|";
  for (int d = 0; d < kR2dMaxOnboardInputs; ++d) md << "---|";
  md << "\n";
  for (const InputAuc& ia : r.input_auc) {
    md << "| " << ia.log << " | " << ia.positives << " / " << ia.negatives << " |";
    for (int d = 0; d < kR2dMaxOnboardInputs; ++d)
      md << " " << f2(ia.signed_auc[d]) << " (|x| " << f2(ia.abs_auc[d]) << ") |";
    md << "\n";
  }
  const bool colour = std::any_of(r.input_auc.begin(), r.input_auc.end(), [](const InputAuc& ia) {
    return std::isfinite(ia.signed_auc[kR2dMaxOnboardInputs]);
  });
  if (colour) {
    md << "\nThe appearance descriptors (logs with colour; the states that have them):\n\n| log |";
    for (int d = kR2dMaxOnboardInputs; d < kStudyAucInputs; ++d)
      md << " " << study_auc_input_name(d) << " |";
    md << "\n|---|";
    for (int d = kR2dMaxOnboardInputs; d < kStudyAucInputs; ++d) md << "---|";
    md << "\n";
    for (const InputAuc& ia : r.input_auc) {
      md << "| " << ia.log << " |";
      for (int d = kR2dMaxOnboardInputs; d < kStudyAucInputs; ++d)
        md << " " << f2(ia.signed_auc[d]) << " |";
      md << "\n";
    }
  }
  md << "\n### Input tails (training inputs as the GP sees them)\n\n| input | kurtosis, plain "
        "scaling | max |u| plain | kurtosis, robust + asinh | max |u| robust "
        "|\n|---|---|---|---|---|\n";
  for (const InputTail& t : r.tails)
    md << "| " << t.name << " | " << f2(t.kurtosis_plain, "%.1f") << " | "
       << f2(t.max_plain, "%.1f") << " | " << f2(t.kurtosis_robust, "%.1f") << " | "
       << f2(t.max_robust, "%.1f") << " |\n";
  md << "\n### Kin-GP-VE against DEM-Kin (rigid ground, degrees)\n\nRMS of their difference, and "
        "each against the simulator's configuration on the undeformed terrain at the true pose.\n\n"
     << "| log | states | angle | RMS(Kin-GP-VE - DEM-Kin) | DEM-Kin vs rigid truth | Kin-GP-VE vs "
        "rigid truth |\n|---|---|---|---|---|---|\n";
  for (const KinVsDem& k : r.kin_vs_dem)
    for (int a = 0; a < kNumAngles; ++a)
      md << "| " << stem_of(k.log) << " | " << k.n << " | " << kShort[a] << " | "
         << f2(k.rms_diff[a]) << " | " << f2(k.dem_vs_truth_rigid[a]) << " | "
         << f2(k.kin_vs_truth_rigid[a]) << " |\n";
  md << "\n### Where DEM-Kin's error on rigid ground comes from (degrees, RMS)\n\nPer state: "
        "DEM-Kin at the rover's pose against the simulator's rigid configuration (total); the "
        "kinematic model's part, DEM-Kin on the simulator's true terrain (cell means at the "
        "map's resolution) at the true pose against that configuration (ground rutted by an "
        "earlier leg counts here too); the map's part, DEM-Kin on the rover's map at the true "
        "pose against DEM-Kin on the true terrain (the map is built from the rover's own "
        "poses, so their error when it was mapped counts here); the pose's part, DEM-Kin at the "
        "rover's pose against the true pose on that map. Without the true terrain beside a log "
        "the model's part is `–` and the map's includes it. Materials with fewer than 50 "
        "states are left out.\n\n"
     << "| log | ground under the wheels | states | roll: total · model · map · pose | pitch | "
        "bogie L | bogie R |\n|---|---|---|---|---|---|---|\n";
  for (const RigidErrorSplit& e : r.rigid_error_split) {
    if (e.n < 50) continue;
    md << "| " << stem_of(e.log) << " | " << (e.material < 0 ? "all" : split_name(2, e.material))
       << " | " << e.n;
    for (int a = 0; a < kNumAngles; ++a)
      md << " | " << f2(e.total[a]) << " · " << (e.has_model ? f2(e.model[a]) : "–") << " · "
         << f2(e.map[a]) << " · " << f2(e.pose[a]);
    md << " |\n";
  }
  if (r.exact.done) {
    const ExactVsSparse& e = r.exact;
    md << "\n### PITC against the exact GP\n\nThe reference row's hyperparameters, a random subset "
          "of "
       << e.states << " training states, both posteriors built on it (" << f2(e.seconds, "%.0f")
       << " s). Log marginal likelihood per output value: PITC " << f2(e.pitc_lml, "%.4f")
       << ", exact " << f2(e.exact_lml, "%.4f") << ". RMSE [deg] of the correction on `"
       << e.eval_log
       << "` (all states):\n\n| angle | Kin-GP-VE | PITC | exact |\n|---|---|---|---|\n";
    for (int a = 0; a < kNumAngles; ++a)
      md << "| " << kShort[a] << " | " << f2(e.rmse_kin[a]) << " | " << f2(e.rmse_pitc[a]) << " | "
         << f2(e.rmse_exact[a]) << " |\n";
  }
}

}  // namespace

void write_study(const StudyResult& r, const StudyOptions& o, const Config& cfg) {
  (void)cfg;
  const std::vector<std::string> st = stems(o.eval_logs);
  std::ostringstream md;
  header_section(r, o, md);
  rows_section(r, md);
  criteria_section(r, st, md);
  bounds_section(r, st, md);
  reference_learner_section(r, st, md);
  planted_section(r, st, md);
  held_out_section(r, st, md);
  appearance_section(r, md);
  sensitivity_section(r, md);
  diagnosis_section(r, o, md);
  md << "\nEvery number above is in `study.csv` (score cells), `deform.csv` and "
        "`reliability.csv`.\n";

  std::vector<std::string> files;
  std::string cells, deform, rel;
  csv_cells(r, &cells);
  csv_deform(r, &deform, &rel);
  const std::string body = md.str(), rec = record_yaml(r, o);
  write_directory_atomically(o.out_dir, o.force, [&](const std::string& tmp) {
    write_file_atomically(tmp + "/study.md", body, false);
    write_file_atomically(tmp + "/study.csv", cells, false);
    write_file_atomically(tmp + "/deform.csv", deform, false);
    write_file_atomically(tmp + "/reliability.csv", rel, false);
    write_file_atomically(tmp + "/study.yaml", rec, false);
    for (size_t li = 0; li < r.scores.size(); ++li) figures(r, tmp, li, st[li], &files);
  });
}

}  // namespace r2d
