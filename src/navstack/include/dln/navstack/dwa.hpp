// Dynamic window approach local controller (in the manner of ROS dwa_local_planner) on the
// LayeredCostmap.
//
// Per call: (v, w) pairs are sampled on a v_samples x w_samples lattice over the velocities
// reachable within one control period under the acceleration limits, clamped to
// [min_v, max_v] x [-max_w, max_w]. Each pair is rolled out at constant velocity for
// sim_time in steps of sim_step (midpoint unicycle integration). A rollout is rejected when
// a pose's footprint (the padded rectangle, or the circumscribed circle) contains an
// obstacle cell, or leaves the window. The others are scored (lower is better):
//
//   path_weight     * P(end)                 path distance, m
// + goal_weight     * G(end + f * heading)   goal distance at a forward point, m
// + obstacle_weight * max_k inflation_k / 252
// + social_weight   * sum_k social_k / A * sim_step
// + speed_weight    * (max_v - v) / max_v
// + twirling_weight * |w| / max_w
//
// A rollout whose rotation would exceed max_rollout_rotation is cut there (so a spin cannot
// come round to face the goal again; its social sum is scaled up to the full horizon).
// P and G are wavefront (8-connected, obstacle-aware) distance fields over the window at
// grid_downsample times the costmap's cell size, like dwa_local_planner's MapGrid: P from
// the global path's cells between the closest path point and the local goal, G from the
// local goal = the path point `lookahead` metres (along the path) ahead of the closest point
// (the goal itself near the end). Cells within grid_block_radius of an obstacle block the
// wavefronts (they get values only from the outside, at 6x the step cost, so a robot already
// close to an obstacle still has a gradient), so G flows around obstacles the global plan
// does not know (boxes, people) and through no gap narrower than 2 grid_block_radius.
// G is a cost-to-go, not a plain distance: a step into a cell costs its length times
// (1 + goal_field_social_factor * social / A + goal_field_obstacle_factor * inflation / 252)
// (capped at 6x), with the social cost of the (nearly) standing people of the costmap's
// snapshot (speed <= goal_field_max_person_speed), so, like move_base's planner on the
// layered costmap, it leads around a standing person's or group's personal space instead of
// waiting in front of it forever. Walking people are left to the rollouts' social term (a
// snapshot of a walking person in G makes the robot swerve behind where they were).
// f = forward_point_distance, faded out over the last metre before the goal.
//
// Social term (max over people at each pose, analytic Gaussians of the costmap's
// SocialConfig): with predict_people = false (the baseline and the expert) the people of the
// costmap's last update (for the expert the caller passes the true people to that update) at
// their current positions (the social layer's static snapshot, as in Lu et al.).
// In the predicting mode (predict_people = true) each person is predicted with
// constant velocity and a pose at time t is scored against the people at t; a pose closer
// than circumscribed_radius + person_radius + person_margin to a predicted person rejects
// the rollout (if the person is already closer than that, closer than now minus 5 cm) at the
// steps within person_reject_time (e.g. 2 s; beyond that constant velocity is a poor guess
// of people turning on their loops, and a hard clearance there blocks crossings and makes the
// robot flee in circles; the social term still scores the whole horizon).
//
// Recovery, when no rollout is valid (one tick at a time): if |v| > brake_speed, command
// (0, 0) (the base brakes at its acceleration limit); else, with the local goal more than
// 2 rad off the heading (behind), back up if that is free; else rotate in place toward the
// local goal (w = +-recovery_w) if the footprint is collision-free over the next
// recovery_rotate_angle of rotation, else (recovery_backup_first, expert) back up if that is
// free, else the same rotation the other way; else back up at
// -backup_speed if backup_distance behind is free; else the same with the unpadded footprint;
// else stop (Mode::Stop).
// No progress: when the robot has stayed within stuck_distance and stuck_angle of one pose
// for stuck_timeout (counted in calls x control_period), it re-plans (below) and the same
// choice (rotate / back up / stop) is made and kept until the rotation
// (recovery_rotate_angle) or the back-up (backup_distance) is done, re-checked for
// collisions every call (like move_base's oscillation recovery). With progress_timeout > 0
// (expert), the same happens when the remaining distance (the active path's arc after the
// closest point plus the distance to it) has not shrunk by progress_distance for
// progress_timeout: circling or wedging keeps moving, so the pose watch alone misses it, and
// the re-plan from the robot also recovers a path the robot has strayed far from.
// Social patience (social_patience > 0, expert): a second watch of the same remaining distance,
// counted on every call and reset only by progress or a new goal; while it has seen no
// progress_distance of progress for social_patience, the social term's weight is
// social_weight * social_relief (Command::social_relieved).
// Within goal_stop_distance of the path's last point: (0, 0), goal_reached.
//
// Which recovery runs when the no-progress watch fires is recovery_sequence's next behaviour
// (recovery_sequence.hpp; "escape", the default, is the choice above, after a re-plan), and the
// command names it (recovery_behaviour, recovery_reason).
// Re-planning (replan = true; what move_base's global planner on the layered costmap does):
// when the local goal's wavefront cannot reach the robot within the window, or with a
// no-progress recovery, a Dijkstra path from the robot to the goal is planned on the static
// map plus the obstacle layer's marks (inflated by replan_robot_radius), at most once per
// replan_interval. It replaces the followed path until the caller passes a different
// global_path; if no path exists, the current one is kept (and the recovery runs).
//
// Structure: DwaPlanner::compute runs the goal check, the progress watches
// (progress_watch.hpp), a running recovery (recovery.hpp), the fields (wavefront.hpp), the
// dynamic window and rollouts (rollout.hpp) and the six cost terms above as critics
// (critics.hpp), summed in the order written.
// State: the closest-path-point hint, the active path, the progress watches and a running
// recovery (and reusable buffers): reset() per episode. The same inputs after the same
// history give the same command.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "dln/navstack/costmap.hpp"
#include "dln/navstack/critics.hpp"
#include "dln/navstack/dwa_config.hpp"
#include "dln/navstack/progress_watch.hpp"
#include "dln/navstack/recovery.hpp"
#include "dln/navstack/recovery_sequence.hpp"
#include "dln/navstack/rollout.hpp"
#include "dln/navstack/types.hpp"
#include "dln/navstack/wavefront.hpp"
#include "dln/planning/cost_grid.hpp"
#include "dln/planning/dijkstra.hpp"

