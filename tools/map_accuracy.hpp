// Elevation-map accuracy against simulator truth: replays a log through the
// onboard process and, once per second of log time, scores the grid's known
// cells ahead of the rover - cells the wheels have not reached, so only
// frames seen before the wheels got there contribute - against the true
// terrain before the traverse.
#pragma once

#include <array>
#include <string>

#include "core/config.hpp"

namespace r2d {

struct MapAccuracy {
  static constexpr int kBands = 4;
  static constexpr double kEdges[kBands + 1] = {0.5, 1.0, 2.0, 3.0, 4.5};  // m from the camera
  std::array<double, kBands> rms_rigid{}, rms_all{}, bias_all{};
  // RMSE once each snapshot's mean error in the band is removed: the shape
  // DEM-Kin feels (a common level does not move a joint angle).
  std::array<double, kBands> shape_all{};
  std::array<double, kBands> coverage{};  // known / all rigid cells in view
  // Each cell's own standard deviation against its error: the share of
  // known cells within 1 and 2 of it (68 % / 95 % if it is honest), and its
  // RMS beside the RMSE.
  std::array<double, kBands> within_1sd{}, within_2sd{}, sd_rms{};
  std::array<long long, kBands> cells_rigid{}, cells_all{};
  double rms_rigid_05_3 = 0, coverage_05_3 = 0;
  long long snapshots = 0;
  // 0.5-3 m from the camera, by what the cell is: one of the five materials
  // (every fine cell of it the same), a rock edge (rock and ground in one
  // cell), or a shadow edge (a known cell next to one the camera did not
  // see, whatever its material). Bias = mean(map - truth).
  static constexpr int kClasses = 7;
  std::array<double, kClasses> bias{}, rms{};
  std::array<long long, kClasses> cells{};
  static const char* class_name(int c);
  // Frames registered to the map (FrameAligner), and against the truth: the
  // camera's true height and tilt error from its pose (RMS over the frames
  // tried) and what is left of it after the applied offset.
  long long frames_tried = 0;
  std::array<long long, 5> frames_by_verdict{};
  // dz (m), tilt x, tilt y (rad), and the height error 1.5 m ahead (m)
  std::array<double, 4> offset_true_rms{}, offset_left_rms{};
  long long frames_scored = 0;  // tried frames with a pose and a truth at their time
};

// Throws std::runtime_error if the log or its terrain files cannot be read.
MapAccuracy evaluate_map_accuracy(const Config& cfg, const std::string& log);

}  // namespace r2d
