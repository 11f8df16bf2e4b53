#include "data/state_table.hpp"

#include <cmath>
#include <cstdio>

#include "core/experience/experience_residual.hpp"
#include "core/file_output.hpp"
#include "data/dataset.hpp"

namespace r2d {

namespace {

const char* const kWheel[6] = {"lf", "lm", "lr", "rf", "rm", "rr"};

void add_angles(std::vector<std::string>* c, const std::string& prefix) {
  for (int a = 0; a < kNumAngles; ++a) c->push_back(prefix + kAngleNames[a]);
}

}  // namespace

bool paper_label(const ExperienceRecord& r, double threshold) {
  return deformation_observed(r.rigid.gp.mean, r.experienced, threshold);
}

bool truth_label(const ExperienceRecord& r, double threshold) {
  return r.has_truth && deformation_observed(r.truth_rigid, r.truth_deformed, threshold);
}

std::vector<StatePrediction> predict_states(const std::vector<ExperienceRecord>& recs,
                                            R2dTte* model, const KinGpVeParams& rigid) {
  std::vector<StatePrediction> out(recs.size());
  R2dPrediction p;
  for (size_t i = 0; i < recs.size(); ++i) {
    const ExperienceRecord& r = recs[i];
    StatePrediction& s = out[i];
    s.dem = angles_of(r.rigid.dem);
    for (int a = 0; a < kNumAngles; ++a) {
      s.kin[a] = r.rigid.gp.mean[a];
      s.kin_sd[a] = std::sqrt(rigid_var(rigid.kernel[a], r.rigid, a));
    }
    double x[kR2dMaxInputs];
    const R2dInputSet set = model ? model->model().inputs : R2dInputSet::kPaper;
    s.valid = r.rigid.dem.valid && record_inputs(r, set, x);
    s.r2d = s.kin;
    s.r2d_sd = s.kin_sd;
    if (model != nullptr && s.valid) {
      model->predict_inputs(x, r.rigid, true, &p);
      s.r2d = p.deform;
      s.r2d_sd = p.deform_sd;
      s.p_deform = p.p_deform;
    }
  }
  return out;
}

std::vector<std::string> state_csv_columns() {
  std::vector<std::string> c = {"log", "utime", "t", "x", "y", "yaw", "heading_bin", "gx", "gy"};
  for (int d = 0; d < kR2dPaperInputs; ++d)
    c.push_back(std::string("in_") + r2d_input_name(R2dInputSet::kPaper, d));
  c.push_back("dem_valid");
  c.push_back("dem_known_fraction");
  add_angles(&c, "dem_");
  c.push_back("kin_samples");
  add_angles(&c, "kin_");
  add_angles(&c, "kin_sd_");
  c.push_back("r2d_valid");
  add_angles(&c, "r2d_");
  add_angles(&c, "r2d_sd_");
  c.push_back("p_deform");
  add_angles(&c, "exp_");
  c.push_back("attitude_sd");
  c.push_back("has_truth");
  c.push_back("true_x");
  c.push_back("true_y");
  c.push_back("true_yaw");
  add_angles(&c, "truth_");
  add_angles(&c, "truth_rigid_");
  c.push_back("label_paper");
  c.push_back("label_truth");
  for (const char* w : kWheel) c.push_back(std::string("material_") + w);
  for (const char* w : kWheel) c.push_back(std::string("sinkage_") + w);
  c.push_back("seen_distance");
  c.push_back("seen_age");
  c.push_back("dem_true_pose_valid");
  add_angles(&c, "dem_true_pose_");
  c.push_back("dem_true_terrain_valid");
  add_angles(&c, "dem_true_terrain_");
  // DEM-Kin's own uncertainty from the map under its wheels (dem_kin.hpp).
  add_angles(&c, "dem_map_sd_");
  add_angles(&c, "dem_footprint_sd_");
  // What the ground looked like (appearance_descriptors.hpp; empty without colour).
  c.push_back("appearance_valid");
  for (const char* n : kAppearanceDescriptorNames) c.push_back(std::string("app_") + n);
  return c;
}

void write_state_csv(const std::string& path, const std::vector<ExperienceRecord>& recs,
                     const std::vector<StatePrediction>& pred, const std::vector<std::string>& logs,
                     double threshold, bool force) {
  std::string o;
  const auto cols = state_csv_columns();
  for (size_t i = 0; i < cols.size(); ++i) {
    if (i) o += ',';
    o += cols[i];
  }
  o += '\n';
  char b[64];
  auto num = [&](double v) {
    o += ',';
    if (std::isfinite(v)) {
      std::snprintf(b, sizeof b, "%.9g", v);
      o += b;
    }  // an empty field: no value
  };
  auto integer = [&](long long v) {
    std::snprintf(b, sizeof b, ",%lld", v);
    o += b;
  };
  auto angles = [&](const Angles& v) {
    for (double x : v) num(x);
  };
  const int64_t t0 = recs.empty() ? 0 : recs.front().utime;
  for (size_t i = 0; i < recs.size(); ++i) {
    const ExperienceRecord& r = recs[i];
    const StatePrediction& p = pred[i];
    const std::string& name =
        r.log_index >= 0 && static_cast<size_t>(r.log_index) < logs.size() ? logs[r.log_index] : "";
    // Log names are paths: quote them only if they could break the CSV.
    if (name.find_first_of(",\"\n") != std::string::npos) {
      o += '"';
      for (char ch : name) o += ch == '"' ? std::string("\"\"") : std::string(1, ch);
      o += '"';
    } else {
      o += name;
    }
    integer(r.utime);
    num(static_cast<double>(r.utime - t0) * 1e-6);
    num(r.x);
    num(r.y);
    num(r.yaw);
    integer(r.rigid.bin);
    integer(r.rigid.gx);
    integer(r.rigid.gy);
    double x[kR2dPaperInputs];
    const bool has_x = r2d_features(r.rigid, x);
    for (int d = 0; d < kR2dPaperInputs; ++d) num(has_x ? x[d] : NAN);
    integer(r.rigid.dem.valid);
    num(r.rigid.dem.known_fraction);
    angles(p.dem);
    integer(r.rigid.gp.samples);
    angles(r.rigid.gp.samples > 0 ? p.kin : Angles{NAN, NAN, NAN, NAN});
    angles(r.rigid.gp.samples > 0 ? p.kin_sd : Angles{NAN, NAN, NAN, NAN});
    integer(p.valid);
    const Angles none{NAN, NAN, NAN, NAN};
    angles(p.valid ? p.r2d : none);
    angles(p.valid ? p.r2d_sd : none);
    num(p.valid ? p.p_deform : NAN);
    angles(r.experienced);
    num(std::sqrt(r.attitude_var));
    integer(r.has_truth);
    num(r.has_truth ? r.true_x : NAN);
    num(r.has_truth ? r.true_y : NAN);
    num(r.has_truth ? r.true_yaw : NAN);
    angles(r.has_truth ? r.truth_deformed : none);
    angles(r.has_truth ? r.truth_rigid : none);
    integer(paper_label(r, threshold));
    if (r.has_truth) {
      integer(truth_label(r, threshold));
    } else {
      o += ',';
    }
    for (int w = 0; w < 6; ++w) {
      if (r.has_truth) {
        integer(r.material[w]);
      } else {
        o += ',';
      }
    }
    for (int w = 0; w < 6; ++w) num(r.has_truth ? r.sinkage[w] : NAN);
    num(r.seen_distance);
    num(r.seen_age);
    if (r.has_truth) {
      integer(r.dem_true_pose_valid);
    } else {
      o += ',';
    }
    angles(r.has_truth && r.dem_true_pose_valid ? r.dem_true_pose : none);
    if (r.has_truth) {
      integer(r.dem_true_terrain_valid);
    } else {
      o += ',';
    }
    angles(r.has_truth && r.dem_true_terrain_valid ? r.dem_true_terrain : none);
    Angles map_sd = none, foot_sd = none;
    if (r.rigid.dem.valid)
      for (int a = 0; a < kNumAngles; ++a) {
        map_sd[a] = std::sqrt(r.rigid.dem.map_var[a]);
        foot_sd[a] = std::sqrt(r.rigid.dem.footprint_angle_var[a]);
      }
    angles(map_sd);
    angles(foot_sd);
    integer(r.rigid.appearance_valid);
    for (int k = 0; k < kAppearanceDescriptors; ++k)
      num(r.rigid.appearance_valid ? r.rigid.appearance[k] : NAN);
    o += '\n';
  }
  write_file_atomically(path, o, force);
}

}  // namespace r2d
