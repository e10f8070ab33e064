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
// SocialConfig): with predict_people = false (the baseline, and the expert since session 10)
// the people of the costmap's last update (the expert: the caller's people) at their current
// positions (the social layer's static snapshot, as in Lu et al.).
// In the predicting mode (predict_people = true) each person is predicted with
// constant velocity and a pose at time t is scored against the people at t; a pose closer
// than circumscribed_radius + person_radius + person_margin to a predicted person rejects
// the rollout (if the person is already closer than that, closer than now minus 5 cm) at the
// steps within person_reject_time (expert: 2 s; beyond that constant velocity is a poor guess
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
// Within goal_tolerance of the path's last point: (0, 0), goal_reached.
//
// Re-planning (replan = true; what move_base's global planner on the layered costmap does):
// when the local goal's wavefront cannot reach the robot within the window, or with a
// no-progress recovery, a Dijkstra path from the robot to the goal is planned on the static
// map plus the obstacle layer's marks (inflated by replan_robot_radius), at most once per
// replan_interval. It replaces the followed path until the caller passes a different
// global_path; if no path exists, the current one is kept (and the recovery runs).
//
// State: the closest-path-point hint, the active path, the progress watch and a running
// recovery (and reusable buffers): reset() per episode. The same inputs after the same history give the
// same command.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "dln/navstack/costmap.hpp"
#include "dln/navstack/types.hpp"
#include "dln/planning/cost_grid.hpp"
#include "dln/planning/dijkstra.hpp"

namespace dln::navstack {

enum class FootprintModel { Rectangle, Circle };

struct DwaConfig {
  // kinematics (the simulated JackRabbot's limits)
  double max_v = 0.6;            // m/s
  double min_v = 0.0;            // m/s (>= -max_v; 0: no reversing except the back-up recovery)
  double max_w = 1.2;            // rad/s
  double acc_v = 1.0;            // m/s^2
  double acc_w = 2.5;            // rad/s^2
  double control_period = 0.1;   // s: the dynamic window spans acc * control_period around (v, w)
  int v_samples = 8;             // >= 1 (1: the window's centre)
  int w_samples = 21;            // >= 1
  // rollouts
  double sim_time = 2.0;         // s
  double sim_step = 0.1;         // s
  double max_rollout_rotation = 2.5;  // rad: a fast-turning rollout ends when it has turned this much
  Footprint footprint;           // rectangle footprint (centred on base_link)
  FootprintModel footprint_model = FootprintModel::Rectangle;
  double circumscribed_radius = 0.45;  // m (Circle model, and the expert's clearance to people)
  // scoring
  double path_weight = 0.6;      // 1/m
  double goal_weight = 1.0;      // 1/m
  double obstacle_weight = 0.4;
  double social_weight = 6.0;    // 1/s
  double speed_weight = 0.3;
  double twirling_weight = 0.2;  // x |w| / max_w (dwa_local_planner's twirling cost)
  double lookahead = 3.0;                // m along the path: the local goal
  double forward_point_distance = 0.325; // m
  double goal_tolerance = 0.3;           // m: (0, 0) within this of the path's end (sim success: 0.5 m)
  int grid_downsample = 2;               // wavefront cells = this many costmap cells
  double grid_block_radius = 0.40;       // m: closer to an obstacle blocks the wavefronts (gaps < 0.8 m)
  double goal_field_social_factor = 4.0;   // G's step cost x (1 + this * social / A + ...)...
  double goal_field_obstacle_factor = 0.0; // ... + this * inflation / 252), capped at x 6
  double goal_field_max_person_speed = 0.3;  // m/s: only people this slow shape G
  double unreachable_penalty = 3.0;      // m added to the straight-line distance where a wavefront does not reach
  // predicting mode (not the shipped expert's: see expert())
  bool predict_people = false;
  double person_radius = 0.25;   // m
  double person_margin = 0.10;   // m
  double person_reject_time = 0.0;  // s: the clearance rejects only this far ahead (0: the whole rollout)
  // recovery
  double brake_speed = 0.05;             // m/s
  double recovery_w = 0.6;               // rad/s
  double recovery_rotate_angle = 0.6;    // rad checked ahead of the rotation
  double backup_speed = 0.1;             // m/s
  double backup_distance = 0.3;          // m checked behind
  bool recovery_backup_first = false;    // back up before rotating away from the local goal
  double stuck_timeout = 5.0;            // s without progress -> recovery (0: never)
  double stuck_distance = 0.10;          // m: moving farther than this is progress...
  double stuck_angle = 0.35;             // rad: ...and so is turning more than this
  double progress_timeout = 0.0;         // s without getting progress_distance closer to the goal -> re-plan + recovery (0: never)
  double progress_distance = 0.5;        // m along the active path (remaining arc + offset from it)
  // social patience: after social_patience s without progress_distance of progress (recoveries
  // included), the roll-outs' social weight is multiplied by social_relief until progress
  // resumes: polite first, but a person or group that stays in the way does not stop the robot
  // until its episode runs out (0: never)
  double social_patience = 0.0;          // s
  double social_relief = 0.5;            // in [0, 1]
  // local replanning (move_base's global planner on the layered costmap)
  bool replan = true;                    // re-plan around lidar-seen obstacles when blocked or stuck
  double replan_interval = 2.0;          // s (calls x control_period) at least between two re-plans
  double replan_robot_radius = 0.45;     // m: inflation of the re-planning grid (circumscribed radius)
  // search window for the closest path point around the last one (along the path)
  double path_search_back = 2.0;         // m
  double path_search_ahead = 8.0;        // m

