// Kin-GP-VE: a GP over the state (x, y, heading) that turns the incomplete
// lattice of DEM-Kin configurations into a continuous rigid-terrain
// configuration with variance. The kernel is stationary and learnt offline
// from experience (trainer/kernel_learning); the GP is local - a query is
// conditioned on the lattice samples in a fixed window around its nearest
// node - so that, on the regular lattice, the posterior weights of a query
// whose window is complete are one precomputed stencil. Windows with holes
// take a small solve in buffers sized at construction; nothing allocates
// after that.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace r2d {

constexpr int kNumAngles = 4;  // roll, pitch, bogie left (alpha1), bogie right (alpha2)
extern const std::array<const char*, kNumAngles> kAngleNames;

// Squared-exponential in the planar distance and in the heading chord
// 2 sin(dpsi / 2), which is periodic and smooth through +-pi.
struct StateKernel {
  double mean = 0;        // rad, prior mean of the angle
  double signal_var = 0;  // rad^2, prior variance of the angle
  double length_xy = 1;   // m
  double length_yaw = 1;  // rad (chord)
  double noise_var = 0;   // rad^2, of a DEM-Kin sample about the configuration
  // The σ a prediction states beyond the GP's own variance (rigid_var in
  // rigid_predictor.hpp): sd_var plus what the map under the wheels leaves
  // uncertain and what a position error moves the angle by, scaled by the
  // gains - learnt together from how far DEM-Kin lands from experience on
  // ground that held. sd_var < 0 stands for noise_var and the gains for 0:
  // the σ of kernel files before format 2.
  double sd_var = -1;         // rad^2
  double map_gain = 0;        // on DemKinResult::map_var
  double footprint_gain = 0;  // on DemKinResult::footprint_angle_var
  double pose_gain = 0;       // m^2, on the squared gradient of the angle's DEM-Kin field
  double base_var() const { return sd_var >= 0 ? sd_var : noise_var; }

  double cov(double dx, double dy, double dyaw) const {
    const double c = 2.0 * std::sin(0.5 * dyaw);
    return signal_var * std::exp(-0.5 * ((dx * dx + dy * dy) / (length_xy * length_xy) +
                                         c * c / (length_yaw * length_yaw)));
  }
};

struct KinGpVeParams {
  std::array<StateKernel, kNumAngles> kernel{};
  int half_cells = 2;     // the window spans 2h+1 cells in x and in y
  int half_headings = 1;  // and 2h+1 heading bins
};

// The kernel the onboard process uses when no model is loaded: learnt by
// `r2d-train kernel` on the built-in `train` yard (rounded), documented in
// the README. Rigid predictions with it are flagged rigid-only.
KinGpVeParams default_kin_gp_ve_params();

// Empty when usable, else what is wrong (for loaders' error messages).
std::string check_params(const KinGpVeParams& p, int heading_bins);

// A region's DEM-Kin lattice: `bins` heading layers of rows x cols cells
// (row along y, column along x). Storage may be circular, as when the
// layers move with the rover: region-relative (b, r, c) is stored at
// (b * rows + (r + row0) % rows) * cols + (c + col0) % cols.
struct LatticeIn {
  int rows = 0, cols = 0, bins = 0;
  std::array<const float*, kNumAngles> angle{};
  const uint8_t* valid = nullptr;
  int row0 = 0, col0 = 0;  // in [0, rows) and [0, cols)
  size_t index(int b, int r, int c) const {
    const int rr = r + row0 - (r + row0 >= rows ? rows : 0);
    const int cc = c + col0 - (c + col0 >= cols ? cols : 0);
    return (static_cast<size_t>(b) * rows + rr) * cols + cc;
  }
};

// Support of a node's posterior: how much of its window was known.
enum Support : uint8_t { kSupportNone = 0, kSupportPartial = 1, kSupportFull = 2 };

struct LatticeOut {
  std::array<float*, kNumAngles> mean{};
  std::array<float*, kNumAngles> var{};  // may all be null: mean-only refresh
  uint8_t* support = nullptr;            // Support per node
};

struct RefreshStats {
  long long full = 0, partial = 0, none = 0, solve_failures = 0;
  long long solves = 0;  // partial windows whose weights were solved for (not kept from before)
};

struct GpPrediction {
  std::array<double, kNumAngles> mean{}, var{};
  int samples = 0;  // window samples the posterior rests on
};

