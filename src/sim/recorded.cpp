// Recorded trajectories: validation and piecewise-linear interpolation; see the header.
#include "dln/sim/recorded.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace dln::sim {

RecordedTrajectory::RecordedTrajectory(std::vector<scenario::TimedPoint> samples) : samples_(std::move(samples)) {
  if (samples_.size() < 2) {
    throw TrajectoryError("recorded trajectory: needs at least 2 samples, got " + std::to_string(samples_.size()));
  }
  for (size_t i = 0; i < samples_.size(); ++i) {
    const auto& s = samples_[i];
    if (!std::isfinite(s.t) || !std::isfinite(s.x) || !std::isfinite(s.y)) {
      throw TrajectoryError("recorded trajectory: sample " + std::to_string(i) + " is not finite");
    }
    if (i > 0 && !(s.t > samples_[i - 1].t)) {
      throw TrajectoryError("recorded trajectory: sample " + std::to_string(i) +
                            "'s time is not after the previous sample's (times must increase)");
    }
  }
}

size_t RecordedTrajectory::segment(double t) const {
  // first sample with time > t; the segment starts one before it
  const auto after = std::upper_bound(samples_.begin(), samples_.end(), t,
                                      [](double v, const scenario::TimedPoint& s) { return v < s.t; });
  const size_t i = static_cast<size_t>(after - samples_.begin());
  return std::clamp<size_t>(i == 0 ? 0 : i - 1, 0, samples_.size() - 2);
}

Vec2 RecordedTrajectory::positionAt(double t) const {
  if (t <= firstTime()) return {samples_.front().x, samples_.front().y};
  if (t >= lastTime()) return {samples_.back().x, samples_.back().y};
  const size_t i = segment(t);
  const auto& a = samples_[i];
  const auto& b = samples_[i + 1];
  const double u = (t - a.t) / (b.t - a.t);
  return {a.x + u * (b.x - a.x), a.y + u * (b.y - a.y)};
}

Vec2 RecordedTrajectory::velocityAt(double t) const {
  if (!presentAt(t)) return {};
  const size_t i = segment(t);
  const auto& a = samples_[i];
  const auto& b = samples_[i + 1];
  const double dt = b.t - a.t;
  return {(b.x - a.x) / dt, (b.y - a.y) / dt};
}

}  // namespace dln::sim
