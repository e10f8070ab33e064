#include "dln/navstack/progress_watch.hpp"

#include <cmath>

#include "dln/navstack/angle.hpp"

namespace dln::navstack {

int StuckWatch::update(const Pose2& robot, double distance, double angle) {
  if (!set_ || std::hypot(robot.x - anchor_.x, robot.y - anchor_.y) > distance ||
      std::abs(wrapAngle(robot.yaw - anchor_.yaw)) > angle) {
    anchor_ = robot;
    set_ = true;
    ticks_ = 0;
  } else {
    ++ticks_;
  }
  return ticks_;
}

bool NoProgressWatch::update(const Pose2& robot, double remaining) {
  const int stuck = stuck_.update(robot, config_.stuck_distance, config_.stuck_angle);
  bool no_progress = false;
  if (config_.progress_timeout > 0.0) {
    no_progress = progress_.update(remaining, config_.progress_distance) * config_.control_period >=
                  config_.progress_timeout;
  }
  if (no_progress || (config_.stuck_timeout > 0.0 && stuck * config_.control_period >= config_.stuck_timeout)) {
    reset();
    return true;
  }
  return false;
}

bool SocialPatience::update(double remaining) {
  if (config_.social_patience <= 0.0) return false;
  return watch_.update(remaining, config_.progress_distance) * config_.control_period >= config_.social_patience;
}

}  // namespace dln::navstack
