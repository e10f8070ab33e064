// ROS parameters of sim_node -> the core's config structs. Every parameter is private
// (~name); defaults are the structs' own.
#pragma once

#include <ros/ros.h>

#include <cstdlib>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "dln/scenario/scenario.hpp"
#include "dln/sim/config.hpp"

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
  double goal_tolerance = 0.5;         // m, DESIGN §6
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

inline SimNodeParams readSimNodeParams(ros::NodeHandle& pnh) {
  SimNodeParams p;
  if (!pnh.getParam("scenario", p.scenario_path) || p.scenario_path.empty())
    throw std::runtime_error("parameter ~scenario (path to a scenario YAML) is required");
  std::string map_dirs;
  const char* env_dirs = std::getenv("DLN_MAP_DIR");
  pnh.param<std::string>("map_dirs", map_dirs, env_dirs ? env_dirs : "");
  p.map_dirs = splitPaths(map_dirs);
  pnh.param("lockstep", p.lockstep, p.lockstep);
  pnh.param("lockstep_timeout", p.lockstep_timeout, p.lockstep_timeout);
  pnh.param("wait_for_controller", p.wait_for_controller, p.wait_for_controller);
  pnh.param("controller_settle_time", p.controller_settle_time, p.controller_settle_time);
  pnh.param("min_state_subscribers", p.min_state_subscribers, p.min_state_subscribers);
  pnh.param("rate_factor", p.rate_factor, p.rate_factor);
  pnh.param("tracking_radius", p.tracking_radius, p.tracking_radius);
  pnh.param("clock_start", p.clock_start, p.clock_start);
  pnh.param("on_episode_end", p.on_episode_end, p.on_episode_end);
  pnh.param("start_paused", p.start_paused, p.start_paused);
  pnh.param("goal_tolerance", p.goal_tolerance, p.goal_tolerance);
  pnh.param("map_frame", p.map_frame, p.map_frame);
  pnh.param("odom_frame", p.odom_frame, p.odom_frame);
  pnh.param("base_frame", p.base_frame, p.base_frame);
  pnh.param("laser_frame", p.laser_frame, p.laser_frame);
  auto& s = p.sim;
  pnh.param("control_period", s.control_period, s.control_period);
  pnh.param("physics_dt", s.physics_dt, s.physics_dt);
  pnh.param("lidar/beams", s.lidar.beams, s.lidar.beams);
  pnh.param("lidar/fov", s.lidar.fov, s.lidar.fov);
  pnh.param("lidar/range_min", s.lidar.range_min, s.lidar.range_min);
  pnh.param("lidar/range_max", s.lidar.range_max, s.lidar.range_max);
  pnh.param("lidar/noise_stddev", s.lidar.noise_stddev, s.lidar.noise_stddev);
  pnh.param("lidar/dropout_probability", s.lidar.dropout_probability, s.lidar.dropout_probability);
  pnh.param("odom/linear_noise_stddev", s.odometry.linear_noise_stddev, s.odometry.linear_noise_stddev);
  pnh.param("odom/angular_noise_stddev", s.odometry.angular_noise_stddev, s.odometry.angular_noise_stddev);
  pnh.param("robot/max_linear_speed", s.robot.max_linear_speed, s.robot.max_linear_speed);
  pnh.param("robot/max_angular_speed", s.robot.max_angular_speed, s.robot.max_angular_speed);
  pnh.param("robot/max_linear_accel", s.robot.max_linear_accel, s.robot.max_linear_accel);
  pnh.param("robot/max_angular_accel", s.robot.max_angular_accel, s.robot.max_angular_accel);
  auto require = [](bool ok, const char* what) {
    if (!ok) throw std::runtime_error(std::string("bad parameter: ") + what);
  };
  require(p.lockstep_timeout > 0.0, "~lockstep_timeout must be > 0");
  require(p.on_episode_end == "continue" || p.on_episode_end == "exit" || p.on_episode_end == "pause",
          "~on_episode_end must be continue, exit or pause");
  require(p.rate_factor > 0.0, "~rate_factor must be > 0");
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
