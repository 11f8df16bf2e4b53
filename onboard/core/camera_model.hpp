// Camera geometry shared by everything that turns pixels into rays: the
// configured mount (camera -> body) and the optical-frame convention
// (z along the optical axis, x right, y down).
#pragma once

#include <Eigen/Geometry>

#include "config.hpp"

namespace r2d {

// Rotation of a Z-Y-X (yaw, pitch, roll) Euler triple.
Eigen::Matrix3d rotation_from_rpy(double roll, double pitch, double yaw);

// Transform taking points in the camera *optical* frame to the body frame.
Eigen::Isometry3d optical_to_body(const CameraConfig& cam);

// Direction in the optical frame, scaled so that its z component is 1: a
// pixel with depth d (along the optical axis) is at d * ray.
inline Eigen::Vector3d optical_ray(double u, double v, double fx, double fy, double cx, double cy) {
  return Eigen::Vector3d((u - cx) / fx, (v - cy) / fy, 1.0);
}

}  // namespace r2d
