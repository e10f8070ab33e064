#include "dln/navstack/dwa.hpp"

#include "dln/planning/global_path.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace dln::navstack {

namespace {

bool positiveFinite(double v) { return std::isfinite(v) && v > 0.0; }
bool nonNegativeFinite(double v) { return std::isfinite(v) && v >= 0.0; }

const DwaConfig& validated(const DwaConfig& config) {
  config.validate();
  return config;
}

}  // namespace

void DwaConfig::validate() const {
  if (!positiveFinite(max_v) || !positiveFinite(max_w)) throw ConfigError("dwa: max_v and max_w must be > 0");
  if (!std::isfinite(min_v) || min_v > max_v || min_v < -max_v)
    throw ConfigError("dwa: min_v must be in [-max_v, max_v]");
  if (!positiveFinite(acc_v) || !positiveFinite(acc_w) || !positiveFinite(control_period))
    throw ConfigError("dwa: acc_v, acc_w and control_period must be > 0");
  if (v_samples < 1 || w_samples < 1 || v_samples * w_samples > 10000)
    throw ConfigError("dwa: v_samples and w_samples must be >= 1 (and their product <= 10000)");
  if (!positiveFinite(sim_step) || !positiveFinite(sim_time) || sim_time < sim_step || sim_time / sim_step > 1000.0)
    throw ConfigError("dwa: need 0 < sim_step <= sim_time and at most 1000 steps");
  if (!positiveFinite(footprint.length) || !positiveFinite(footprint.width) || !nonNegativeFinite(footprint.padding))
    throw ConfigError("dwa: footprint length and width must be > 0, padding >= 0");
  if (!positiveFinite(circumscribed_radius)) throw ConfigError("dwa: circumscribed_radius must be > 0");
  if (!nonNegativeFinite(path_weight) || !nonNegativeFinite(goal_weight) || !nonNegativeFinite(obstacle_weight) ||
      !nonNegativeFinite(social_weight) || !nonNegativeFinite(speed_weight))
    throw ConfigError("dwa: the scoring weights must be >= 0");
  if (!positiveFinite(lookahead) || !nonNegativeFinite(forward_point_distance) || !positiveFinite(goal_stop_distance))
    throw ConfigError("dwa: lookahead and goal_stop_distance must be > 0, forward_point_distance >= 0");
  if (grid_downsample < 1 || grid_downsample > 16) throw ConfigError("dwa: grid_downsample must be in 1..16");
  if (!nonNegativeFinite(goal_field_social_factor) || !nonNegativeFinite(goal_field_obstacle_factor) ||
      !nonNegativeFinite(goal_field_max_person_speed))
    throw ConfigError("dwa: goal_field_social_factor, goal_field_obstacle_factor, goal_field_max_person_speed must be >= 0");
  if (!nonNegativeFinite(grid_block_radius) || !nonNegativeFinite(unreachable_penalty))
    throw ConfigError("dwa: grid_block_radius and unreachable_penalty must be >= 0");
  if (!nonNegativeFinite(person_radius) || !nonNegativeFinite(person_margin) || !nonNegativeFinite(person_reject_time))
    throw ConfigError("dwa: person_radius, person_margin and person_reject_time must be >= 0");
  if (!nonNegativeFinite(brake_speed) || !positiveFinite(recovery_w) || !positiveFinite(recovery_rotate_angle) ||
      !positiveFinite(backup_speed) || !positiveFinite(backup_distance))
    throw ConfigError("dwa: brake_speed >= 0; recovery_w, recovery_rotate_angle, backup_speed, backup_distance > 0");
  if (!nonNegativeFinite(stuck_timeout) || !nonNegativeFinite(stuck_distance) || !nonNegativeFinite(stuck_angle))
    throw ConfigError("dwa: stuck_timeout, stuck_distance and stuck_angle must be >= 0");
  if (!nonNegativeFinite(progress_timeout) || !nonNegativeFinite(progress_distance))
    throw ConfigError("dwa: progress_timeout and progress_distance must be >= 0");
  if (!nonNegativeFinite(social_patience) || !std::isfinite(social_relief) || social_relief < 0.0 || social_relief > 1.0)
    throw ConfigError("dwa: social_patience must be >= 0 and social_relief in [0, 1]");
  if (!nonNegativeFinite(twirling_weight) || !positiveFinite(max_rollout_rotation))
    throw ConfigError("dwa: twirling_weight must be >= 0, max_rollout_rotation > 0");
  if (!nonNegativeFinite(replan_interval) || !positiveFinite(replan_robot_radius))
    throw ConfigError("dwa: replan_interval must be >= 0, replan_robot_radius > 0");
  if (!nonNegativeFinite(path_search_back) || !nonNegativeFinite(path_search_ahead))
    throw ConfigError("dwa: path_search_back and path_search_ahead must be >= 0");
  if (!nonNegativeFinite(recovery_wait)) throw ConfigError("dwa: recovery_wait must be >= 0");
  parseRecoverySequence(recovery_sequence);  // throws ConfigError naming an unknown behaviour
}

