// Scoring the rigid-terrain predictors (DEM-Kin, Kin-GP-VE) against the
// experienced configuration, split into rigid and deformable ground.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "data/log_states.hpp"

namespace r2d {

enum RigidMethod : int { kDemKin = 0, kKinGpVe = 1, kNumRigidMethods = 2 };
enum GroundSplit : int { kRigidGround = 0, kDeformableGround = 1, kNumSplits = 2 };

struct RigidEval {
  // [method][split][angle], degrees.
  std::array<std::array<Angles, kNumSplits>, kNumRigidMethods> rmse{}, p95{};
  // Kin-GP-VE's predictive interval (posterior + sample noise): share of
  // states within 1 and 2 sigma, [split][angle].
  std::array<Angles, kNumSplits> cover1{}, cover2{};
  std::array<long long, kNumSplits> states{};
  long long without_prediction = 0;  // DEM-Kin unknown or no lattice data
  bool split_by_truth = false;       // simulator truth, else the paper's label on Kin-GP-VE
};

// The error statistics both evaluations report: 95th percentile and RMS of
// absolute errors (NAN when empty).
double percentile95(std::vector<double> v);
double rms(const std::vector<double>& v);

RigidEval evaluate_rigid(const std::vector<ExperienceRecord>& recs, const KinGpVeParams& p,
                         double deformed_threshold);
std::string format_rigid_eval(const RigidEval& e);

}  // namespace r2d
