// DwaPlanner's recoveries (see dwa.hpp): brake, rotate in place, back up or stop, one call
// at a time when no rollout is valid, or kept running (the no-progress recovery) until the
// rotation or the back-up is done, re-checked for collisions every call.
#pragma once

#include <algorithm>
#include <vector>

#include "dln/navstack/costmap.hpp"
#include "dln/navstack/dwa_config.hpp"
#include "dln/navstack/rollout.hpp"
#include "dln/navstack/types.hpp"
#include "dln/planning/cost_grid.hpp"

namespace dln::navstack {

class Recovery {
 public:
  explicit Recovery(const DwaConfig& config) : config_(config), footprint_(config) {}
  void reset() {
    running_ = Command::Mode::Normal;
    left_ = 0;
  }
  // A running rotation or back-up goes on while its next stretch stays collision-free: true,
  // with cmd's mode, velocity and trajectory set. Else it ends (false; cmd.trajectory may
  // hold the poses checked).
  bool proceed(const LayeredCostmap& cm, const Pose2& robot, Command& cmd);
  // The recovery command for the robot moving at v (see dwa.hpp for the order of the
  // choices); persist: keep a rotation or back-up running in the next calls.
  Command recover(const Pose2& robot, double v, const planning::Point& local_goal, const LayeredCostmap& cm,
                  Command cmd, bool persist);
  // The sequence's motions (recovery_sequence.hpp), kept running like recover(persist):
  // a back-up of backup_distance (padded footprint, else bare) / a rotation of
  // recovery_rotate_angle toward the local goal, else away; false (cmd unchanged) when no
  // such motion is free.
  bool backUpIfFree(const LayeredCostmap& cm, const Pose2& robot, Command& cmd);
  bool spinIfFree(const LayeredCostmap& cm, const Pose2& robot, const planning::Point& local_goal, Command& cmd);
  // Standing still for recovery_wait.
  Command wait(Command cmd);

 private:
  // Whether the footprint stays free over `angle` of rotation toward dir (+-1) / over
  // `distance` straight back; the poses checked go to *poses (the robot's first). bare:
  // without the footprint's padding.
  bool rotationFree(const LayeredCostmap& cm, const Pose2& robot, double dir, double angle, bool bare,
                    std::vector<Pose2>* poses) const;
  bool backupFree(const LayeredCostmap& cm, const Pose2& robot, double distance, bool bare,
                  std::vector<Pose2>* poses) const;
  Command backUp(Command cmd, bool persist);
  Command rotate(Command cmd, double dir, bool persist);
  double rotateSpeed() const { return std::min(config_.recovery_w, config_.max_w); }
  double backupSpeed() const { return std::min(config_.backup_speed, config_.max_v); }

  DwaConfig config_;
  FootprintCheck footprint_;
  Command::Mode running_ = Command::Mode::Normal;  // Rotate or BackUp while one runs
  double running_dir_ = 0.0;
  int left_ = 0;  // calls left
};

}  // namespace dln::navstack
