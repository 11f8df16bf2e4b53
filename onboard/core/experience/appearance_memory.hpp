// What the rover learnt from its own wheels, keyed by what the ground looks
// like instead of where it is: the residuals of the offline prediction it
// measured (experienced minus predicted per angle, the deformation label
// minus P(deform)) pooled on a bounded set of prototypes in the space of the
// appearance descriptors (core/appearance). A state ahead is conditioned on
// the prototypes that look like it, wherever they were driven, so ground of
// a colour and grain the rover has already sunk into carries that
// experience to new places of the same site. Where the appearance is new,
// nothing moves (the offline prediction, its sigma unnarrowed).
//
// The estimate is kernel shrinkage towards the offline prediction: with w_k
// the squared-exponential weight of prototype k on the query (distance in
// descriptors scaled by the training logs' spread), n_k its (forgetting)
// count and S_k its residual sum, an output's correction is
// sum w_k S_k / (lambda + sum w_k n_k), lambda the prior count (the
// residual's noise over its appearance-borne variance, learnt offline by
// replaying the training logs as the rover would meet them). Sized at
// construction; add() and condition() allocate nothing.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/appearance/appearance_descriptors.hpp"
#include "core/experience/experience_kernel.hpp"

namespace r2d {

struct ExperienceCorrection;

// The prototypes near a query, weighed: how many, and the weighted sums of
// their counts and residuals (what a correction is made of).
struct AppearanceWeights {
  int prototypes = 0;
  double count = 0;
  std::array<double, kExperienceOutputs> sum{};
};

// The prior, learnt offline (r2d-train) and kept in the model.
struct AppearanceKernel {
  // Per descriptor, the unit its distance is measured in (the training
  // logs' robust spread).
  std::array<double, kAppearanceDescriptors> scale{};
  // Of the weight exp(-d2 / (2 length^2)), d2 the mean over descriptors of
  // the squared scaled difference.
  double length = 1.0;
  // Per output: the prior count lambda, and the share of the correction
  // applied (what the training logs' replay showed holds up; 0: none).
  std::array<double, kExperienceOutputs> prior_count{20, 20, 20, 20, 20};
  std::array<double, kExperienceOutputs> share{1, 1, 1, 1, 1};
  // The weight of a prototype at scaled mean squared distance d2.
  double weight(double d2) const;
  // The correction the weighed prototypes give (zero when there are none).
  void correct(const AppearanceWeights& w, ExperienceCorrection* out) const;
  // Throws std::invalid_argument naming what is unusable.
  void check() const;
};

// The store's shape (configuration: experience.appearance_*).
struct AppearanceSpec {
  int prototypes = 64;  // held at most; when full, the two most alike merge
  // A state joins its nearest prototype within merge x length (scaled
  // distance), else it starts one.
  double merge = 0.5;
  // A prototype's counts and sums are scaled down to keep its count at
  // most this: old experience fades as the rover drives on (the same
  // colour may mean other ground further on).
  double max_count = 200;
  // Prototypes whose weight on a query is below this are left out.
  double min_weight = 1e-3;
};

struct AppearanceMemoryStats {
  long long states = 0;  // taken in since start-up (or loaded)
  int prototypes = 0;    // held now
  int64_t oldest_utime = 0, newest_utime = 0;
};

class AppearanceMemory {
 public:
  // Throws std::invalid_argument on an unusable kernel or shape.
  AppearanceMemory(const AppearanceKernel& k, const AppearanceSpec& s);

  // A driven state: its appearance descriptors (kAppearanceDescriptors,
  // finite) and its residual per output. false: not taken (a non-finite
  // value).
  bool add(const double* descriptors, int64_t utime,
           const std::array<double, kExperienceOutputs>& residual);
  // The correction at a state that looks like `descriptors`; false (out
  // zeroed) when no prototype is near.
  bool condition(const double* descriptors, ExperienceCorrection* out) const;
  // The prototypes near a query, weighed (condition() is correct() of
  // this); returns how many.
  int weigh(const double* descriptors, AppearanceWeights* out) const;

  AppearanceMemoryStats stats() const;
  const AppearanceKernel& kernel() const { return kernel_; }
  const AppearanceSpec& spec() const { return spec_; }
  size_t bytes() const;
  // Every prototype from another memory of the same shape. No allocation.
  void copy_from(const AppearanceMemory& o);

  // As ExperienceMemory's file: magic, version, tags (model id, config
  // hash), the shape, every prototype, an FNV-1a; written atomically
  // (replacing an older file is intended). load() refuses a truncated,
  // corrupt or foreign file (std::runtime_error naming it and why) and
  // leaves this memory as it was.
  void save(const std::string& path, const std::string& model_id, uint64_t config_hash) const;
  void load(const std::string& path, const std::string& model_id, uint64_t config_hash);

 private:
  struct Prototype {
    float centre[kAppearanceDescriptors];  // scaled descriptors
    float sum[kExperienceOutputs];
    float count;
    int32_t used;  // 1: holds experience
    int64_t utime;
  };
  static_assert(sizeof(Prototype) == 88, "prototypes are written to files as they are");
  double scaled_d2(const Prototype& p, const float* q) const;
  // Merges the two prototypes that look most alike; returns the slot freed.
  size_t merge_closest_pair();

  AppearanceKernel kernel_;
  AppearanceSpec spec_;
  std::vector<Prototype> protos_;
  std::array<float, kAppearanceDescriptors> inv_scale_{};
  double max_d2_ = 0;  // the distance beyond which a weight is below min_weight
  long long states_ = 0;
};

}  // namespace r2d
