// The last few seconds of localisation in a fixed ring, and the pose at any
// instant between two samples. A time outside the samples, or between two
// samples further apart than the allowed gap, has no pose: a depth frame is
// never fused with a stale or extrapolated one.
#pragma once

#include <Eigen/Geometry>
#include <vector>

#include "core/inputs.hpp"

namespace r2d {

struct RigidPose {
  Eigen::Vector3d position;
  Eigen::Quaterniond orientation;  // body -> world
  Eigen::Vector3d position_std, attitude_std;
};

class PoseBuffer {
 public:
  explicit PoseBuffer(size_t capacity) : ring_(capacity) {}
  // Samples must arrive in time order (the validator guarantees it).
  void push(const PoseSample& p);
  // Forgets every sample: the pose clock stepped back, and an old sample
  // would bracket a frame of the new clock with a pose of the old.
  void clear() { head_ = count_ = 0; }
  bool interpolate(int64_t utime, int64_t max_gap_us, RigidPose* out) const;
  size_t size() const { return count_; }

 private:
  const PoseSample& at(size_t k) const {
    return ring_[(head_ + ring_.size() - count_ + k) % ring_.size()];
  }
  std::vector<PoseSample> ring_;
  size_t head_ = 0, count_ = 0;
};

}  // namespace r2d
