// DwaPlanner's configuration and command (see dwa.hpp for what the parameters do).
#pragma once

#include <string>

#include <cstddef>
#include <vector>

#include "dln/navstack/types.hpp"
#include "dln/planning/cost_grid.hpp"
#include "dln/robot_description.hpp"

namespace dln::navstack {

enum class FootprintModel { Rectangle, Circle };

struct DwaConfig {
  // kinematics (the simulated JackRabbot's limits)
  double max_v = robot::kMaxLinearSpeed;    // m/s (config/robot.yaml)
  double min_v = 0.0;            // m/s (>= -max_v; 0: no reversing except the back-up recovery)
  double max_w = robot::kMaxAngularSpeed;   // rad/s
  double acc_v = robot::kMaxLinearAccel;    // m/s^2
  double acc_w = robot::kMaxAngularAccel;   // rad/s^2
  double control_period = 0.1;   // s: the dynamic window spans acc * control_period around (v, w)
  int v_samples = 8;             // >= 1 (1: the window's centre)
  int w_samples = 21;            // >= 1
  // rollouts
  double sim_time = 2.0;         // s
  double sim_step = 0.1;         // s
  double max_rollout_rotation = 2.5;  // rad: a fast-turning rollout ends when it has turned this much
  Footprint footprint;           // rectangle footprint (centred on base_link)
  FootprintModel footprint_model = FootprintModel::Rectangle;
  double circumscribed_radius = robot::kCircumscribedRadius;  // m (Circle model, and the predicting mode's clearance to people)
  // scoring
  double path_weight = 0.6;      // 1/m
  double goal_weight = 1.0;      // 1/m
  double obstacle_weight = 0.4;
  double social_weight = 6.0;    // 1/s
  double speed_weight = 0.3;
  double twirling_weight = 0.2;  // x |w| / max_w (dwa_local_planner's twirling cost)
  double lookahead = 3.0;                // m along the path: the local goal
  double forward_point_distance = 0.325; // m
  double goal_stop_distance = 0.3;       // m: (0, 0) within this of the path's end (inside robot.yaml's goal_tolerance)
  int grid_downsample = 2;               // wavefront cells = this many costmap cells
  double grid_block_radius = 0.40;       // m: closer to an obstacle blocks the wavefronts (gaps < 0.8 m)
  double goal_field_social_factor = 4.0;   // G's step cost x (1 + this * social / A + ...)...
  double goal_field_obstacle_factor = 0.0; // ... + this * inflation / 252), capped at x 6
  double goal_field_max_person_speed = 0.3;  // m/s: only people this slow shape G
  double unreachable_penalty = 3.0;      // m added to the straight-line distance where a wavefront does not reach
  // predicting mode (off in the baseline and the expert: see expert())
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
  // the no-progress recovery: behaviours tried one a trigger (recovery_sequence.hpp), e.g.
  // "escape,clear,backup,spin,wait"; "escape" alone is the recovery of version 0.13
  std::string recovery_sequence = "escape";
  double recovery_wait = 3.0;            // s standing still in the `wait` behaviour
  // local replanning (move_base's global planner on the layered costmap)
  bool replan = true;                    // re-plan around lidar-seen obstacles when blocked or stuck
  bool replan_on_cut_off = true;         // also when the local goal is cut off (false: only when stuck)
  double replan_interval = 2.0;          // s (calls x control_period) at least between two re-plans
  double replan_robot_radius = robot::kCircumscribedRadius;  // m: inflation of the re-planning grid (circumscribed radius)
  // search window for the closest path point around the last one (along the path)
  double path_search_back = 2.0;         // m
  double path_search_ahead = 8.0;        // m

  void validate() const;  // throws ConfigError
  // The privileged expert (the caller passes it the true people): the baseline's 2 s horizon
  // and social weight, with social patience (8 s, x 0.2), a progress watch, backing up before
  // turning away. People seen as a snapshot, as by the baseline, not predicted: a robot
  // that stops for predicted people lets them walk into its personal space.
  static DwaConfig expert();
};

struct Command {
  enum class Mode { Normal, GoalReached, NoPath, Brake, Rotate, BackUp, Stop, Wait };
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
  // a no-progress recovery started this call: its behaviour ("escape", "backup", ...; "none"
  // when none could start) and the reasons of the behaviours that could not start before it
  const char* recovery_behaviour = nullptr;
  std::string recovery_reason;
  bool clear_marks = false;       // the caller should forget the costmap's lidar marks (clear)
};


}  // namespace dln::navstack
