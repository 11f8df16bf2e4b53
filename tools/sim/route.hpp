// The scripted drive: route legs turned into a time-parametrised path of
// straight runs, arcs and turns in place at the scenario's speeds.
#pragma once

#include <vector>

#include "scenario.hpp"

namespace r2d::sim {

struct Motion {
  double x = 0, y = 0, yaw = 0;
  double vx = 0, vy = 0, yaw_rate = 0;  // world velocity, rad/s
  int segment = 0;                      // index of the segment being driven
  bool done = false;
};

class Trajectory {
 public:
  explicit Trajectory(const ScenarioSpec& s);
  Motion at(double t) const;
  double duration() const { return segments_.empty() ? 0 : segments_.back().t1; }
  size_t segments() const { return segments_.size(); }
  double distance() const { return distance_; }

 private:
  struct Segment {
    enum Kind { kLine, kTurn, kArc } kind;
    double t0, t1;
    double x, y, yaw;  // start pose
    double length;     // m (line), rad (turn: signed), rad (arc: signed sweep)
    double radius;     // arc
  };
  void add_line(double len);
  void add_turn(double dyaw);
  void add_arc(double radius, double sweep);
  std::vector<Segment> segments_;
  double x_, y_, yaw_, t_ = 0, speed_, turn_rate_, distance_ = 0;
};

}  // namespace r2d::sim