DwaConfig DwaConfig::expert() {
  DwaConfig c;
  // people as the costmap's snapshot, not predicted: stopping for predicted people lets them
  // walk into the robot's personal space; the patience keeps one standing in the way from
  // stopping the robot for good. The baseline's horizon and social weight: a 3 s horizon and
  // a weight of 9 held it in doors and corridors (decision 0031)
  c.predict_people = false;
  c.social_patience = 8.0;
  c.social_relief = 0.2;
  c.progress_timeout = 15.0;
  c.recovery_backup_first = true;
  return c;
}

DwaPlanner::DwaPlanner(const DwaConfig& config)
    : config_(validated(config)),
      patience_(config_),
      progress_(config_),
      recovery_(config_),
      sequence_(parseRecoverySequence(config_.recovery_sequence)),
      fields_(config_),
      rollouts_(config_),
      critics_(config_) {}

void DwaPlanner::reset() {
  input_.clear();
  path_.clear();
  arc_.clear();
  hint_ = SIZE_MAX;
  calls_ = 0;
  last_replan_ = -1000000;
  progress_.reset();
  patience_.reset();
  recovery_.reset();
  sequence_.progress();
  sequence_watch_.reset();
}

void DwaPlanner::updatePath(const std::vector<planning::Point>& path) {
  bool same = path.size() == input_.size();
  for (size_t i = 0; same && i < path.size(); ++i) same = path[i].x == input_[i].x && path[i].y == input_[i].y;
  if (same) return;
  input_ = path;
  progress_.newGoal();  // a new goal (a re-plan keeps the watches: its remaining distance is comparable)
  patience_.reset();
  setActivePath(path);
}

void DwaPlanner::setActivePath(const std::vector<planning::Point>& path) {
  path_ = path;
  arc_.resize(path_.size());
  if (!arc_.empty()) arc_[0] = 0.0;
  for (size_t i = 1; i < path_.size(); ++i)
    arc_[i] = arc_[i - 1] + std::hypot(path_[i].x - path_[i - 1].x, path_[i].y - path_[i - 1].y);
  hint_ = SIZE_MAX;
}

size_t DwaPlanner::closestIndex(const planning::Point& robot) {
  size_t lo = 0, hi = path_.size() - 1;
  if (hint_ < path_.size()) {
    lo = hint_;
    while (lo > 0 && arc_[hint_] - arc_[lo - 1] <= config_.path_search_back) --lo;
    hi = hint_;
    while (hi + 1 < path_.size() && arc_[hi + 1] - arc_[hint_] <= config_.path_search_ahead) ++hi;
  }
  size_t best = lo;
  double best_d = std::numeric_limits<double>::infinity();
  for (size_t i = lo; i <= hi; ++i) {
    const double dx = path_[i].x - robot.x, dy = path_[i].y - robot.y;
    const double d = dx * dx + dy * dy;
    if (d < best_d) {
      best_d = d;
      best = i;
    }
  }
  hint_ = best;
  return best;
}

DwaPlanner::LocalGoal DwaPlanner::localGoal(const Pose2& robot, Command& cmd) {
  LocalGoal g;
  g.closest = closestIndex({robot.x, robot.y});
  g.goal_index = path_.size() - 1;
  for (size_t j = g.closest; j < path_.size(); ++j)
    if (arc_[j] - arc_[g.closest] >= config_.lookahead) {
      g.goal_index = j;
      break;
    }
  cmd.closest_index = g.closest;
  cmd.local_goal = path_[g.goal_index];
  return g;
}

bool DwaPlanner::replanAllowed() const {
  return config_.replan && (calls_ - last_replan_) * config_.control_period >= config_.replan_interval;
}

