#include "kin_gp_ve.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cstring>
#include <limits>
#include <stdexcept>

namespace r2d {

const std::array<const char*, kNumAngles> kAngleNames = {"roll", "pitch", "bogie_left",
                                                         "bogie_right"};

KinGpVeParams default_kin_gp_ve_params() {
  KinGpVeParams p;
  p.kernel[0] = {-0.0066, 0.00116, 0.53, 0.53, 0.00052};
  p.kernel[1] = {-0.0027, 0.00119, 0.19, 0.75, 0.00113};
  p.kernel[2] = {-0.0026, 0.00376, 0.085, 0.27, 0.0012};
  p.kernel[3] = {-0.0009, 0.00423, 0.072, 0.25, 0.00098};
  return p;
}

std::string check_params(const KinGpVeParams& p, int heading_bins) {
  if (p.half_cells < 0 || p.half_cells > 4) return "half_cells must be in [0, 4]";
  // (Written so that a huge half_headings from a file cannot overflow.)
  if (p.half_headings < 0 || p.half_headings > (heading_bins - 1) / 2)
    return "half_headings must be >= 0 and the window no wider than the heading bins";
  if ((2 * p.half_cells + 1) * (2 * p.half_cells + 1) * (2 * p.half_headings + 1) > 243)
    return "the window may hold at most 243 samples";
  for (int a = 0; a < kNumAngles; ++a) {
    const StateKernel& k = p.kernel[a];
    const std::string n = kAngleNames[a];
    if (!std::isfinite(k.mean) || std::fabs(k.mean) > 1.0)
      return n + ".mean must be in [-1, 1] rad";
    if (!(k.signal_var > 0) || !std::isfinite(k.signal_var)) return n + ".signal_var must be > 0";
    if (!(k.length_xy > 0) || !std::isfinite(k.length_xy)) return n + ".length_xy must be > 0";
    if (!(k.length_yaw > 0) || !std::isfinite(k.length_yaw)) return n + ".length_yaw must be > 0";
    // The noise keeps every window covariance well conditioned; a kernel
    // without it would make the stencil meaningless.
    if (!(k.noise_var >= 1e-6 * k.signal_var) || !std::isfinite(k.noise_var))
      return n + ".noise_var must be >= 1e-6 * signal_var";
    if (!std::isfinite(k.sd_var) || k.sd_var > 1.0)
      return n + ".sd_var must be at most 1 rad^2 (or < 0: noise_var)";
    if (!(k.map_gain >= 0 && k.map_gain <= 1e3) ||
        !(k.footprint_gain >= 0 && k.footprint_gain <= 1e3))
      return n + ".map_gain and footprint_gain must be in [0, 1000]";
    if (!(k.pose_gain >= 0 && k.pose_gain <= 1.0)) return n + ".pose_gain must be in [0, 1] m^2";
  }
  return {};
}

namespace {

// a . b over n, in four independent sums: a long chain of dependent adds
// would bound the factor by the add latency.
inline double dot4(const double* a, const double* b, int n) {
  double s0 = 0, s1 = 0, s2 = 0, s3 = 0;
  int k = 0;
  for (; k + 4 <= n; k += 4) {
    s0 += a[k] * b[k];
    s1 += a[k + 1] * b[k + 1];
    s2 += a[k + 2] * b[k + 2];
    s3 += a[k + 3] * b[k + 3];
  }
  for (; k < n; ++k) s0 += a[k] * b[k];
  return (s0 + s1) + (s2 + s3);
}

// The four angles side by side, one lane each, as two pairs (one SSE2 or
// NEON register each: a 32-byte vector type spills on those targets). Lane
// a does exactly the operations the scalar code does for angle a, in the
// same order, and the build contracts no multiply-add (-ffp-contract=off),
// so every lane's bits are the scalar path's; only the four chains run at
// once.
using Pair = double __attribute__((vector_size(2 * sizeof(double))));
struct Lanes {
  Pair lo, hi;  // angles 0, 1 and 2, 3
  double operator[](int l) const { return l < 2 ? lo[l] : hi[l - 2]; }
};
static_assert(kNumAngles == 4, "one lane per angle");
inline Lanes lanes(double a, double b, double c, double d) { return {Pair{a, b}, Pair{c, d}}; }
inline Lanes operator+(Lanes a, Lanes b) { return {a.lo + b.lo, a.hi + b.hi}; }
inline Lanes operator-(Lanes a, Lanes b) { return {a.lo - b.lo, a.hi - b.hi}; }
inline Lanes operator*(Lanes a, Lanes b) { return {a.lo * b.lo, a.hi * b.hi}; }
inline Lanes operator/(Lanes a, Lanes b) { return {a.lo / b.lo, a.hi / b.hi}; }
inline Lanes& operator+=(Lanes& a, Lanes b) { return a = a + b; }
inline Lanes& operator-=(Lanes& a, Lanes b) { return a = a - b; }

inline Lanes load4(const double* p) {
  Lanes v;
  std::memcpy(&v.lo, p, sizeof v.lo);
  std::memcpy(&v.hi, p + 2, sizeof v.hi);
  return v;
}
inline void store4(double* p, Lanes v) {
  std::memcpy(p, &v.lo, sizeof v.lo);
  std::memcpy(p + 2, &v.hi, sizeof v.hi);
}

// dot4 in every lane: a and b hold n lanes each (4 n doubles).
inline Lanes dot4_lanes(const double* a, const double* b, int n) {
  Lanes s0 = lanes(0, 0, 0, 0), s1 = s0, s2 = s0, s3 = s0;
  int k = 0;
  for (; k + 4 <= n; k += 4) {
    s0 += load4(a + 4 * k) * load4(b + 4 * k);
    s1 += load4(a + 4 * k + 4) * load4(b + 4 * k + 4);
    s2 += load4(a + 4 * k + 8) * load4(b + 4 * k + 8);
    s3 += load4(a + 4 * k + 12) * load4(b + 4 * k + 12);
  }
  for (; k < n; ++k) s0 += load4(a + 4 * k) * load4(b + 4 * k);
  return (s0 + s1) + (s2 + s3);
}

// cholesky_in_place in every lane of an n x n matrix of lanes (row-major);
// a lane whose factor fails is dropped from the returned mask (bit a) and
// goes on as NaN, never read.
int cholesky_lanes(double* a, int n) {
  int ok = 0xF;
  for (int j = 0; j < n; ++j) {
    double* rj = a + 4 * static_cast<size_t>(j) * n;
    double d4[4];
    store4(d4, load4(rj + 4 * j) - dot4_lanes(rj, rj, j));
    for (int l = 0; l < 4; ++l) {
      if (!(d4[l] > 0)) {
        ok &= ~(1 << l);
        d4[l] = std::numeric_limits<double>::quiet_NaN();
      }
      d4[l] = std::sqrt(d4[l]);
    }
    const Lanes d = load4(d4);
    store4(rj + 4 * j, d);
    for (int i = j + 1; i < n; ++i) {
      double* ri = a + 4 * static_cast<size_t>(i) * n;
      store4(ri + 4 * j, (load4(ri + 4 * j) - dot4_lanes(ri, rj, j)) / d);
    }
  }
  return ok;
}

// cholesky_solve_in_place in every lane; b holds n lanes.
void cholesky_solve_lanes(const double* l, int n, double* b) {
  for (int i = 0; i < n; ++i) {
    const double* ri = l + 4 * static_cast<size_t>(i) * n;
    store4(b + 4 * i, (load4(b + 4 * i) - dot4_lanes(ri, b, i)) / load4(ri + 4 * i));
  }
  for (int i = n - 1; i >= 0; --i) {
    Lanes s = load4(b + 4 * i);
    for (int k = i + 1; k < n; ++k)
      s -= load4(l + 4 * (static_cast<size_t>(k) * n + i)) * load4(b + 4 * k);
    store4(b + 4 * i, s / load4(l + 4 * (static_cast<size_t>(i) * n + i)));
  }
}

}  // namespace

bool cholesky_in_place(double* a, int n, int ld) {
  for (int j = 0; j < n; ++j) {
    double* rj = a + static_cast<size_t>(j) * ld;
    double d = rj[j] - dot4(rj, rj, j);
    if (!(d > 0)) return false;
    d = std::sqrt(d);
    rj[j] = d;
    for (int i = j + 1; i < n; ++i) {
      double* ri = a + static_cast<size_t>(i) * ld;
      ri[j] = (ri[j] - dot4(ri, rj, j)) / d;
    }
  }
  return true;
}

void cholesky_solve_in_place(const double* l, int n, int ld, double* b) {
  for (int i = 0; i < n; ++i) {
    const double* ri = l + static_cast<size_t>(i) * ld;
    b[i] = (b[i] - dot4(ri, b, i)) / ri[i];
  }
  for (int i = n - 1; i >= 0; --i) {
    double s = b[i];
    for (int k = i + 1; k < n; ++k) s -= l[static_cast<size_t>(k) * ld + i] * b[k];
    b[i] = s / l[static_cast<size_t>(i) * ld + i];
  }
}

KinGpVe::KinGpVe(const KinGpVeParams& p, double resolution, int heading_bins, int patterns)
    : p_(p), res_(resolution), bin_(2.0 * M_PI / heading_bins) {
  const std::string err = check_params(p, heading_bins);
  if (!err.empty()) throw std::invalid_argument("Kin-GP-VE parameters: " + err);
  for (int db = -p.half_headings; db <= p.half_headings; ++db) {
    for (int dr = -p.half_cells; dr <= p.half_cells; ++dr) {
      for (int dc = -p.half_cells; dc <= p.half_cells; ++dc) off_.push_back({dc, dr, db});
    }
  }
  n_ = static_cast<int>(off_.size());
  const int c = n_ / 2;  // the centre offset (0, 0, 0)
  for (int a = 0; a < kNumAngles; ++a) {
    const StateKernel& k = p.kernel[a];
    PerAngle& pa = pa_[a];
    Eigen::MatrixXd K(n_, n_);
    for (int i = 0; i < n_; ++i) {
      for (int j = 0; j < n_; ++j) {
        K(i, j) = k.cov((off_[i].dc - off_[j].dc) * res_, (off_[i].dr - off_[j].dr) * res_,
                        (off_[i].db - off_[j].db) * bin_);
      }
      K(i, i) += k.noise_var;
    }
    const Eigen::LLT<Eigen::MatrixXd> llt(K);
    if (llt.info() != Eigen::Success)
      throw std::invalid_argument("Kin-GP-VE parameters: window covariance not positive definite");
    const Eigen::MatrixXd Ainv = llt.solve(Eigen::MatrixXd::Identity(n_, n_));
    pa.K.resize(static_cast<size_t>(n_) * n_);
    pa.Ainv.resize(static_cast<size_t>(n_) * n_);
    for (int i = 0; i < n_; ++i) {
      for (int j = 0; j < n_; ++j) {
        pa.K[static_cast<size_t>(i) * n_ + j] = K(i, j);
        pa.Ainv[static_cast<size_t>(i) * n_ + j] = Ainv(i, j);
      }
    }
    pa.k0.resize(n_);
    for (int i = 0; i < n_; ++i) pa.k0[i] = K(i, c) - (i == c ? k.noise_var : 0.0);
    const Eigen::VectorXd w0 = llt.solve(Eigen::Map<const Eigen::VectorXd>(pa.k0.data(), n_));
    pa.w0.assign(w0.data(), w0.data() + n_);
    pa.var0 =
        std::max(0.0, k.signal_var - w0.dot(Eigen::Map<const Eigen::VectorXd>(pa.k0.data(), n_)));
  }
  // The same, interleaved by angle, for the four-lane path of refresh_node.
  const size_t nn = static_cast<size_t>(n_) * n_;
  ainv4_.resize(4 * nn);
  k4_.resize(4 * nn);
  w04_.resize(4 * static_cast<size_t>(n_));
  k04_.resize(w04_.size());
  for (int a = 0; a < kNumAngles; ++a) {
    for (size_t i = 0; i < nn; ++i) {
      ainv4_[4 * i + a] = pa_[a].Ainv[i];
      k4_[4 * i + a] = pa_[a].K[i];
    }
    for (int i = 0; i < n_; ++i) {
      w04_[4 * static_cast<size_t>(i) + a] = pa_[a].w0[i];
      k04_[4 * static_cast<size_t>(i) + a] = pa_[a].k0[i];
    }
  }
  mat4_.resize(4 * nn);
  t4_.resize(4 * static_cast<size_t>(n_));
  S_.resize(n_);
  M_.resize(n_);
  kq_.resize(n_);
  v_.resize(n_);
  t_.resize(n_);
  wq_.resize(n_);
  cell_.resize(n_);
  base_.resize(n_);
  mat_.resize(static_cast<size_t>(n_) * n_);
  y_.resize(static_cast<size_t>(kNumAngles) * n_);
  known_.resize(n_);
  while (pattern_sets_ * kPatternWays < patterns && pattern_sets_ < (1 << 20)) pattern_sets_ *= 2;
  const size_t entries = static_cast<size_t>(pattern_sets_) * kPatternWays;
  pattern_.resize(entries);
  pattern_w_.resize(entries * kNumAngles * n_);
  pattern_var_.resize(entries * kNumAngles);
  pattern_ok_.resize(pattern_var_.size());
}

size_t KinGpVe::bytes() const {
  size_t b = 0;
  for (const PerAngle& pa : pa_) {
    b += (pa.K.size() + pa.Ainv.size() + pa.w0.size() + pa.k0.size()) * sizeof(double);
  }
  b += (S_.size() + M_.size()) * sizeof(int) + (cell_.size() + base_.size()) * sizeof(size_t);
  b += (kq_.size() + v_.size() + t_.size() + wq_.size() + mat_.size() + y_.size()) * sizeof(double);
  b += (ainv4_.size() + k4_.size() + w04_.size() + k04_.size() + mat4_.size() + t4_.size()) *
       sizeof(double);
  b += pattern_.size() * sizeof(PatternEntry) + pattern_ok_.size() +
       (pattern_w_.size() + pattern_var_.size()) * sizeof(double);
  return b + known_.size() + off_.size() * sizeof(Offset);
}

// With A = K^-1 for the whole window and w = A kq its weights, the weights
// of the known samples alone are v_S = w_S - A_SM A_MM^-1 w_M (block
// inverse), so a window missing few samples costs one small factor of
// A_MM; one missing many is solved on K_SS directly, whichever is cheaper.
bool KinGpVe::weights(const PerAngle& pa, const double* kq, bool at_node, double* v) {
  const int nS = n_known_, nM = n_ - nS;
  std::fill(v, v + n_, 0.0);
  const double* A = pa.Ainv.data();
  auto at = [this](const double* mtx, int i, int j) {
    return mtx[static_cast<size_t>(i) * n_ + j];
  };
  const double schur = nM * (nM * nM / 6.0 + nS), direct = nS * (nS * nS / 6.0 + nS);
  if (nM == 0 || schur <= direct) {
    const double* w = pa.w0.data();
    if (!at_node) {
      for (int i = 0; i < n_; ++i) {
        double acc = 0;
        for (int j = 0; j < n_; ++j) acc += at(A, i, j) * kq[j];
        wq_[i] = acc;
      }
      w = wq_.data();
    }
    if (nM == 0) {
      std::copy(w, w + n_, v);
      return true;
    }
    for (int a = 0; a < nM; ++a) {
      t_[a] = w[M_[a]];
      for (int b = 0; b < nM; ++b) mat_[static_cast<size_t>(a) * nM + b] = at(A, M_[a], M_[b]);
    }
    if (!cholesky_in_place(mat_.data(), nM, nM)) return false;
    cholesky_solve_in_place(mat_.data(), nM, nM, t_.data());
    for (int a = 0; a < nS; ++a) {
      const int i = S_[a];
      const double* Ai = A + static_cast<size_t>(i) * n_;
      double acc = w[i];
      for (int b = 0; b < nM; ++b) acc -= Ai[M_[b]] * t_[b];
      v[i] = acc;
    }
    return true;
  }
  for (int a = 0; a < nS; ++a) {
    for (int b = 0; b < nS; ++b)
      mat_[static_cast<size_t>(a) * nS + b] = at(pa.K.data(), S_[a], S_[b]);
    t_[a] = kq[S_[a]];
  }
  if (!cholesky_in_place(mat_.data(), nS, nS)) return false;
  cholesky_solve_in_place(mat_.data(), nS, nS, t_.data());
  for (int a = 0; a < nS; ++a) v[S_[a]] = t_[a];
  return true;
}

int KinGpVe::weights_at_node_lanes(double* v) {
  const int nS = n_known_, nM = n_ - nS;
  std::fill(v, v + 4 * static_cast<size_t>(n_), 0.0);
  const double schur = nM * (nM * nM / 6.0 + nS), direct = nS * (nS * nS / 6.0 + nS);
  double* mat = mat4_.data();
  double* t = t4_.data();
  int ok = 0;
  if (schur <= direct) {
    const double* A = ainv4_.data();
    for (int a = 0; a < nM; ++a) {
      store4(t + 4 * a, load4(&w04_[4 * static_cast<size_t>(M_[a])]));
      for (int b = 0; b < nM; ++b)
        store4(mat + 4 * (static_cast<size_t>(a) * nM + b),
               load4(A + 4 * (static_cast<size_t>(M_[a]) * n_ + M_[b])));
    }
    ok = cholesky_lanes(mat, nM);
    cholesky_solve_lanes(mat, nM, t);
    for (int a = 0; a < nS; ++a) {
      const int i = S_[a];
      const double* Ai = A + 4 * static_cast<size_t>(i) * n_;
      Lanes acc = load4(&w04_[4 * static_cast<size_t>(i)]);
      for (int b = 0; b < nM; ++b) acc -= load4(Ai + 4 * M_[b]) * load4(t + 4 * b);
      store4(v + 4 * i, acc);
    }
    return ok;
  }
  for (int a = 0; a < nS; ++a) {
    for (int b = 0; b < nS; ++b)
      store4(mat + 4 * (static_cast<size_t>(a) * nS + b),
             load4(&k4_[4 * (static_cast<size_t>(S_[a]) * n_ + S_[b])]));
    store4(t + 4 * a, load4(&k04_[4 * static_cast<size_t>(S_[a])]));
  }
  ok = cholesky_lanes(mat, nS);
  cholesky_solve_lanes(mat, nS, t);
  for (int a = 0; a < nS; ++a) store4(v + 4 * S_[a], load4(t + 4 * a));
  return ok;
}

void KinGpVe::predict(const double* y, const uint8_t* known, double qx, double qy, double qyaw,
                      bool with_var, GpPrediction* out) {
  int nS = 0, nM = 0;
  for (int i = 0; i < n_; ++i) {
    known_[i] = known[i] ? 1 : 0;
    (known_[i] ? S_[nS++] : M_[nM++]) = i;
  }
  n_known_ = nS;
  out->samples = nS;
  const bool at_node = qx == 0 && qy == 0 && qyaw == 0;
  for (int a = 0; a < kNumAngles; ++a) {
    const StateKernel& k = p_.kernel[a];
    const PerAngle& pa = pa_[a];
    out->mean[a] = k.mean;
    out->var[a] = k.signal_var;
    if (nS == 0) continue;
    const double* kq = pa.k0.data();
    if (!at_node) {
      for (int i = 0; i < n_; ++i) {
        kq_[i] = k.cov(off_[i].dc * res_ - qx, off_[i].dr * res_ - qy, off_[i].db * bin_ - qyaw);
      }
      kq = kq_.data();
    }
    const double* v = pa.w0.data();
    if (!at_node || nS < n_) {
      if (!weights(pa, kq, at_node, v_.data())) {
        out->samples = 0;  // the prior, honestly wide, rather than a failed solve
        continue;
      }
      v = v_.data();
    }
    const double* ya = y + static_cast<size_t>(a) * n_;
    double m = 0, kv = 0;
    for (int i = 0; i < n_; ++i) {
      if (!known_[i]) continue;
      m += v[i] * (ya[i] - k.mean);
      kv += kq[i] * v[i];
    }
    out->mean[a] = k.mean + m;
    if (with_var) out->var[a] = std::max(0.0, k.signal_var - kv);
  }
}

void KinGpVe::refresh(const LatticeIn& in, const LatticeOut& out, RefreshStats* stats,
                      int bin_stride) {
  for (int b = 0; b < in.bins; b += std::max(1, bin_stride))
    for (int r = 0; r < in.rows; ++r)
      for (int c = 0; c < in.cols; ++c) refresh_node(in, out, b, r, c, stats);
}

void KinGpVe::refresh_node(const LatticeIn& in, const LatticeOut& out, int b, int r, int c,
                           RefreshStats* stats) {
  const int R = in.rows, C = in.cols, B = in.bins;
  const size_t layer = static_cast<size_t>(R) * C;
  if (b != base_bin_ || B != base_bins_ || layer != base_layer_) {
    // Each sample's layer, with the heading wrapped once per layer.
    for (int k = 0; k < n_; ++k)
      base_[k] = static_cast<size_t>(((b + off_[k].db) % B + B) % B) * layer;
    base_bin_ = b;
    base_bins_ = B;
    base_layer_ = layer;
  }
  const bool with_var = out.var[0] != nullptr;
  const size_t node = in.index(b, r, c);
  int nS = 0;
  for (int k = 0; k < n_; ++k) {
    const Offset& o = off_[k];
    const int rr = r + o.dr, cc = c + o.dc;
    cell_[k] = kNoCell;
    if (rr < 0 || cc < 0 || rr >= R || cc >= C) continue;
    const size_t idx = base_[k] + in.index(0, rr, cc);
    if (in.valid[idx]) {
      cell_[k] = idx;
      ++nS;
    }
  }
  const float *f0 = in.angle[0], *f1 = in.angle[1], *f2 = in.angle[2], *f3 = in.angle[3];
  const Lanes mu =
      lanes(p_.kernel[0].mean, p_.kernel[1].mean, p_.kernel[2].mean, p_.kernel[3].mean);
  // Sum over the known samples of weight x (sample - prior mean), all four
  // angles at once; w holds n lanes.
  auto weighted = [&](const double* w) {
    Lanes m = lanes(0, 0, 0, 0);
    for (int k = 0; k < n_; ++k) {
      const size_t i = cell_[k];
      if (i == kNoCell) continue;
      const Lanes y = lanes(f0[i], f1[i], f2[i], f3[i]);
      m += load4(w + 4 * k) * (y - mu);
    }
    return mu + m;
  };
  if (nS == n_) {
    // The stencil: the hot path of a refresh.
    const Lanes m = weighted(w04_.data());
    for (int a = 0; a < kNumAngles; ++a) {
      out.mean[a][node] = static_cast<float>(m[a]);
      if (with_var) out.var[a][node] = static_cast<float>(pa_[a].var0);
    }
    out.support[node] = kSupportFull;
    if (stats) ++stats->full;
    return;
  }
  Pattern pat{};
  for (int k = 0; k < n_; ++k)
    if (cell_[k] != kNoCell) pat[k >> 6] |= uint64_t{1} << (k & 63);
  bool ok = nS > 0;
  if (!ok) {
    for (int a = 0; a < kNumAngles; ++a) {
      out.mean[a][node] = static_cast<float>(p_.kernel[a].mean);
      if (with_var) out.var[a][node] = static_cast<float>(p_.kernel[a].signal_var);
    }
  } else {
    uint64_t h = 0x9e3779b97f4a7c15ull;
    for (uint64_t w : pat) h = (h ^ w) * 0xff51afd7ed558ccdull;
    const int set =
        static_cast<int>((h >> 40) & static_cast<uint64_t>(pattern_sets_ - 1)) * kPatternWays;
    int e = -1, oldest = set;
    for (int w = set; w < set + kPatternWays; ++w) {
      if (pattern_[w].last_use != 0 && pattern_[w].known == pat) {
        e = w;
        break;
      }
      if (pattern_[w].last_use < pattern_[oldest].last_use) oldest = w;
    }
    const bool hit = e >= 0;
    if (!hit) e = oldest;
    PatternEntry& pe = pattern_[e];
    pe.last_use = ++pattern_clock_;
    double* W = &pattern_w_[static_cast<size_t>(e) * kNumAngles * n_];
    double* V = &pattern_var_[static_cast<size_t>(e) * kNumAngles];
    uint8_t* O = &pattern_ok_[static_cast<size_t>(e) * kNumAngles];
    if (!hit) {
      // As predict() at the node: the weights of the known samples.
      int s = 0, m = 0;
      for (int k = 0; k < n_; ++k) (cell_[k] != kNoCell ? S_[s++] : M_[m++]) = k;
      n_known_ = s;
      const int lanes_ok = weights_at_node_lanes(W);
      Lanes kv = lanes(0, 0, 0, 0);
      for (int k = 0; k < n_; ++k)
        if (cell_[k] != kNoCell) kv += load4(&k04_[4 * static_cast<size_t>(k)]) * load4(W + 4 * k);
      pe.ok = lanes_ok == 0xF;
      for (int a = 0; a < kNumAngles; ++a) {
        O[a] = (lanes_ok >> a) & 1;
        V[a] = std::max(0.0, p_.kernel[a].signal_var - kv[a]);
      }
      pe.known = pat;
      if (stats) ++stats->solves;
    }
    ok = pe.ok;
    const Lanes mean = weighted(W);
    for (int a = 0; a < kNumAngles; ++a) {
      out.mean[a][node] = static_cast<float>(O[a] ? mean[a] : p_.kernel[a].mean);
      if (with_var) out.var[a][node] = static_cast<float>(O[a] ? V[a] : p_.kernel[a].signal_var);
    }
  }
  out.support[node] = ok ? kSupportPartial : kSupportNone;
  if (stats) {
    if (ok) {
      ++stats->partial;
    } else {
      ++stats->none;
      if (nS > 0) ++stats->solve_failures;
    }
  }
}

}  // namespace r2d
