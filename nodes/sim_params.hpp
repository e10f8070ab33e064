// ROS parameters of sim_node -> the core's config structs. Every parameter is private
// (~name); defaults are the structs' own.
#pragma once

#include <ros/ros.h>

#include <cstdlib>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "dln/params/param_table.hpp"
#include "dln/robot_description.hpp"
#include "dln/scenario/scenario.hpp"
#include "dln/sim/config.hpp"
#include "ros_params.hpp"

namespace dln::nodes {

struct SimNodeParams {
  std::string scenario_path;
  std::vector<std::string> map_dirs;
  bool lockstep = true;
  double lockstep_timeout = 1.0;       // wall s to wait for cmd_vel before a missed deadline
  bool wait_for_controller = true;     // lockstep: do not tick before a cmd_vel publisher exists
  double controller_settle_time = 0.3; // wall s after the controller appears
  int min_state_subscribers = 0;       // lockstep: also wait for this many subscribers of sim/state and scan
  double rate_factor = 1.0;            // free-running: sim seconds per wall second
  double tracking_radius = 10.0;       // m, people within it are published on tracked_persons
  // What happens when an episode ends (goal within goal_tolerance, tip-over, time limit):
  // "continue" keeps simulating, "exit" ends the node (status 0), "pause" stops ticking
  // until sim/load_scenario starts the next episode.
  std::string on_episode_end = "continue";
  bool start_paused = false;           // do not tick before the first sim/load_scenario
  double goal_tolerance = robot::kGoalTolerance;  // m, config/robot.yaml (docs/metrics.md)
  double clock_start = 1.0;            // s, ROS time of the first tick (0 means "unset" to ROS)
  std::string map_frame = "map", odom_frame = "odom", base_frame = "base_link", laser_frame = "laser";
  sim::SimConfig sim;
};

inline std::vector<std::string> splitPaths(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ':'))
    if (!item.empty()) out.push_back(item);
  return out;
}

// Every parameter of sim_node, declared once (config/sim.yaml sets the deployed values; the
// robot's geometry and limits default to config/robot.yaml).
inline params::ParamTable simParamTable(SimNodeParams& p, std::string& map_dirs) {
  params::ParamTable t;
  constexpr double inf = params::ParamTable::kInf;
  t.add("scenario", &p.scenario_path, "path to the scenario YAML (required)");
  t.add("map_dirs", &map_dirs, "colon-separated folders searched for the scenario's map (default $DLN_MAP_DIR)");
  t.add("lockstep", &p.lockstep, "tick only after the controller's cmd_vel");
  t.add("lockstep_timeout", &p.lockstep_timeout, "wall s to wait for cmd_vel before a missed deadline", 1e-6, inf);
  t.add("wait_for_controller", &p.wait_for_controller, "lockstep: no tick before a cmd_vel publisher exists");
  t.add("controller_settle_time", &p.controller_settle_time, "wall s after the controller appears", 0.0, inf);
  t.add("min_state_subscribers", &p.min_state_subscribers, "lockstep: also wait for this many subscribers", 0);
  t.add("rate_factor", &p.rate_factor, "free-running: sim seconds per wall second", 1e-6, inf);
  t.add("tracking_radius", &p.tracking_radius, "m, people within it are published on tracked_persons", 0.0, inf);
  t.add("clock_start", &p.clock_start, "s, ROS time of the first tick (0 means unset to ROS)", 0.0, inf);
  t.add("on_episode_end", &p.on_episode_end, "what an episode's end does", {"continue", "exit", "pause"});
  t.add("start_paused", &p.start_paused, "no tick before the first sim/load_scenario");
  t.add("goal_tolerance", &p.goal_tolerance, "m, an episode is reached within this of the goal", 0.0, inf);
  t.add("map_frame", &p.map_frame, "frame of the map and sim/state");
  t.add("odom_frame", &p.odom_frame, "odometry frame");
  t.add("base_frame", &p.base_frame, "the robot's base frame");
  t.add("laser_frame", &p.laser_frame, "the lidar's frame");
  auto& s = p.sim;
  t.add("control_period", &s.control_period, "s, one tick", 1e-6, inf);
  t.add("physics_dt", &s.physics_dt, "s, ODE step (<= control_period)", 1e-6, inf);
  t.add("lidar/beams", &s.lidar.beams, "beams per scan", 1);
  t.add("lidar/fov", &s.lidar.fov, "rad, field of view", 1e-6, inf);
  t.add("lidar/range_min", &s.lidar.range_min, "m", 0.0, inf);
  t.add("lidar/range_max", &s.lidar.range_max, "m", 0.0, inf);
  t.add("lidar/noise_stddev", &s.lidar.noise_stddev, "m, Gaussian noise per valid range", 0.0, inf);
  t.add("lidar/dropout_probability", &s.lidar.dropout_probability, "probability of a NaN beam", 0.0, 1.0);
  t.add("odom/linear_noise_stddev", &s.odometry.linear_noise_stddev, "m/s", 0.0, inf);
  t.add("odom/angular_noise_stddev", &s.odometry.angular_noise_stddev, "rad/s", 0.0, inf);
  t.add("robot/max_linear_speed", &s.robot.max_linear_speed, "m/s, |v| clamp", 0.0, inf);
  t.add("robot/max_angular_speed", &s.robot.max_angular_speed, "rad/s, |w| clamp", 0.0, inf);
  t.add("robot/max_linear_accel", &s.robot.max_linear_accel, "m/s^2", 0.0, inf);
  t.add("robot/max_angular_accel", &s.robot.max_angular_accel, "rad/s^2", 0.0, inf);
  return t;
}

inline SimNodeParams readSimNodeParams(ros::NodeHandle& pnh) {
  SimNodeParams p;
  const char* env_dirs = std::getenv("DLN_MAP_DIR");
  std::string map_dirs = env_dirs ? env_dirs : "";
  params::ParamTable table = simParamTable(p, map_dirs);
  loadNodeParams(pnh, table, "sim.yaml");
  if (p.scenario_path.empty()) throw std::runtime_error("parameter ~scenario (path to a scenario YAML) is required");
  p.map_dirs = splitPaths(map_dirs);
  auto& s = p.sim;
  auto require = [](bool ok, const char* what) {
    if (!ok) throw std::runtime_error(std::string("bad parameter: ") + what);
  };
  require(s.control_period > 0.0 && s.physics_dt > 0.0 && s.physics_dt <= s.control_period,
          "~physics_dt and ~control_period must be > 0 with physics_dt <= control_period");
  require(s.lidar.beams >= 1 && s.lidar.fov > 0.0 && s.lidar.range_max > s.lidar.range_min,
          "~lidar/beams >= 1, ~lidar/fov > 0, ~lidar/range_max > ~lidar/range_min");
  require(s.lidar.dropout_probability >= 0.0 && s.lidar.dropout_probability <= 1.0,
          "~lidar/dropout_probability in [0, 1]");
  return p;
}

struct LoadedScenario {
  scenario::Scenario scenario;
  scenario::OccupancyMap map;
};

// Reads and validates a scenario and its map; throws ScenarioError naming file and field.
inline LoadedScenario loadScenarioAndMap(const std::string& path, const std::vector<std::string>& map_dirs,
                                         double robot_radius) {
  LoadedScenario out;
  out.scenario = scenario::loadScenario(path);
  out.map = scenario::loadMap(scenario::resolveMapPath(out.scenario, map_dirs));
  scenario::validateAgainstMap(out.scenario, out.map, robot_radius);
  return out;
}

}  // namespace dln::nodes
