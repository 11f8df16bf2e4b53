#include "frame_aligner.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace r2d {

const char* align_verdict_name(AlignVerdict v) {
  switch (v) {
    case AlignVerdict::kAligned: return "aligned";
    case AlignVerdict::kTooFewPoints: return "too_few_points";
    case AlignVerdict::kUnconstrained: return "unconstrained";
    case AlignVerdict::kOutOfBounds: return "out_of_bounds";
    case AlignVerdict::kPoseExact: return "pose_exact";
  }
  return "?";
}

Eigen::Isometry3d FrameAligner::apply(const Eigen::Isometry3d& camera,
                                      const Eigen::Vector3d& offset) {
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(offset[2], Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(offset[1], Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  Eigen::Isometry3d out = camera;
  out.linear() = r * camera.linear();
  out.translation().z() += offset[0];
  return out;
}

namespace {

// Normal equations of one Gauss-Newton step over the subsample.
struct Step {
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d g = Eigen::Vector3d::Zero();
  double e2 = 0;
  int n = 0;
};

// Huber weight's corner and the gate, in standard deviations of a residual.
constexpr double kHuber = 2.0;
constexpr double kGate = 4.0;

}  // namespace

FrameAlignment FrameAligner::estimate(const FramePixels& px, const Eigen::Isometry3d& camera,
                                      const ElevationGrid& grid, double z_std,
                                      double tilt_std) const {
  FrameAlignment out;
  // A pose that claims no error leaves nothing to estimate.
  if (!(z_std > 0) || !(tilt_std > 0)) {
    out.verdict = AlignVerdict::kPoseExact;
    return out;
  }
  const Eigen::Vector3d prior_var(z_std * z_std, tilt_std * tilt_std, tilt_std * tilt_std);
  const Eigen::Matrix3d prior_info = prior_var.cwiseInverse().asDiagonal();
  const float max_var = static_cast<float>(p_.max_cell_std * p_.max_cell_std);
  const int stride = p_.stride;
  const float max_d = std::min(px.max_range, static_cast<float>(p_.max_range));
  Eigen::Matrix3d cov = prior_var.asDiagonal();  // of the current estimate
  Eigen::Vector3d x = Eigen::Vector3d::Zero();   // the offset against the map
  Step s;
  double first_rms = -1;
  for (int it = 0; it < p_.iterations; ++it) {
    const Eigen::Isometry3d cam = apply(camera, x);
    const Eigen::Matrix3f r = cam.linear().cast<float>();
    const Eigen::Vector3f o = cam.translation().cast<float>();
    s = Step{};
    for (int v = stride / 2; v < px.height; v += stride) {
      for (int u = stride / 2; u < px.width; u += stride) {
        const size_t i = static_cast<size_t>(v) * px.width + u;
        const float d = static_cast<float>(px.counts[i]) * px.metres_per_unit;
        if (!(d >= px.min_range && d <= max_d)) continue;
        const Eigen::Vector3f ray = r * Eigen::Vector3f(px.ray_x[i], px.ray_y[i], 1.f);
        const Eigen::Vector3f rel = d * ray;  // from the camera
        const float wx = o.x() + rel.x(), wy = o.y() + rel.y();
        const int64_t gx = grid.gx_of(wx), gy = grid.gy_of(wy);
        if (!grid.inside(gx, gy)) continue;
        const size_t c = grid.index(gx, gy);
        if (grid.count(c) < p_.min_cell_count || grid.variance(c) > max_var) continue;
        const double e = static_cast<double>(grid.height(c)) - (o.z() + rel.z());
        const Eigen::Vector3d j(1.0, rel.y(), -rel.x());
        // The point's own noise seen vertically, the cell's, and what the
        // current estimate's uncertainty moves it by.
        const double sd = k_ * d * d * std::fabs(rel.z()) / rel.norm();
        const double noise = sd * sd + std::max(grid.variance(c), min_var_);
        const double spread = noise + j.dot(cov * j);
        if (e * e > kGate * kGate * spread) continue;
        const double corner = kHuber * std::sqrt(spread);
        const double w = (std::fabs(e) <= corner ? 1.0 : corner / std::fabs(e)) / noise;
        s.a.selfadjointView<Eigen::Upper>().rankUpdate(j, w);
        s.g += w * e * j;
        s.e2 += e * e;
        ++s.n;
      }
    }
    s.a = s.a.selfadjointView<Eigen::Upper>();
    if (first_rms < 0) first_rms = s.n ? std::sqrt(s.e2 / s.n) : 0;
    out.points = s.n;
    if (s.n < p_.min_points) {
      out.verdict = AlignVerdict::kTooFewPoints;
      out.covariance = prior_var.asDiagonal();
      out.rms_before = out.rms_after = first_rms;
      return out;
    }
    // The MAP step with the pose as prior: residuals were taken at the
    // current offset, so the prior pulls on offset + step.
    const Eigen::Matrix3d h = s.a + prior_info;
    const Eigen::LDLT<Eigen::Matrix3d> ldlt(h);
    x += ldlt.solve(s.g - prior_info * x);
    cov = ldlt.solve(Eigen::Matrix3d::Identity());
  }
  out.covariance = cov;
  out.against_map = x;
  const Eigen::Vector3d applied(p_.height_gain * x[0], p_.tilt_gain * x[1], p_.tilt_gain * x[2]);
  out.rms_before = first_rms;
  out.rms_after = s.n ? std::sqrt(s.e2 / s.n) : 0;

  // Every direction must be pinned by the data: the posterior, in units of
  // the prior, no wider than the allowed share anywhere.
  const Eigen::Vector3d scale = prior_var.cwiseSqrt().cwiseInverse();
  const Eigen::Matrix3d normalised = scale.asDiagonal() * cov * scale.asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(normalised, Eigen::EigenvaluesOnly);
  if (eig.eigenvalues().maxCoeff() > p_.max_posterior_ratio * p_.max_posterior_ratio) {
    out.verdict = AlignVerdict::kUnconstrained;
  } else if (x.dot(prior_info * x) > p_.max_offset_sigma * p_.max_offset_sigma) {
    out.verdict = AlignVerdict::kOutOfBounds;
  } else {
    out.verdict = AlignVerdict::kAligned;
    out.offset = applied;
    return out;
  }
  out.covariance = prior_var.asDiagonal();
  return out;
}

}  // namespace r2d