bool DwaPlanner::replan(const Pose2& robot, const LayeredCostmap& cm) {
  last_replan_ = calls_;
  planning::CostGridConfig grid_config;
  grid_config.robot_radius = config_.replan_robot_radius;
  grid_config.unknown_is_obstacle = true;
  // all marks first; then only the marks within the window (far ones may be stale: out of
  // the lidar's sight nothing clears them)
  for (const bool window_only : {false, true}) {
    try {
      const planning::CostGrid grid(cm.mapWithObstacles(window_only), grid_config);
      planning::GlobalPath plan = planning::planGlobalPath(grid, {robot.x, robot.y}, input_.back(),
                                                           planning::GlobalPlannerConfig{}, dijkstra_);
      if (plan.points.size() < 2) return false;
      setActivePath(plan.points);
      ++replans_;
      return true;
    } catch (const planning::PlanningError&) {
      // no way around what is known: try with less, else keep the current path
    }
  }
  return false;
}

double DwaPlanner::remainingDistance(const Pose2& robot, size_t closest) const {
  const planning::Point& cp = path_[closest];
  return arc_.back() - arc_[closest] + std::hypot(cp.x - robot.x, cp.y - robot.y);
}

Command DwaPlanner::compute(const Pose2& robot, double v, double w, const std::vector<planning::Point>& global_path,
                            const LayeredCostmap& cm, const std::vector<Person>& people) {
  Command cmd;
  if (!std::isfinite(robot.x) || !std::isfinite(robot.y) || !std::isfinite(robot.yaw))
    throw InputError("dwa: the robot pose must be finite");
  if (!std::isfinite(v)) v = 0.0;
  if (!std::isfinite(w)) w = 0.0;
  if (global_path.empty()) {
    cmd.mode = Command::Mode::NoPath;
    cmd.trajectory.assign(1, robot);
    return cmd;
  }
  updatePath(global_path);
  ++calls_;
  const planning::Point goal = path_.back();
  const double goal_dist = std::hypot(goal.x - robot.x, goal.y - robot.y);
  LocalGoal local = localGoal(robot, cmd);
  if (goal_dist <= config_.goal_stop_distance) {
    cmd.goal_reached = true;
    cmd.mode = Command::Mode::GoalReached;
    cmd.trajectory.assign(1, robot);
    return cmd;
  }
  const double remaining = remainingDistance(robot, local.closest);
  cmd.social_relieved = patience_.update(remaining);  // on every call, a running recovery's too
  if (sequence_watch_.update(remaining, config_.progress_distance) == 0) sequence_.progress();
  // a running recovery goes on while its motion stays collision-free
  if (recovery_.proceed(cm, robot, cmd)) return cmd;
  if (progress_.update(robot, remaining))
    return startRecovery(robot, v, w, goal_dist, local, cm, people, std::move(cmd));
  return drive(robot, v, w, goal_dist, local, cm, people, std::move(cmd));
}

Command DwaPlanner::startRecovery(const Pose2& robot, double v, double w, double goal_dist, LocalGoal local,
                                  const LayeredCostmap& cm, const std::vector<Person>& people, Command cmd) {
  for (size_t tried = 0; tried < sequence_.size(); ++tried) {
    const RecoveryBehaviour b = sequence_.next();
    std::string why;
    Command out = cmd;
    if (tryBehaviour(b, robot, v, w, goal_dist, local, cm, people, &out, &why)) {
      out.recovery_behaviour = behaviourName(b);
      out.recovery_reason = cmd.recovery_reason;
      return out;
    }
    cmd.recovery_reason += std::string(cmd.recovery_reason.empty() ? "" : "; ") + behaviourName(b) + ": " + why;
  }
  cmd.recovery = true;
  cmd.mode = Command::Mode::Stop;
  cmd.v = cmd.w = 0.0;
  cmd.trajectory.assign(1, robot);
  cmd.recovery_behaviour = "none";
  return cmd;
}

