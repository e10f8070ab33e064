// A recorded person's path (docs/scenarios.md#recorded-crowds): piecewise-linear
// interpolation of timed samples. ROS-free; times in s of episode time, positions in m.
#pragma once

#include <stdexcept>
#include <vector>

#include "dln/scenario/scenario.hpp"
#include "dln/sim/geometry.hpp"

namespace dln::sim {

// Bad samples: fewer than 2, a non-finite number, or times that do not strictly increase.
class TrajectoryError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

class RecordedTrajectory {
 public:
  // Throws TrajectoryError naming the bad sample.
  explicit RecordedTrajectory(std::vector<scenario::TimedPoint> samples);

  double firstTime() const { return samples_.front().t; }  // s: the person appears
  double lastTime() const { return samples_.back().t; }    // s: the person leaves after it
  // In the world at time t: firstTime() <= t <= lastTime().
  bool presentAt(double t) const { return t >= firstTime() && t <= lastTime(); }
  // The position at t, linear between the two samples around it; the first (last) sample's
  // position before (after) the recording.
  Vec2 positionAt(double t) const;
  // The velocity at t: the slope of the segment holding t (at a sample, the segment that
  // starts there; at the last sample, the last segment); zero outside [firstTime, lastTime].
  Vec2 velocityAt(double t) const;
  const std::vector<scenario::TimedPoint>& samples() const { return samples_; }

 private:
  // Index i of the segment [i, i + 1] holding t (clamped to the first and the last).
  size_t segment(double t) const;

  std::vector<scenario::TimedPoint> samples_;
};

}  // namespace dln::sim
