#include "pose_buffer.hpp"

namespace r2d {

void PoseBuffer::push(const PoseSample& p) {
  ring_[head_] = p;
  head_ = (head_ + 1) % ring_.size();
  if (count_ < ring_.size()) ++count_;
}

bool PoseBuffer::interpolate(int64_t utime, int64_t max_gap_us, RigidPose* out) const {
  if (count_ == 0 || utime < at(0).utime || utime > at(count_ - 1).utime) return false;
  // Binary search for the last sample at or before utime.
  size_t lo = 0, hi = count_ - 1;
  while (lo < hi) {
    const size_t mid = (lo + hi + 1) / 2;
    if (at(mid).utime <= utime) {
      lo = mid;
    } else {
      hi = mid - 1;
    }
  }
  const PoseSample& a = at(lo);
  const PoseSample& b = lo + 1 < count_ ? at(lo + 1) : a;
  if (b.utime - a.utime > max_gap_us) return false;
  const double s = b.utime > a.utime ? static_cast<double>(utime - a.utime) /
                                           static_cast<double>(b.utime - a.utime)
                                     : 0.0;
  const Eigen::Vector3d pa(a.position[0], a.position[1], a.position[2]);
  const Eigen::Vector3d pb(b.position[0], b.position[1], b.position[2]);
  const Eigen::Quaterniond qa(a.orientation[0], a.orientation[1], a.orientation[2],
                              a.orientation[3]);
  const Eigen::Quaterniond qb(b.orientation[0], b.orientation[1], b.orientation[2],
                              b.orientation[3]);
  out->position = pa + s * (pb - pa);
  out->orientation = qa.normalized().slerp(s, qb.normalized());
  out->position_std = Eigen::Vector3d(a.position_std[0], a.position_std[1], a.position_std[2]);
  out->attitude_std = Eigen::Vector3d(a.attitude_std[0], a.attitude_std[1], a.attitude_std[2]);
  return true;
}

}  // namespace r2d