bool DwaPlanner::tryBehaviour(RecoveryBehaviour b, const Pose2& robot, double v, double w, double goal_dist,
                              LocalGoal& local, const LayeredCostmap& cm, const std::vector<Person>& people,
                              Command* cmd, std::string* why) {
  switch (b) {
    case RecoveryBehaviour::Escape:
      // a new global path around what the lidar has seen (if allowed), and the recovery motions
      if (replanAllowed() && replan(robot, cm)) {
        cmd->replanned = true;
        local = localGoal(robot, *cmd);
      }
      *cmd = recovery_.recover(robot, v, cmd->local_goal, cm, std::move(*cmd), true);
      return true;
    case RecoveryBehaviour::Replan:
      if (!config_.replan) {
        *why = "re-planning is off";
        return false;
      }
      if (!replanAllowed()) {
        *why = "re-planned less than replan_interval ago";
        return false;
      }
      if (!replan(robot, cm)) {
        *why = "no path round the marks";
        return false;
      }
      cmd->replanned = true;
      local = localGoal(robot, *cmd);
      *cmd = drive(robot, v, w, goal_dist, local, cm, people, std::move(*cmd));
      return true;
    case RecoveryBehaviour::Clear:
      cmd->clear_marks = true;  // one tick standing; the next scan marks what is still there
      cmd->recovery = true;
      cmd->mode = Command::Mode::Wait;
      cmd->v = cmd->w = 0.0;
      cmd->trajectory.assign(1, robot);
      return true;
    case RecoveryBehaviour::BackUp:
      if (recovery_.backUpIfFree(cm, robot, *cmd)) return true;
      *why = "no free space behind the robot";
      return false;
    case RecoveryBehaviour::Spin:
      if (recovery_.spinIfFree(cm, robot, cmd->local_goal, *cmd)) return true;
      *why = "no room to turn in place";
      return false;
    case RecoveryBehaviour::Wait:
      *cmd = recovery_.wait(std::move(*cmd));
      return true;
  }
  *why = "unknown behaviour";
  return false;
}

Command DwaPlanner::drive(const Pose2& robot, double v, double w, double goal_dist, LocalGoal local,
                          const LayeredCostmap& cm, const std::vector<Person>& people, Command cmd) {
  const DynamicWindow window = rollouts_.window(v, w);
  const int steps = rollouts_.horizonSteps();
  const double dt = config_.sim_step;
  const double horizon = steps * dt;
  const double fpd = config_.forward_point_distance * std::clamp((goal_dist - config_.goal_stop_distance) / 1.0, 0.0, 1.0);
  const double reach = std::max(std::abs(window.v_lo), std::abs(window.v_hi)) * horizon;
  fields_.build(cm, robot, reach + fpd, path_, arc_, local.closest, local.goal_index);
  // the local goal cut off from the robot (within the window): plan around the obstacles seen
  if (config_.replan_on_cut_off && fields_.targets() > 0 && fields_.goalTargetsReached() == 0 && replanAllowed() &&
      replan(robot, cm)) {
    cmd.replanned = true;
    local = localGoal(robot, cmd);
    fields_.build(cm, robot, reach + fpd, path_, arc_, local.closest, local.goal_index);
  }
  CriticContext context;
  context.costmap = &cm;
  context.fields = &fields_;
  context.people = config_.predict_people ? &people : &cm.people();
  context.robot = robot;
  context.local_goal = cmd.local_goal;
  context.forward_point = fpd;
  context.reach = reach;
  context.social_weight = patience_.socialWeight(cmd.social_relieved);
  context.steps = steps;
  context.dt = dt;
  critics_.prepare(context);
  rollouts_.prepare(cm, robot);
  double best_v = 0.0, best_w = 0.0, best_score = std::numeric_limits<double>::infinity();
  scoreSamples(window, cmd, &best_v, &best_w, &best_score);
  if (cmd.valid == 0) return recovery_.recover(robot, v, cmd.local_goal, cm, std::move(cmd), false);
  cmd.v = best_v;
  cmd.w = best_w;
  cmd.score = best_score;
  rollouts_.appendTrajectory(best_v, best_w, &cmd.trajectory);
  return cmd;
}

void DwaPlanner::scoreSamples(const DynamicWindow& window, Command& cmd, double* best_v, double* best_w,
                              double* best_score) {
  // w outer, v inner: on equal scores the first sample in this order wins
  for (int iw = 0; iw < window.nw; ++iw) {
    const RolloutGenerator::Turn turn = rollouts_.turn(window.w(iw));
    for (int iv = 0; iv < window.nv; ++iv) {
      ++cmd.sampled;
      if (!rollouts_.roll(turn, window.v(iv), &rollout_) || !critics_.admits(rollout_)) continue;
      ++cmd.valid;
      const double score = critics_.score(rollout_);
      if (score < *best_score) {
        *best_score = score;
        *best_v = rollout_.v;
        *best_w = rollout_.w;
      }
    }
  }
}

}  // namespace dln::navstack