class KinGpVe {
 public:
  // Throws std::invalid_argument if check_params() objects. patterns: the
  // weight patterns refresh_node() keeps (rounded up to whole sets; a
  // user of predict() alone needs none).
  static constexpr int kRegionPatterns = 4096;
  KinGpVe(const KinGpVeParams& p, double resolution, int heading_bins,
          int patterns = kRegionPatterns);

  struct Offset {
    int dc, dr, db;  // columns (x), rows (y), heading bins from the window's centre
  };
  int window() const { return n_; }
  const std::vector<Offset>& offsets() const { return off_; }
  const KinGpVeParams& params() const { return p_; }

  // Posterior at a state displaced (qx, qy, qyaw) from the window's centre
  // node, given its samples y[a * window() + k] (angle-major) and which are
  // known. Zero displacement is the node itself and uses the stencil.
  void predict(const double* y, const uint8_t* known, double qx, double qy, double qyaw,
               bool with_var, GpPrediction* out);

  // Every node of a region (or of every bin_stride-th heading layer; the
  // others are left untouched). Samples outside the region count as unknown.
  void refresh(const LatticeIn& in, const LatticeOut& out, RefreshStats* stats, int bin_stride = 1);
  // One node (b, r, c) of a region, as refresh() computes it (outputs at
  // in.index(b, r, c)).
  void refresh_node(const LatticeIn& in, const LatticeOut& out, int b, int r, int c,
                    RefreshStats* stats);

  // Bytes held (factors, stencils, scratch), all allocated at construction.
  size_t bytes() const;

 private:
  struct PerAngle {
    std::vector<double> K;     // n x n window covariance with the sample noise
    std::vector<double> Ainv;  // its inverse (well conditioned: the noise bounds it)
    std::vector<double> w0;    // stencil: posterior weights of the centre node
    std::vector<double> k0;    // prior covariance of each sample with the centre node
    double var0 = 0;           // posterior variance of a node with a complete window
  };
  // Weights v_S = K_SS^-1 kq_S of the known samples (S_, M_, n_known_ set
  // by predict); false if a factor failed.
  bool weights(const PerAngle& pa, const double* kq, bool at_node, double* v);

  // weights() at the node for all four angles at once, interleaved (v[4 k +
  // a]: sample k, angle a), on S_, M_, n_known_; bit a of the result set if
  // angle a's factor held.
  int weights_at_node_lanes(double* v);

  KinGpVeParams p_;
  double res_, bin_;
  int n_;
  std::vector<Offset> off_;
  std::array<PerAngle, kNumAngles> pa_;
  // Scratch for one query.
  std::vector<int> S_, M_;
  int n_known_ = 0;
  std::vector<double> kq_, v_, mat_, t_, wq_, y_;
  std::vector<uint8_t> known_;
  // Ainv, K, w0 and k0 of the four angles interleaved (element i, angle a at
  // 4 i + a), and the four-lane scratch.
  std::vector<double> ainv4_, k4_, w04_, k04_, mat4_, t4_;
  // refresh(): the lattice cell of each window sample, or kNoCell.
  static constexpr size_t kNoCell = ~size_t{0};
  std::vector<size_t> cell_, base_;
  int base_bin_ = -1, base_bins_ = 0;  // what base_ holds
  size_t base_layer_ = 0;
  // refresh_node(): a window's posterior weights depend only on which of
  // its samples are known, and a region has few such patterns (its edges,
  // the rims of shadows), so the weights and variance of the latest ones
  // are kept, by pattern in sets of kPatternWays, the least recently used
  // of a set replaced (direct mapping lost a third of the hits to
  // collisions: README). The same arithmetic as predict(): a hit gives the
  // same bits as a solve.
  static constexpr int kPatternWays = 4;
  int pattern_sets_ = 1;                    // a power of two
  using Pattern = std::array<uint64_t, 4>;  // bit k: sample k known (n <= 243)
  struct PatternEntry {
    Pattern known{};
    uint64_t last_use = 0;  // 0: never used
    bool ok = false;
  };
  uint64_t pattern_clock_ = 0;
  std::vector<PatternEntry> pattern_;
  std::vector<double> pattern_w_;    // entries x n x kNumAngles (interleaved)
  std::vector<double> pattern_var_;  // entries x kNumAngles
  std::vector<uint8_t> pattern_ok_;  // entries x kNumAngles
};

// In-place Cholesky (lower) of the leading n x n block of a row-major
// matrix with leading dimension ld, and the solve with it. No allocation.
bool cholesky_in_place(double* a, int n, int ld);
void cholesky_solve_in_place(const double* l, int n, int ld, double* b);

}  // namespace r2d