  void validate() const;  // throws ConfigError
  // The privileged expert (the caller passes it the true people): 3 s horizon, social weight
  // 9 (1.5x the baseline's) with social patience (8 s, x 0.2), a progress watch, backing up
  // before turning away. People seen as a snapshot, as by the baseline: the predicting mode
  // (predict_people) made more personal-space events in the sim (see the README).
  static DwaConfig expert();
};

struct Command {
  enum class Mode { Normal, GoalReached, NoPath, Brake, Rotate, BackUp, Stop };
  double v = 0.0;  // m/s
  double w = 0.0;  // rad/s
  std::vector<Pose2> trajectory;  // the chosen rollout, the robot's pose first (map frame)
  bool goal_reached = false;
  bool recovery = false;          // Brake, Rotate, BackUp or Stop
  Mode mode = Mode::Normal;
  int sampled = 0;                // rollouts evaluated
  int valid = 0;                  // rollouts that passed the collision checks
  double score = 0.0;             // of the chosen rollout (Normal)
  size_t closest_index = 0;       // closest point of the active path
  planning::Point local_goal;     // the lookahead point
  bool replanned = false;         // this call replaced the active path (see DwaPlanner::activePath)
  bool social_relieved = false;   // the social patience ran out: social weight x social_relief
};

class DwaPlanner {
 public:
  explicit DwaPlanner(const DwaConfig& config = DwaConfig{});  // throws ConfigError
  const DwaConfig& config() const { return config_; }
  void reset();

  // robot: pose in the map frame; (v, w): measured velocities (odometry). global_path: the
  // full global plan (map frame), its last point the goal; empty -> (0, 0), Mode::NoPath.
  // `people` is used in expert mode only (the baseline sees costmap.people(), the snapshot of
  // its last update).
  Command compute(const Pose2& robot, double v, double w, const std::vector<planning::Point>& global_path,
                  const LayeredCostmap& costmap, const std::vector<Person>& people);

  // The path being followed: global_path, or its last re-plan (until global_path changes).
  const std::vector<planning::Point>& activePath() const { return path_; }
  int replans() const { return replans_; }  // re-plans since construction / reset

 private:
  struct Active {
    Person person;
    double threshold2 = 0.0;  // rejection distance^2 (expert)
  };
  void updatePath(const std::vector<planning::Point>& path);
  void setActivePath(const std::vector<planning::Point>& path);
  bool replanAllowed() const;
  bool replan(const Pose2& robot, const LayeredCostmap& costmap);
  size_t closestIndex(const planning::Point& robot);
  void buildFields(const LayeredCostmap& costmap, const Pose2& robot, double reach, size_t closest,
                   size_t goal_index);
  void wavefront(std::vector<uint32_t>& field, bool weighted);
  double fieldValue(const std::vector<uint32_t>& field, double x, double y, const planning::Point& fallback,
                    bool* reached) const;
  int rolloutSteps(double w, int steps, double dt) const;
  bool poseCollides(const LayeredCostmap& costmap, double x, double y, double c, double s) const;
  // Rotate / back up / stop (see above); `persist` keeps a rotation or back-up running.
  Command recover(const Pose2& robot, double v, const planning::Point& local_goal, const LayeredCostmap& costmap,
                  Command cmd, bool persist);
  bool rotationFree(const LayeredCostmap& costmap, const Pose2& robot, double dir, double angle,
                    std::vector<Pose2>* poses) const;
  bool backupFree(const LayeredCostmap& costmap, const Pose2& robot, double distance, std::vector<Pose2>* poses) const;

  DwaConfig config_;
  // path cache: the caller's path and the active one (the same, or a re-plan)
  std::vector<planning::Point> input_, path_;
  planning::Dijkstra dijkstra_;
  long calls_ = 0, last_replan_ = -1000000;
  int replans_ = 0;
  std::vector<double> arc_;
  size_t hint_ = SIZE_MAX;
  // progress watch and running recovery
  Pose2 anchor_;
  bool anchor_set_ = false;
  int anchor_ticks_ = 0;
  // calls since the remaining distance last shrank by `distance` (ticks -1: unset)
  struct ProgressWatch {
    double best = 0.0;  // remaining distance when progress was last counted
    int ticks = -1;
    int update(double remaining, double distance) {
      if (ticks < 0 || remaining < best - distance) {
        best = remaining;
        ticks = 0;
      } else {
        ++ticks;
      }
      return ticks;
    }
  };
  double remainingDistance(const Pose2& robot, size_t closest) const;  // active path's arc after closest + offset
  ProgressWatch progress_;  // the no-progress recovery's
  ProgressWatch patience_;  // the social patience's (not reset by recoveries)
  bool bare_ = false;  // poseCollides without the footprint's padding (recovery's last resort)
  Command::Mode running_ = Command::Mode::Normal;  // Rotate or BackUp while one runs
  double running_dir_ = 0.0;
  int running_left_ = 0;                             // calls left
  // wavefront grids
  int gw_ = 0, gh_ = 0;
  double gox_ = 0.0, goy_ = 0.0, gres_ = 0.1;
  std::vector<uint8_t> blocked_, target_;
  int targets_ = 0, last_targets_reached_ = 0, goal_targets_reached_ = 0;
  std::vector<uint32_t> path_field_, goal_field_;
  bool goal_field_ok_ = false, path_field_ok_ = false;
  planning::Point goal_seed_;
  std::vector<float> extra_;                 // goal field: extra weight factor per cell
  std::vector<uint8_t> w_ortho_, w_diag_;    // goal field: step weights into each cell
  bool goal_weighted_ = false;               // some cell has extra weight
  static constexpr int kBuckets = 64;
  std::vector<int32_t> buckets_[kBuckets];
  // rollouts
  std::vector<Active> active_;
  std::vector<ProxemicModel::Prepared> step_prepared_;  // active person a at step k: [a * steps + k - 1]
};

}  // namespace dln::navstack
