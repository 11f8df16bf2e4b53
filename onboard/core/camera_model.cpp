#include "camera_model.hpp"

namespace r2d {

Eigen::Matrix3d rotation_from_rpy(double roll, double pitch, double yaw) {
  return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Isometry3d optical_to_body(const CameraConfig& cam) {
  // Columns: optical x (right) = mount -y, optical y (down) = mount -z,
  // optical z (forward) = mount x.
  Eigen::Matrix3d optical_to_mount;
  optical_to_mount << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() =
      rotation_from_rpy(cam.mount_rpy[0], cam.mount_rpy[1], cam.mount_rpy[2]) * optical_to_mount;
  t.translation() = Eigen::Vector3d(cam.mount_xyz[0], cam.mount_xyz[1], cam.mount_xyz[2]);
  return t;
}

}  // namespace r2d
