// DwaPlanner's watches on the robot's progress (see dwa.hpp): the no-progress watch that
// starts the kept recovery (the robot's pose and the remaining distance to the goal), and
// the social patience (the remaining distance only).
#pragma once

#include "dln/navstack/dwa_config.hpp"
#include "dln/navstack/types.hpp"

namespace dln::navstack {

// Calls since a remaining distance last shrank by `distance` (unset until the first update).
class ProgressWatch {
 public:
  int update(double remaining, double distance) {
    if (ticks_ < 0 || remaining < best_ - distance) {
      best_ = remaining;
      ticks_ = 0;
    } else {
      ++ticks_;
    }
    return ticks_;
  }
  void reset() { ticks_ = -1; }

 private:
  double best_ = 0.0;  // remaining distance when progress was last counted
  int ticks_ = -1;     // -1: unset
};

// Calls the robot has stayed within `distance` and `angle` of one pose (the anchor).
class StuckWatch {
 public:
  int update(const Pose2& robot, double distance, double angle);
  void reset() {
    set_ = false;
    ticks_ = 0;
  }

 private:
  Pose2 anchor_;
  bool set_ = false;
  int ticks_ = 0;
};

// The no-progress recovery's trigger: the robot has stayed near one pose for stuck_timeout,
// or (progress_timeout > 0) the remaining distance has not shrunk by progress_distance for
// progress_timeout. Time is counted in calls x control_period.
class NoProgressWatch {
 public:
  explicit NoProgressWatch(const DwaConfig& config) : config_(config) {}
  // One call (not counted while a recovery motion runs); true: recover now (both watches
  // start again).
  bool update(const Pose2& robot, double remaining);
  void newGoal() { progress_.reset(); }  // a re-plan keeps it: its remaining distance is comparable
  void reset() {
    stuck_.reset();
    progress_.reset();
  }

 private:
  DwaConfig config_;
  StuckWatch stuck_;
  ProgressWatch progress_;
};

// Social patience (social_patience > 0): counted on every call and reset only by progress or
// a new goal; once it has seen no progress_distance of progress for social_patience, the
// rollouts' social weight is social_weight * social_relief.
class SocialPatience {
 public:
  explicit SocialPatience(const DwaConfig& config) : config_(config) {}
  // One call: whether the patience has run out (always false with social_patience = 0).
  bool update(double remaining);
  double socialWeight(bool relieved) const {
    return config_.social_weight * (relieved ? config_.social_relief : 1.0);
  }
  void reset() { watch_.reset(); }

 private:
  DwaConfig config_;
  ProgressWatch watch_;
};

}  // namespace dln::navstack
