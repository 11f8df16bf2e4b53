// Forward kinematics of the six-wheel rocker-bogie chassis: where each axle
// is, given the body pose and the joint angles. Shared by every component
// that places the rover (the simulator's contact solver, DEM-Kin); how the
// pose and joints are *found* is each component's own business.
//
// Conventions (see README "Conventions"):
//  - body frame x forward, y left, z up; origin midway between the rocker
//    pivots; attitude is Z-Y-X (yaw psi, pitch theta, roll phi), so a nose-up
//    body has negative pitch and a left-side-up body has positive roll;
//  - joint angles are inclinations, positive when the link's front end rises;
//  - the differential ties the rockers: right rocker = -left rocker, so the
//    body pitch is the mean of the two rockers' pitches; rocker_diff =
//    left - right = 2 * rocker;
//  - wheels are ordered LF, LM, LR, RF, RM, RR.
#pragma once

#include <Eigen/Geometry>
#include <array>

#include "config.hpp"

namespace r2d {

constexpr int kNumWheels = 6;
enum Wheel : int { kLF = 0, kLM, kLR, kRF, kRM, kRR };

struct Joints {
  double rocker = 0;       // left rocker inclination relative to the body
  double bogie_left = 0;   // alpha1, relative to the left rocker
  double bogie_right = 0;  // alpha2, relative to the right rocker
  double rocker_diff() const { return 2.0 * rocker; }
};

struct Attitude {
  double roll = 0, pitch = 0, yaw = 0;
};

// Axle centres in the body frame.
std::array<Eigen::Vector3d, kNumWheels> axle_centres_body(const RoverGeometry& g, const Joints& j);
// Bogie pivots (left, right) in the body frame.
std::array<Eigen::Vector3d, 2> bogie_pivots_body(const RoverGeometry& g, const Joints& j);

// Body -> world rotation of a Z-Y-X attitude, and its inverse.
Eigen::Matrix3d body_to_world(const Attitude& a);
Attitude attitude_from_rotation(const Eigen::Matrix3d& r);
Attitude attitude_from_quaternion(double w, double x, double y, double z);

}  // namespace r2d
