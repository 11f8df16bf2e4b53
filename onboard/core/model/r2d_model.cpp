#include "r2d_model.hpp"

#include <unistd.h>

#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <opencv2/core/persistence.hpp>
#include <sstream>

#include "core/appearance/appearance_descriptors.hpp"
#include "core/file_output.hpp"
#include "core/kinematics/terrain_descriptors.hpp"

namespace r2d {

const std::array<const char*, kR2dOutputs> kR2dOutputNames = {"roll", "pitch", "bogie_left",
                                                              "bogie_right", "deformation"};

namespace {

const char* const kPaperNames[kR2dPaperInputs] = {
    "roll",       "roll_curv",       "pitch",       "pitch_curv",
    "bogie_left", "bogie_left_curv", "bogie_right", "bogie_right_curv"};
// What each set adds after the paper's inputs.
const char* const kOracleNames[] = {"sinkage_lf",       "sinkage_lm",         "sinkage_lr",
                                    "sinkage_rf",       "sinkage_rm",         "sinkage_rr",
                                    "share_loose_sand", "share_unstable_rock"};
constexpr int kOracleExtra = static_cast<int>(sizeof kOracleNames / sizeof kOracleNames[0]);
static_assert(kR2dPaperInputs + kOracleExtra <= kR2dMaxInputs, "raise kR2dMaxInputs");
static_assert(kR2dPaperInputs + kTerrainDescriptors <= kR2dMaxInputs, "raise kR2dMaxInputs");
static_assert(kR2dPaperInputs + kAppearanceDescriptors <= kR2dMaxInputs, "raise kR2dMaxInputs");

}  // namespace

int r2d_input_count(R2dInputSet s) {
  switch (s) {
    case R2dInputSet::kOracle: return kR2dPaperInputs + kOracleExtra;
    case R2dInputSet::kExtended: return kR2dPaperInputs + kTerrainDescriptors;
    case R2dInputSet::kAppearance: return kR2dPaperInputs + kAppearanceDescriptors;
    default: return kR2dPaperInputs;
  }
}

const char* r2d_input_name(R2dInputSet s, int d) {
  if (d < 0 || d >= r2d_input_count(s)) return "?";
  if (d < kR2dPaperInputs) return kPaperNames[d];
  switch (s) {
    case R2dInputSet::kOracle: return kOracleNames[d - kR2dPaperInputs];
    case R2dInputSet::kAppearance: return kAppearanceDescriptorNames[d - kR2dPaperInputs];
    default: return kTerrainDescriptorNames[d - kR2dPaperInputs];
  }
}

const char* r2d_input_set_not_onboard(R2dInputSet s) {
  switch (s) {
    case R2dInputSet::kOracle: return "needs the simulator's truth (a trainer-only study model)";
    default: return "";
  }
}

const char* r2d_input_set_name(R2dInputSet s) {
  switch (s) {
    case R2dInputSet::kOracle: return "oracle";
    case R2dInputSet::kExtended: return "extended";
    case R2dInputSet::kAppearance: return "appearance";
    default: return "paper";
  }
}

bool parse_r2d_input_set(const std::string& name, R2dInputSet* out) {
  if (name == "paper") {
    *out = R2dInputSet::kPaper;
  } else if (name == "extended") {
    *out = R2dInputSet::kExtended;
  } else if (name == "oracle") {
    *out = R2dInputSet::kOracle;
  } else if (name == "appearance") {
    *out = R2dInputSet::kAppearance;
  } else {
    return false;
  }
  return true;
}

namespace {

constexpr char kMagic[8] = {'R', '2', 'D', 'P', 'O', 'S', 'T', '1'};

std::string num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

template <typename It>
std::string seq(It a, It b) {
  std::string s = "[";
  for (It i = a; i != b; ++i) s += (i == a ? " " : ", ") + num(*i);
  return s + " ]";
}

std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ModelError(path + ": cannot be read");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void put_u32(std::string* s, uint32_t v) { s->append(reinterpret_cast<const char*>(&v), 4); }
void put_f64s(std::string* s, const double* v, size_t n) {
  s->append(reinterpret_cast<const char*>(v), n * sizeof(double));
}

}  // namespace

std::string encode_posterior(const gp::PitcPosterior& p) {
  const uint32_t m = static_cast<uint32_t>(p.Z.rows()), D = static_cast<uint32_t>(p.Z.cols());
  const uint32_t M = m * static_cast<uint32_t>(p.params.R);
  std::string s(kMagic, sizeof kMagic);
  put_u32(&s, kR2dModelFormatVersion);
  put_u32(&s, static_cast<uint32_t>(p.params.Q));
  put_u32(&s, static_cast<uint32_t>(p.params.R));
  put_u32(&s, D);
  put_u32(&s, m);
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Z = p.Z, Luu = p.Luu,
                                                                               LA = p.LA;
  put_f64s(&s, Z.data(), static_cast<size_t>(m) * D);
  put_f64s(&s, p.w.data(), M);
  put_f64s(&s, Luu.data(), static_cast<size_t>(M) * M);
  put_f64s(&s, LA.data(), static_cast<size_t>(M) * M);
  Fnv1a64 h;
  h.add(s.data(), s.size());
  s.append(reinterpret_cast<const char*>(&h.h), sizeof h.h);
  return s;
}

namespace {

std::string format_model_yaml(const R2dModel& m, const Config& cfg, const std::string& post_sum,
                              size_t post_bytes) {
  const gp::ConvParams& p = m.posterior.params;
  std::ostringstream o;
  o << "%YAML:1.0\n---\n"
    << "# R2D-TTE model written by r2d-train fit. Radians; inputs are scaled as\n"
    << "# input_scaling says and outputs by output_mean / output_std.\n"
    << "format: r2d-tte-model\n"
    << "format_version: " << kR2dModelFormatVersion << "\n"
    << "config_hash: \"" << hex64(model_relevant_hash(cfg)) << "\"\n"
    << "# inputs: which the GP sees (paper | oracle; an oracle model needs the\n"
    << "# simulator's truth and is refused onboard), and per input how a raw value\n"
    << "# becomes the GP's: z = (x - center) / scale, asinh(z) if squash, then\n"
    << "# (z - mean) / sd; [lo, hi] is the range training covered.\n"
    << "inputs: " << r2d_input_set_name(m.inputs) << "\n"
    << "input_names: [";
  for (int i = 0; i < m.input_count(); ++i) o << (i ? ", " : " ") << r2d_input_name(m.inputs, i);
  o << " ]\ninput_scaling:\n";
  for (const R2dInputScaling& c : m.scaling) {
    o << "  - { center: " << num(c.center) << ", scale: " << num(c.scale)
      << ", squash: " << (c.squash ? 1 : 0) << ", mean: " << num(c.mean) << ", sd: " << num(c.sd)
      << ", lo: " << num(c.lo) << ", hi: " << num(c.hi) << " }\n";
  }
  o << "outputs: [";
  for (int i = 0; i < kR2dOutputs; ++i) o << (i ? ", " : " ") << kR2dOutputNames[i];
  o << " ]\n"
    << "# outputs 0-3 are the experienced angle minus Kin-GP-VE's; output 4 is the\n"
    << "# deformation label; P(deform) = 1 / (1 + exp(-(a_linear mu_linear + a mu_gp +\n"
    << "# b))), mu_* the two parts of its mean.\n"
    << "deform_threshold: " << num(m.deform_threshold) << "\n"
    << "deform_link: { a_linear: " << num(m.link_a_linear) << ", a: " << num(m.link_a)
    << ", b: " << num(m.link_b) << " }\n"
    << "output_mean: " << seq(m.out_mean.begin(), m.out_mean.end()) << "\n"
    << "output_std: " << seq(m.out_std.begin(), m.out_std.end()) << "\n"
    << "# each output's linear part (normalised units): per output an intercept, then\n"
    << "# one slope per input; the GP models what it leaves\n"
    << "linear_mean: " << seq(m.linear.begin(), m.linear.end()) << "\n"
    << "# per angle: mean = Kin-GP-VE + shrink_linear[b] * linear part + shrink[b] * GP\n"
    << "# part, b the bin of rho = v / v_prior (the GP's variance of the correction at\n"
    << "# the state over its prior): bin b holds edges[b-1] < rho <= edges[b];\n"
    << "# variance = gp * v + rigid * s_rigid^2 + deform * P(deform) + floor (rad^2),\n"
    << "# fitted on held-out folds\n"
    << "calibration:\n";
  for (int a = 0; a < 4; ++a) {
    const R2dAngleCalibration& c = m.calibration[a];
    const size_t nb = static_cast<size_t>(c.bins);
    o << "  " << kR2dOutputNames[a] << ": { edges: " << seq(c.edge.begin(), c.edge.begin() + nb - 1)
      << ", shrink_linear: " << seq(c.shrink_linear.begin(), c.shrink_linear.begin() + nb)
      << ", shrink: " << seq(c.shrink.begin(), c.shrink.begin() + nb) << ",\n    gp: " << num(c.gp)
      << ", rigid: " << num(c.rigid) << ", deform: " << num(c.deform) << ", floor: " << num(c.floor)
      << " }\n";
  }
  {
    const ExperienceKernel& e = m.experience;
    o << "# the residual field of the rover's own experience: one squared-exponential\n"
      << "# shape (m, rad chord), a variance and a site noise per output (rad^2; label last),\n"
      << "# and the share of each output's correction that held up on the training logs\n"
      << "experience_kernel: { learnt: " << (m.has_experience ? 1 : 0)
      << ", length_xy: " << num(e.length_xy) << ", length_yaw: " << num(e.length_yaw)
      << ",\n    signal_var: " << seq(e.signal_var.begin(), e.signal_var.end())
      << ",\n    noise_var: " << seq(e.noise_var.begin(), e.noise_var.end())
      << ",\n    share: " << seq(e.share.begin(), e.share.end()) << " }\n";
  }
  {
    const AppearanceKernel& a = m.appearance_experience;
    o << "# the rover's experience keyed by appearance: each descriptor's unit, the\n"
      << "# squared-exponential's length in those units, per output the prior count\n"
      << "# and the share of the correction that held up on the training logs\n"
      << "appearance_experience: { learnt: " << (m.has_appearance_experience ? 1 : 0)
      << ", length: " << num(a.length) << ",\n    scale: " << seq(a.scale.begin(), a.scale.end())
      << ",\n    prior_count: " << seq(a.prior_count.begin(), a.prior_count.end())
      << ",\n    share: " << seq(a.share.begin(), a.share.end()) << " }\n";
  }
  {
    const R2dBounds& b = m.bounds;
    std::vector<double> d, r;
    for (int k = 0; k < kBoundKinds; ++k)
      for (int l = 0; l < kBoundLevels; ++l) {
        for (int g = 0; g < kBoundGroups; ++g)
          d.insert(d.end(), b.deform[k][l][g].begin(), b.deform[k][l][g].end());
        r.insert(r.end(), b.rigid[k][l].begin(), b.rigid[k][l].end());
      }
    o << "# bounds: mean +- k sigma (angles), margin - k sigma (tip-over margin), k\n"
      << "# split-conformal on the held-out folds (calibrated: 0 = the normal\n"
      << "# distribution's). deform: per kind [marginal, worst_ground], per confidence,\n"
      << "# per group of P(deform) (below, at or above group_split), per quantity [roll,\n"
      << "# pitch, bogie_left, bogie_right, tip_margin]; rigid: Kin-GP-VE's, per kind,\n"
      << "# confidence and quantity. rows: held-out states behind each group (of them\n"
      << "# labelled deformed: deformed_rows); com_xyz: the centre of mass the margin's\n"
      << "# were calibrated with\n"
      << "bounds: { calibrated: " << (b.calibrated ? 1 : 0)
      << ", margin_calibrated: " << (b.margin_calibrated ? 1 : 0)
      << ", com_xyz: " << seq(b.com_xyz.begin(), b.com_xyz.end())
      << ",\n    confidence: " << seq(kBoundConfidence.begin(), kBoundConfidence.end())
      << ", group_split: " << num(kBoundGroupSplit) << ",\n    rows: [ " << b.rows[0] << ", "
      << b.rows[1] << " ], deformed_rows: [ " << b.deformed_rows[0] << ", " << b.deformed_rows[1]
      << " ], rigid_rows: " << b.rigid_rows << ",\n    deform: " << seq(d.begin(), d.end())
      << ",\n    rigid: " << seq(r.begin(), r.end()) << " }\n";
  }
  o << "fallback: { enabled: " << (m.fallback.enabled ? 1 : 0)
    << ", width: " << num(m.fallback.width) << ", base_rate: " << num(m.fallback.base_rate)
    << " }\n"
    << "gp:\n"
    << "  latent_functions: " << p.R << "\n"
    << "  inducing_inputs: " << m.posterior.Z.rows() << "\n"
    << "  S: " << seq(p.S.begin(), p.S.end()) << "\n"
    << "  log_len: " << seq(p.log_len.begin(), p.log_len.end()) << "\n"
    << "  log_lat: " << seq(p.log_lat.begin(), p.log_lat.end()) << "\n"
    << "  log_noise: " << seq(p.log_noise.begin(), p.log_noise.end()) << "\n"
    << "  jitter_uu: " << num(m.posterior.jitter_uu) << "\n"
    << "posterior:\n"
    << "  file: posterior.bin\n"
    << "  bytes: " << post_bytes << "\n"
    << "  fnv1a64: \"" << post_sum << "\"\n"
    << "training:\n  logs: [";
  for (size_t i = 0; i < m.training.logs.size(); ++i)
    o << (i ? ", " : " ") << yaml_quoted(m.training.logs[i]);
  o << " ]\n"
    << "  states: " << m.training.states << "\n"
    << "  unique_inputs: " << m.training.unique_inputs << "\n"
    << "  deformed: " << m.training.deformed << "\n"
    << "  optimised_on: " << m.training.optimised_on << "\n"
    << "  lml_per_point: " << num(m.training.lml_per_point) << "\n"
    << "  fit_seconds: " << num(m.training.fit_seconds) << "\n"
    << "  restarts: " << m.training.restarts << "\n"
    << "  seed: " << m.training.seed << "\n"
    << "  folds: " << m.training.folds << "\n"
    << "  label: " << m.training.label << "\n";
  const std::string body = o.str();
  return body + checksum_line(body);
}

}  // namespace

void write_r2d_model(const std::string& dir, R2dModel* m, const Config& cfg, bool force) {
  if (m->input_count() != r2d_input_count(m->inputs) || m->posterior.params.D != m->input_count() ||
      m->posterior.Z.cols() != m->input_count() ||
      !(m->linear.empty() ||
        m->linear.size() == static_cast<size_t>(kR2dOutputs) * (m->input_count() + 1)))
    throw std::logic_error("write_r2d_model: input scaling, input set and posterior disagree");
  const std::string post = encode_posterior(m->posterior);
  uint64_t sum;
  std::memcpy(&sum, post.data() + post.size() - 8, 8);
  m->id = hex64(sum);
  m->config_hash = model_relevant_hash(cfg);
  write_directory_atomically(dir, force, [&](const std::string& tmp) {
    write_file_atomically(tmp + "/posterior.bin", post, false);
    write_kin_gp_ve(tmp + "/kin_gp_ve.yaml", m->rigid, cfg, false);
    write_file_atomically(tmp + "/model.yaml", format_model_yaml(*m, cfg, m->id, post.size()),
                          false);
  });
}

namespace {

template <size_t N>
void read_array(const cv::FileNode& n, const std::string& path, const char* name,
                std::array<double, N>* out) {
  if (!n.isSeq() || n.size() != N)
    throw ModelError(path + ": " + name + ": expected " + std::to_string(N) + " numbers");
  for (size_t i = 0; i < N; ++i) (*out)[i] = static_cast<double>(n[static_cast<int>(i)]);
}

std::vector<double> read_vector(const cv::FileNode& n, const std::string& path, const char* name,
                                size_t expect) {
  if (!n.isSeq() || n.size() != expect)
    throw ModelError(path + ": " + name + ": expected " + std::to_string(expect) + " numbers");
  std::vector<double> v(expect);
  for (size_t i = 0; i < expect; ++i) {
    v[i] = static_cast<double>(n[static_cast<int>(i)]);
    if (!std::isfinite(v[i])) throw ModelError(path + ": " + name + ": not finite");
  }
  return v;
}

}  // namespace

static R2dModel read_r2d_model(const std::string& dir, const Config& cfg, bool for_onboard) {
  R2dModel m;
  m.rigid = load_kin_gp_ve(dir + "/kin_gp_ve.yaml", cfg);
  const std::string ypath = dir + "/model.yaml";
  const std::string body = verify_checksum(ypath, read_all(ypath));
  cv::FileStorage fsx;
  try {
    fsx.open(body, cv::FileStorage::READ | cv::FileStorage::MEMORY);
  } catch (const std::exception&) {
    throw ModelError(ypath + ": not valid YAML");
  }
  const cv::FileNode root = fsx.root();
  auto need = [&](const cv::FileNode& parent, const char* name) {
    const cv::FileNode n = parent[name];
    if (n.empty()) throw ModelError(ypath + ": " + name + ": missing");
    return n;
  };
  if (static_cast<std::string>(need(root, "format")) != "r2d-tte-model")
    throw ModelError(ypath + ": format: not an r2d-tte-model file");
  const int version = static_cast<int>(need(root, "format_version"));
  if (version < kR2dOldestModelFormatVersion || version > kR2dModelFormatVersion)
    throw ModelError(ypath + ": format_version " + std::to_string(version) + " (this build reads " +
                     std::to_string(kR2dOldestModelFormatVersion) + " to " +
                     std::to_string(kR2dModelFormatVersion) + ")");
  const std::string h = static_cast<std::string>(need(root, "config_hash"));
  m.config_hash = std::strtoull(h.c_str(), nullptr, 16);
  if (m.config_hash != model_relevant_hash(cfg))
    throw ModelError(ypath + ": config_hash " + h + " is not this configuration's (" +
                     hex64(model_relevant_hash(cfg)) + " from " + cfg.source + ")");
  const std::string set = static_cast<std::string>(need(root, "inputs"));
  if (!parse_r2d_input_set(set, &m.inputs))
    throw ModelError(ypath + ": inputs: unknown input set '" + set + "'");
  if (for_onboard && !r2d_input_set_onboard(m.inputs))
    throw ModelError(ypath + ": inputs: '" + set + "' " + r2d_input_set_not_onboard(m.inputs) +
                     "; r2d-onboard cannot compute its inputs");
  if (for_onboard && set != cfg.model_inputs)
    throw ModelError(ypath + ": inputs: the model takes '" + set + "' inputs, " + cfg.source +
                     " asks for '" + cfg.model_inputs + "' (model.inputs)");
  const int D = r2d_input_count(m.inputs);
  const cv::FileNode names = need(root, "input_names");
  if (!names.isSeq() || static_cast<int>(names.size()) != D)
    throw ModelError(ypath + ": input_names: expected " + std::to_string(D) + " names for '" + set +
                     "'");
  for (int d = 0; d < D; ++d)
    if (static_cast<std::string>(names[d]) != r2d_input_name(m.inputs, d))
      throw ModelError(ypath + ": input_names: " + std::to_string(d) + " is '" +
                       static_cast<std::string>(names[d]) + "', expected '" +
                       r2d_input_name(m.inputs, d) + "'");
  const cv::FileNode sc = need(root, "input_scaling");
  if (!sc.isSeq() || static_cast<int>(sc.size()) != D)
    throw ModelError(ypath + ": input_scaling: expected " + std::to_string(D) + " entries");
  auto finite = [&](const cv::FileNode& n, const char* key, const std::string& where) {
    const cv::FileNode v = n[key];
    if (v.empty() || !(v.isReal() || v.isInt()))
      throw ModelError(ypath + ": " + where + "." + key + ": missing");
    const double x = static_cast<double>(v);
    if (!std::isfinite(x)) throw ModelError(ypath + ": " + where + "." + key + ": not finite");
    return x;
  };
  for (int d = 0; d < D; ++d) {
    const std::string where = "input_scaling[" + std::to_string(d) + "]";
    R2dInputScaling c;
    c.center = finite(sc[d], "center", where);
    c.scale = finite(sc[d], "scale", where);
    c.squash = finite(sc[d], "squash", where) != 0;
    c.mean = finite(sc[d], "mean", where);
    c.sd = finite(sc[d], "sd", where);
    c.lo = finite(sc[d], "lo", where);
    c.hi = finite(sc[d], "hi", where);
    if (!(c.scale > 0) || !(c.sd > 0) || !(c.lo <= c.hi))
      throw ModelError(ypath + ": " + where + ": scale and sd must be > 0 and lo <= hi");
    m.scaling.push_back(c);
  }
  m.deform_threshold = static_cast<double>(need(root, "deform_threshold"));
  const cv::FileNode link = need(root, "deform_link");
  m.link_a = finite(link, "a", "deform_link");
  m.link_a_linear = finite(link, "a_linear", "deform_link");
  m.link_b = finite(link, "b", "deform_link");
  read_array(need(root, "output_mean"), ypath, "output_mean", &m.out_mean);
  read_array(need(root, "output_std"), ypath, "output_std", &m.out_std);
  for (double s : m.out_std)
    if (!(s > 0)) throw ModelError(ypath + ": output_std: must be > 0");
  {
    const cv::FileNode lin = need(root, "linear_mean");
    const size_t want = lin.size() == 0 ? 0 : static_cast<size_t>(kR2dOutputs) * (D + 1);
    m.linear = read_vector(lin, ypath, "linear_mean", want);
  }
  const cv::FileNode cal = need(root, "calibration");
  for (int a = 0; a < 4; ++a) {
    const std::string where = std::string("calibration.") + kR2dOutputNames[a];
    const cv::FileNode n = need(cal, kR2dOutputNames[a]);
    R2dAngleCalibration& c = m.calibration[a];
    if (version < 4) {
      // Format 3: one share of each part for every state.
      c.bins = 1;
      c.shrink[0] = finite(n, "shrink", where);
      c.shrink_linear[0] = finite(n, "shrink_linear", where);
    } else {
      const cv::FileNode sh = need(n, "shrink");
      if (!sh.isSeq() || sh.size() < 1 || sh.size() > static_cast<size_t>(kR2dMaxShareBins))
        throw ModelError(ypath + ": " + where + ".shrink: expected 1 to " +
                         std::to_string(kR2dMaxShareBins) + " shares");
      c.bins = static_cast<int>(sh.size());
      const size_t nb = static_cast<size_t>(c.bins);
      const std::vector<double> s = read_vector(sh, ypath, (where + ".shrink").c_str(), nb);
      const std::vector<double> sl =
          read_vector(need(n, "shrink_linear"), ypath, (where + ".shrink_linear").c_str(), nb);
      const std::vector<double> e =
          read_vector(need(n, "edges"), ypath, (where + ".edges").c_str(), nb - 1);
      std::copy(s.begin(), s.end(), c.shrink.begin());
      std::copy(sl.begin(), sl.end(), c.shrink_linear.begin());
      std::copy(e.begin(), e.end(), c.edge.begin());
      for (size_t b = 0; b + 1 < nb; ++b)
        if (!(e[b] > 0 && e[b] < 1) || (b > 0 && !(e[b] > e[b - 1])))
          throw ModelError(ypath + ": " + where + ".edges: must rise within (0, 1)");
    }
    c.gp = finite(n, "gp", where);
    c.rigid = finite(n, "rigid", where);
    c.deform = finite(n, "deform", where);
    c.floor = finite(n, "floor", where);
    for (int b = 0; b < c.bins; ++b)
      if (!(c.shrink[b] >= 0 && c.shrink[b] <= 1) ||
          !(c.shrink_linear[b] >= 0 && c.shrink_linear[b] <= 1))
        throw ModelError(ypath + ": " + where + ": shrinks must be in [0, 1]");
    if (c.gp < 0 || c.rigid < 0 || c.deform < 0 || c.floor < 0 || !(c.gp + c.rigid + c.floor > 0))
      throw ModelError(ypath + ": " + where + ": the variance terms must be >= 0 and not all zero");
  }
  {
    const cv::FileNode ek = need(root, "experience_kernel");
    m.has_experience = finite(ek, "learnt", "experience_kernel") != 0;
    ExperienceKernel& e = m.experience;
    e.length_xy = finite(ek, "length_xy", "experience_kernel");
    e.length_yaw = finite(ek, "length_yaw", "experience_kernel");
    read_array(need(ek, "signal_var"), ypath, "experience_kernel.signal_var", &e.signal_var);
    read_array(need(ek, "noise_var"), ypath, "experience_kernel.noise_var", &e.noise_var);
    read_array(need(ek, "share"), ypath, "experience_kernel.share", &e.share);
    if (m.has_experience) {
      bool ok = e.length_xy > 0 && e.length_yaw > 0;
      for (int q = 0; q < kExperienceOutputs; ++q)
        ok &= e.signal_var[q] >= 0 && e.noise_var[q] > 0 && std::isfinite(e.signal_var[q]) &&
              std::isfinite(e.noise_var[q]) && e.share[q] >= 0 && e.share[q] <= 1;
      if (!ok)
        throw ModelError(ypath +
                         ": experience_kernel: lengths and noises must be > 0, variances >= 0, "
                         "shares in [0, 1]");
    }
  }
  if (version >= 5) {
    const cv::FileNode an = need(root, "appearance_experience");
    m.has_appearance_experience = finite(an, "learnt", "appearance_experience") != 0;
    AppearanceKernel& a = m.appearance_experience;
    a.length = finite(an, "length", "appearance_experience");
    read_array(need(an, "scale"), ypath, "appearance_experience.scale", &a.scale);
    read_array(need(an, "prior_count"), ypath, "appearance_experience.prior_count", &a.prior_count);
    read_array(need(an, "share"), ypath, "appearance_experience.share", &a.share);
    if (m.has_appearance_experience) {
      try {
        a.check();
      } catch (const std::invalid_argument& e) {
        throw ModelError(ypath + ": " + e.what());
      }
    }
  }
  if (version >= 6) {
    const cv::FileNode bn = need(root, "bounds");
    R2dBounds& b = m.bounds;
    b.calibrated = finite(bn, "calibrated", "bounds") != 0;
    b.margin_calibrated = finite(bn, "margin_calibrated", "bounds") != 0;
    read_array(need(bn, "com_xyz"), ypath, "bounds.com_xyz", &b.com_xyz);
    const std::vector<double> conf =
        read_vector(need(bn, "confidence"), ypath, "bounds.confidence", kBoundLevels);
    for (int l = 0; l < kBoundLevels; ++l)
      if (bound_level(conf[static_cast<size_t>(l)]) != l)
        throw ModelError(ypath + ": bounds.confidence: this build's levels are 0.95 and 0.99");
    if (std::fabs(finite(bn, "group_split", "bounds") - kBoundGroupSplit) > 1e-9)
      throw ModelError(ypath + ": bounds.group_split: this build's is 0.5");
    const std::vector<double> rows = read_vector(need(bn, "rows"), ypath, "bounds.rows", 2);
    const std::vector<double> drows =
        read_vector(need(bn, "deformed_rows"), ypath, "bounds.deformed_rows", 2);
    for (int g = 0; g < kBoundGroups; ++g) {
      b.rows[g] = static_cast<long long>(rows[static_cast<size_t>(g)]);
      b.deformed_rows[g] = static_cast<long long>(drows[static_cast<size_t>(g)]);
    }
    b.rigid_rows = static_cast<long long>(finite(bn, "rigid_rows", "bounds"));
    const std::vector<double> d =
        read_vector(need(bn, "deform"), ypath, "bounds.deform",
                    kBoundKinds * kBoundLevels * kBoundGroups * kBoundQuantities);
    const std::vector<double> r = read_vector(need(bn, "rigid"), ypath, "bounds.rigid",
                                              kBoundKinds * kBoundLevels * kBoundQuantities);
    size_t i = 0, j = 0;
    for (int k = 0; k < kBoundKinds; ++k)
      for (int l = 0; l < kBoundLevels; ++l) {
        for (int g = 0; g < kBoundGroups; ++g)
          for (int q = 0; q < kBoundQuantities; ++q) b.deform[k][l][g][q] = d[i++];
        for (int q = 0; q < kBoundQuantities; ++q) b.rigid[k][l][q] = r[j++];
      }
    // A wider confidence never has a narrower bound; a multiplier is a
    // finite number, > 0 for an angle, >= 0 for the margin (one-sided: 0 is
    // the prediction itself).
    for (int q = 0; q < kBoundQuantities; ++q) {
      auto fine = [q](double k0, double k1) {
        return (q == kBoundMargin ? k0 >= 0 : k0 > 0) && k1 >= k0 && std::isfinite(k1);
      };
      bool ok = true;
      for (int k = 0; k < kBoundKinds; ++k) {
        ok &= fine(b.rigid[k][0][q], b.rigid[k][1][q]);
        for (int g = 0; g < kBoundGroups; ++g)
          ok &= fine(b.deform[k][0][g][q], b.deform[k][1][g][q]);
      }
      if (!ok)
        throw ModelError(ypath +
                         ": bounds: multipliers must be finite, > 0 and not smaller at 0.99 "
                         "than at 0.95 (" +
                         kBoundQuantityNames[q] + ")");
    }
  }
  const cv::FileNode fb = need(root, "fallback");
  m.fallback.enabled = finite(fb, "enabled", "fallback") != 0;
  m.fallback.width = finite(fb, "width", "fallback");
  m.fallback.base_rate = finite(fb, "base_rate", "fallback");
  if (!(m.fallback.width > 0) || !(m.fallback.base_rate >= 0 && m.fallback.base_rate <= 1))
    throw ModelError(ypath + ": fallback: width must be > 0 and base_rate in [0, 1]");
  const cv::FileNode g = need(root, "gp");
  const int R = static_cast<int>(need(g, "latent_functions"));
  const int mi = static_cast<int>(need(g, "inducing_inputs"));
  if (R < 1 || R > 16 || mi < 1 || mi > 4096)
    throw ModelError(ypath + ": gp: latent_functions or inducing_inputs out of range");
  gp::ConvParams p(kR2dOutputs, R, D);
  p.S = read_vector(need(g, "S"), ypath, "gp.S", p.S.size());
  p.log_len = read_vector(need(g, "log_len"), ypath, "gp.log_len", p.log_len.size());
  p.log_lat = read_vector(need(g, "log_lat"), ypath, "gp.log_lat", p.log_lat.size());
  p.log_noise = read_vector(need(g, "log_noise"), ypath, "gp.log_noise", p.log_noise.size());
  m.posterior.jitter_uu = static_cast<double>(need(g, "jitter_uu"));
  const cv::FileNode t = need(root, "training");
  for (const auto& l : t["logs"]) m.training.logs.push_back(static_cast<std::string>(l));
  // Counts are written as numbers; one out of range is refused, not converted
  // (converting it would be undefined behaviour; found by fuzzing).
  auto count = [&](const char* name) {
    const double v = static_cast<double>(t[name]);
    if (!(v >= 0 && v <= 9e15)) throw ModelError(ypath + ": training." + name + ": out of range");
    return static_cast<long long>(v);
  };
  m.training.states = count("states");
  m.training.unique_inputs = count("unique_inputs");
  m.training.deformed = count("deformed");
  m.training.optimised_on = count("optimised_on");
  m.training.lml_per_point = static_cast<double>(t["lml_per_point"]);
  m.training.fit_seconds = static_cast<double>(t["fit_seconds"]);
  m.training.restarts = static_cast<int>(t["restarts"]);
  m.training.seed = static_cast<unsigned>(static_cast<int>(t["seed"]));
  m.training.folds = static_cast<int>(t["folds"]);
  m.training.label = static_cast<std::string>(t["label"]);
  // The binary block.
  const std::string bpath = dir + "/posterior.bin";
  const std::string b = read_all(bpath);
  const std::string want = static_cast<std::string>(need(need(root, "posterior"), "fnv1a64"));
  const size_t M = static_cast<size_t>(mi) * R;
  const size_t expect = 8 + 5 * 4 + (static_cast<size_t>(mi) * D + M + 2 * M * M) * 8 + 8;
  if (b.size() != expect)
    throw ModelError(bpath + ": " + std::to_string(b.size()) + " bytes, expected " +
                     std::to_string(expect) +
                     " (truncated, or not the posterior model.yaml describes)");
  if (std::memcmp(b.data(), kMagic, 8) != 0)
    throw ModelError(bpath + ": not an r2d posterior block");
  Fnv1a64 hh;
  hh.add(b.data(), b.size() - 8);
  uint64_t stored;
  std::memcpy(&stored, b.data() + b.size() - 8, 8);
  if (stored != hh.h) throw ModelError(bpath + ": checksum mismatch (the file is corrupt)");
  if (hex64(stored) != want)
    throw ModelError(bpath + ": is not the posterior model.yaml was written with (checksum " +
                     hex64(stored) + ", model.yaml says " + want + ")");
  uint32_t hdr[5];
  std::memcpy(hdr, b.data() + 8, sizeof hdr);
  if (hdr[0] != static_cast<uint32_t>(version) || hdr[1] != kR2dOutputs ||
      hdr[2] != static_cast<uint32_t>(R) || hdr[3] != static_cast<uint32_t>(D) ||
      hdr[4] != static_cast<uint32_t>(mi))
    throw ModelError(bpath + ": header (format version, dimensions) disagrees with model.yaml");
  const double* f = reinterpret_cast<const double*>(b.data() + 28);
  std::vector<double> vals(f, f + (b.size() - 36) / 8);
  for (double v : vals)
    if (!std::isfinite(v)) throw ModelError(bpath + ": holds a non-finite value");
  size_t o = 0;
  m.posterior.params = p;
  m.posterior.Z.resize(mi, D);
  for (int j = 0; j < mi; ++j)
    for (int d = 0; d < D; ++d) m.posterior.Z(j, d) = vals[o++];
  m.posterior.w.resize(static_cast<int>(M));
  for (size_t i = 0; i < M; ++i) m.posterior.w[static_cast<int>(i)] = vals[o++];
  for (gp::Matrix* L : {&m.posterior.Luu, &m.posterior.LA}) {
    L->resize(static_cast<int>(M), static_cast<int>(M));
    for (size_t i = 0; i < M; ++i)
      for (size_t j = 0; j < M; ++j) (*L)(static_cast<int>(i), static_cast<int>(j)) = vals[o++];
    for (size_t i = 0; i < M; ++i)
      if (!((*L)(static_cast<int>(i), static_cast<int>(i)) > 0))
        throw ModelError(bpath + ": a triangular factor has a non-positive diagonal");
  }
  m.id = want;
  return m;
}

R2dModel load_r2d_model(const std::string& dir, const Config& cfg, bool for_onboard) {
  // As load_kin_gp_ve: OpenCV's own exceptions become a ModelError.
  try {
    return read_r2d_model(dir, cfg, for_onboard);
  } catch (const ModelError&) {
    throw;
  } catch (const std::exception& e) {
    throw ModelError(dir + "/model.yaml: malformed (" + e.what() + ")");
  }
}

AppearanceSpec appearance_spec(const Config& cfg) {
  AppearanceSpec s;
  s.prototypes = cfg.experience.appearance_prototypes;
  s.max_count = cfg.experience.appearance_max_count;
  return s;
}

bool uses_appearance_experience(const Config& cfg, const R2dModel& model) {
  return model.has_appearance_experience && cfg.experience.enabled && cfg.experience.appearance &&
         !cfg.channels.color.empty();
}

}  // namespace r2d
