#include "route.hpp"

#include <algorithm>
#include <cmath>

namespace r2d::sim {

namespace {
double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }
}  // namespace

Trajectory::Trajectory(const ScenarioSpec& s)
    : x_(s.start_x),
      y_(s.start_y),
      yaw_(s.start_heading),
      speed_(s.speed),
      turn_rate_(s.turn_rate) {
  for (const RouteLeg& l : s.route) {
    switch (l.kind) {
      case RouteLeg::kGoto: {
        const double dx = l.a - x_, dy = l.b - y_;
        const double d = std::hypot(dx, dy);
        if (d < 1e-6) break;
        add_turn(wrap(std::atan2(dy, dx) - yaw_));
        add_line(d);
        break;
      }
      case RouteLeg::kArc: add_arc(l.a, l.b); break;
      case RouteLeg::kTurn: add_turn(l.a); break;
    }
  }
}

void Trajectory::add_line(double len) {
  const double dt = len / speed_;
  segments_.push_back(Segment{Segment::kLine, t_, t_ + dt, x_, y_, yaw_, len, 0});
  x_ += len * std::cos(yaw_);
  y_ += len * std::sin(yaw_);
  t_ += dt;
  distance_ += len;
}

void Trajectory::add_turn(double dyaw) {
  if (std::fabs(dyaw) < 1e-6) return;
  const double dt = std::fabs(dyaw) / turn_rate_;
  segments_.push_back(Segment{Segment::kTurn, t_, t_ + dt, x_, y_, yaw_, dyaw, 0});
  yaw_ = wrap(yaw_ + dyaw);
  t_ += dt;
}

void Trajectory::add_arc(double radius, double sweep) {
  const double len = std::fabs(radius * sweep);
  const double dt = len / speed_;
  segments_.push_back(Segment{Segment::kArc, t_, t_ + dt, x_, y_, yaw_, sweep, radius});
  const double s = sweep > 0 ? 1.0 : -1.0;
  // Centre of the arc lies to the left for a left turn.
  const double cx = x_ - s * radius * std::sin(yaw_), cy = y_ + s * radius * std::cos(yaw_);
  yaw_ = wrap(yaw_ + sweep);
  x_ = cx + s * radius * std::sin(yaw_);
  y_ = cy - s * radius * std::cos(yaw_);
  t_ += dt;
  distance_ += len;
}

Motion Trajectory::at(double t) const {
  Motion m;
  if (segments_.empty()) {
    m.x = x_;
    m.y = y_;
    m.yaw = yaw_;
    m.done = true;
    return m;
  }
  size_t k = 0;
  while (k + 1 < segments_.size() && t >= segments_[k].t1) ++k;
  const Segment& s = segments_[k];
  const double tau = std::clamp(t - s.t0, 0.0, s.t1 - s.t0);
  m.segment = static_cast<int>(k);
  m.done = t >= segments_.back().t1;
  const bool moving = !m.done;
  switch (s.kind) {
    case Segment::kLine:
      m.x = s.x + speed_ * tau * std::cos(s.yaw);
      m.y = s.y + speed_ * tau * std::sin(s.yaw);
      m.yaw = s.yaw;
      if (moving) {
        m.vx = speed_ * std::cos(s.yaw);
        m.vy = speed_ * std::sin(s.yaw);
      }
      break;
    case Segment::kTurn: {
      const double sgn = s.length > 0 ? 1.0 : -1.0;
      m.x = s.x;
      m.y = s.y;
      m.yaw = wrap(s.yaw + sgn * turn_rate_ * tau);
      if (moving) m.yaw_rate = sgn * turn_rate_;
      break;
    }
    case Segment::kArc: {
      const double sgn = s.length > 0 ? 1.0 : -1.0;
      const double cx = s.x - sgn * s.radius * std::sin(s.yaw);
      const double cy = s.y + sgn * s.radius * std::cos(s.yaw);
      m.yaw = wrap(s.yaw + sgn * speed_ * tau / s.radius);
      m.x = cx + sgn * s.radius * std::sin(m.yaw);
      m.y = cy - sgn * s.radius * std::cos(m.yaw);
      if (moving) {
        m.vx = speed_ * std::cos(m.yaw);
        m.vy = speed_ * std::sin(m.yaw);
        m.yaw_rate = sgn * speed_ / s.radius;
      }
      break;
    }
  }
  return m;
}

}  // namespace r2d::sim