namespace dln::navstack {

class DwaPlanner {
 public:
  explicit DwaPlanner(const DwaConfig& config = DwaConfig{});  // throws ConfigError
  const DwaConfig& config() const { return config_; }
  void reset();

  // robot: pose in the map frame; (v, w): measured velocities (odometry). global_path: the
  // full global plan (map frame), its last point the goal; empty -> (0, 0), Mode::NoPath.
  // `people` is used by the predicting mode (predict_people) only; otherwise the social term
  // sees costmap.people(), the snapshot of its last update.
  Command compute(const Pose2& robot, double v, double w, const std::vector<planning::Point>& global_path,
                  const LayeredCostmap& costmap, const std::vector<Person>& people);

  // The path being followed: global_path, or its last re-plan (until global_path changes).
  const std::vector<planning::Point>& activePath() const { return path_; }
  int replans() const { return replans_; }  // re-plans since construction / reset

 private:
  struct LocalGoal {
    size_t closest = 0;     // closest point of the active path
    size_t goal_index = 0;  // the lookahead point
  };
  void updatePath(const std::vector<planning::Point>& path);
  void setActivePath(const std::vector<planning::Point>& path);
  size_t closestIndex(const planning::Point& robot);
  LocalGoal localGoal(const Pose2& robot, Command& cmd);  // also sets cmd.closest_index, cmd.local_goal
  double remainingDistance(const Pose2& robot, size_t closest) const;  // active path's arc after closest + offset
  bool replanAllowed() const;
  bool replan(const Pose2& robot, const LayeredCostmap& costmap);
  // The no-progress recovery: the sequence's next behaviour that can start (recovery_sequence.hpp).
  Command startRecovery(const Pose2& robot, double v, double w, double goal_dist, LocalGoal local,
                        const LayeredCostmap& costmap, const std::vector<Person>& people, Command cmd);
  // One behaviour: true with *cmd set when it started, else false with *why.
  bool tryBehaviour(RecoveryBehaviour b, const Pose2& robot, double v, double w, double goal_dist, LocalGoal& local,
                    const LayeredCostmap& costmap, const std::vector<Person>& people, Command* cmd, std::string* why);
  // The dynamic window's rollouts, scored; a recovery when none is valid.
  Command drive(const Pose2& robot, double v, double w, double goal_dist, LocalGoal goal, const LayeredCostmap& costmap,
                const std::vector<Person>& people, Command cmd);
  // Rolls out and scores every sample of the window (cmd.sampled, cmd.valid); the best
  // (v, w, score), lowest score first found.
  void scoreSamples(const DynamicWindow& window, Command& cmd, double* best_v, double* best_w, double* best_score);

  DwaConfig config_;
  // path cache: the caller's path and the active one (the same, or a re-plan)
  std::vector<planning::Point> input_, path_;
  std::vector<double> arc_;
  size_t hint_ = SIZE_MAX;
  planning::Dijkstra dijkstra_;
  long calls_ = 0, last_replan_ = -1000000;
  int replans_ = 0;
  SocialPatience patience_;   // not reset by recoveries
  NoProgressWatch progress_;  // the no-progress recovery's
  Recovery recovery_;
  RecoverySequence sequence_;
  ProgressWatch sequence_watch_;  // progress restarts the sequence from its first behaviour
  WavefrontFields fields_;
  RolloutGenerator rollouts_;
  CriticSet critics_;
  Rollout rollout_;  // reused buffer
};

}  // namespace dln::navstack
