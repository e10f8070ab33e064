#include "dln/navstack/recovery.hpp"

#include <algorithm>
#include <cmath>

#include "dln/navstack/angle.hpp"

namespace dln::navstack {

bool Recovery::proceed(const LayeredCostmap& cm, const Pose2& robot, Command& cmd) {
  if (left_ > 0) {
    --left_;
    cmd.recovery = true;
    // the next stretch of the motion (shorter than the first check: the rest was checked)
    if (running_ == Command::Mode::Rotate &&
        rotationFree(cm, robot, running_dir_, std::min(0.3, config_.recovery_rotate_angle), false, &cmd.trajectory)) {
      cmd.mode = Command::Mode::Rotate;
      cmd.w = running_dir_ * rotateSpeed();
      return true;
    }
    if (running_ == Command::Mode::BackUp &&
        backupFree(cm, robot, std::min(0.1, config_.backup_distance), false, &cmd.trajectory)) {
      cmd.mode = Command::Mode::BackUp;
      cmd.v = -backupSpeed();
      return true;
    }
    if (running_ == Command::Mode::Wait) {
      cmd.mode = Command::Mode::Wait;
      cmd.trajectory.assign(1, robot);
      return true;
    }
    left_ = 0;
    cmd.recovery = false;
  }
  running_ = Command::Mode::Normal;
  return false;
}

Command Recovery::recover(const Pose2& robot, double v, const planning::Point& lg, const LayeredCostmap& cm,
                          Command cmd, bool persist) {
  cmd.recovery = true;
  cmd.v = 0.0;
  cmd.w = 0.0;
  cmd.trajectory.assign(1, robot);
  if (std::abs(v) > config_.brake_speed) {  // the base brakes at its acceleration limit
    cmd.mode = Command::Mode::Brake;
    return cmd;
  }
  const double err = wrapAngle(std::atan2(lg.y - robot.y, lg.x - robot.x) - robot.yaw);
  const double first = err >= 0.0 ? 1.0 : -1.0;
  // with the padded footprint; then, wedged within the padding (e.g. beside a mark the
  // lidar cannot see to clear), with the bare one rather than stopping for good
  for (const bool bare : {false, true}) {
    if (bare && config_.footprint.padding <= 0.0) break;
    // the local goal behind: backing up goes toward it
    if (std::abs(err) > 2.0 && backupFree(cm, robot, config_.backup_distance, bare, &cmd.trajectory))
      return backUp(std::move(cmd), persist);
    for (const double dir : {first, -first}) {
      // recovery_backup_first (the expert's): blocked on the local goal's side, backing up
      // makes room to turn that way
      // (turning away only to have the planner turn back again oscillates in place)
      if (dir != first && config_.recovery_backup_first &&
          backupFree(cm, robot, config_.backup_distance, bare, &cmd.trajectory))
        return backUp(std::move(cmd), persist);
      if (rotationFree(cm, robot, dir, config_.recovery_rotate_angle, bare, &cmd.trajectory))
        return rotate(std::move(cmd), dir, persist);
    }
    if (backupFree(cm, robot, config_.backup_distance, bare, &cmd.trajectory)) return backUp(std::move(cmd), persist);
  }
  cmd.trajectory.assign(1, robot);
  cmd.mode = Command::Mode::Stop;
  return cmd;
}

Command Recovery::backUp(Command cmd, bool persist) {
  cmd.mode = Command::Mode::BackUp;
  cmd.v = -backupSpeed();
  if (persist) {
    running_ = Command::Mode::BackUp;
    left_ = static_cast<int>(std::ceil(config_.backup_distance / -cmd.v / config_.control_period)) - 1;
  }
  return cmd;
}

bool Recovery::backUpIfFree(const LayeredCostmap& cm, const Pose2& robot, Command& cmd) {
  std::vector<Pose2> poses;
  for (const bool bare : {false, true}) {
    if (bare && config_.footprint.padding <= 0.0) break;
    if (!backupFree(cm, robot, config_.backup_distance, bare, &poses)) continue;
    cmd.recovery = true;
    cmd.w = 0.0;
    cmd.trajectory = std::move(poses);
    cmd = backUp(std::move(cmd), true);
    return true;
  }
  return false;
}

bool Recovery::spinIfFree(const LayeredCostmap& cm, const Pose2& robot, const planning::Point& lg, Command& cmd) {
  const double err = wrapAngle(std::atan2(lg.y - robot.y, lg.x - robot.x) - robot.yaw);
  const double first = err >= 0.0 ? 1.0 : -1.0;
  std::vector<Pose2> poses;
  for (const double dir : {first, -first}) {
    if (!rotationFree(cm, robot, dir, config_.recovery_rotate_angle, false, &poses)) continue;
    cmd.recovery = true;
    cmd.v = 0.0;
    cmd.trajectory = std::move(poses);
    cmd = rotate(std::move(cmd), dir, true);
    return true;
  }
  return false;
}

Command Recovery::wait(Command cmd) {
  cmd.recovery = true;
  cmd.mode = Command::Mode::Wait;
  cmd.v = 0.0;
  cmd.w = 0.0;
  running_ = Command::Mode::Wait;
  left_ = std::max(0, static_cast<int>(std::ceil(config_.recovery_wait / config_.control_period)) - 1);
  return cmd;
}

Command Recovery::rotate(Command cmd, double dir, bool persist) {
  const double w = rotateSpeed();
  cmd.mode = Command::Mode::Rotate;
  cmd.w = dir * w;
  if (persist) {
    running_ = Command::Mode::Rotate;
    running_dir_ = dir;
    left_ = static_cast<int>(std::ceil(config_.recovery_rotate_angle / w / config_.control_period)) - 1;
  }
  return cmd;
}

bool Recovery::rotationFree(const LayeredCostmap& cm, const Pose2& robot, double dir, double angle, bool bare,
                            std::vector<Pose2>* poses) const {
  const int steps = std::max(1, static_cast<int>(std::ceil(angle / 0.1)));
  if (poses) poses->assign(1, robot);
  for (int k = 1; k <= steps; ++k) {
    const double yaw = robot.yaw + dir * angle * k / steps;
    if (footprint_.collides(cm, robot.x, robot.y, std::cos(yaw), std::sin(yaw), bare)) return false;
    if (poses) poses->push_back({robot.x, robot.y, wrapAngle(yaw)});
  }
  return true;
}

bool Recovery::backupFree(const LayeredCostmap& cm, const Pose2& robot, double distance, bool bare,
                          std::vector<Pose2>* poses) const {
  const double c = std::cos(robot.yaw), s = std::sin(robot.yaw);
  const int steps = std::max(1, static_cast<int>(std::ceil(distance / 0.05)));
  if (poses) poses->assign(1, robot);
  for (int k = 1; k <= steps; ++k) {
    const double d = distance * k / steps;
    const double x = robot.x - c * d, y = robot.y - s * d;
    if (footprint_.collides(cm, x, y, c, s, bare)) return false;
    if (poses) poses->push_back({x, y, robot.yaw});
  }
  return true;
}

}  // namespace dln::navstack
