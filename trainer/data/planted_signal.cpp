#include "data/planted_signal.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <random>

#include "core/r2d_tte.hpp"

namespace r2d {

namespace {

// Kin-GP-VE pitch and its curvature: the paper's inputs 2 and 3.
bool pitch_inputs(const ExperienceRecord& r, double* pitch, double* curv) {
  double x[kR2dMaxInputs];
  if (!r.rigid.dem.valid || !r2d_features(r.rigid, x)) return false;
  *pitch = x[2];
  *curv = x[3];
  return true;
}

double median_of(std::vector<double> v) {
  if (v.empty()) return 0;
  const size_t h = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(h), v.end());
  return v[h];
}

double mad_of(const std::vector<double>& v, double m) {
  std::vector<double> d(v.size());
  for (size_t i = 0; i < v.size(); ++i) d[i] = std::fabs(v[i] - m);
  const double s = median_of(d);
  return s > 0 ? s : 1e-6;
}

}  // namespace

bool parse_plant(const std::string& text, PlantSpec* s, std::string* error) {
  const size_t colon = text.find(':');
  const std::string kind = text.substr(0, colon);
  if (kind == "bogie") {
    s->kind = PlantKind::kBogie;
    s->rms = 2.0 * M_PI / 180;
  } else if (kind == "noise") {
    s->kind = PlantKind::kNoise;
    s->rms = 1.0 * M_PI / 180;
  } else {
    *error = "--plant '" + text + "': expected bogie[:RMS_DEG] or noise[:SIGMA_DEG]";
    return false;
  }
  if (colon != std::string::npos) {
    const std::string v = text.substr(colon + 1);
    char* end = nullptr;
    const double deg = std::strtod(v.c_str(), &end);
    if (end == v.c_str() || *end != '\0' || !(deg > 0 && deg <= 30)) {
      *error = "--plant '" + text + "': the size must be in (0, 30] degrees";
      return false;
    }
    s->rms = deg * M_PI / 180;
  }
  return true;
}

std::string plant_name(const PlantSpec& s) {
  char b[64];
  std::snprintf(b, sizeof b, "%s:%.2g", s.kind == PlantKind::kBogie ? "bogie" : "noise",
                s.rms * 180 / M_PI);
  return s.kind == PlantKind::kNone ? "none" : b;
}

double PlantedFunction::bogie_offset(const ExperienceRecord& r) const {
  double pitch = 0, curv = 0;
  if (spec.kind != PlantKind::kBogie || !pitch_inputs(r, &pitch, &curv)) return 0;
  const double ramp = std::clamp((pitch - pitch_median) / pitch_mad, 0.0, 1.0);
  return gain * ramp * std::tanh(curv / curv_scale);
}

PlantedFunction planted_function(const std::vector<ExperienceRecord>& train, const PlantSpec& s) {
  PlantedFunction f;
  f.spec = s;
  if (s.kind != PlantKind::kBogie) return f;
  std::vector<double> p, c;
  for (const ExperienceRecord& r : train) {
    double pitch = 0, curv = 0;
    if (!pitch_inputs(r, &pitch, &curv)) continue;
    p.push_back(pitch);
    c.push_back(curv);
  }
  f.pitch_median = median_of(p);
  f.pitch_mad = mad_of(p, f.pitch_median);
  f.curv_scale = mad_of(c, median_of(c));
  f.gain = 1;
  double ss = 0;
  for (const ExperienceRecord& r : train) {
    const double g = f.bogie_offset(r);
    if (g == 0) continue;
    ss += g * g;
    ++f.planted_states;
  }
  f.gain = f.planted_states > 0 ? s.rms / std::sqrt(ss / static_cast<double>(f.planted_states)) : 0;
  return f;
}

void plant(const PlantedFunction& f, std::vector<ExperienceRecord>* recs, unsigned stream) {
  std::mt19937 rng(f.spec.seed * 7919u + stream);
  std::normal_distribution<double> n01(0, 1);
  for (ExperienceRecord& r : *recs) {
    Angles add{};
    if (f.spec.kind == PlantKind::kBogie) {
      add[2] = f.bogie_offset(r);
    } else if (f.spec.kind == PlantKind::kNoise) {
      for (double& a : add) a = f.spec.rms * n01(rng);
    }
    for (int a = 0; a < kNumAngles; ++a) {
      r.experienced[a] += add[a];
      r.planted[a] += add[a];
    }
  }
}

}  // namespace r2d
