// Common types of the classical "Nav. Stack" baseline (layered costmap + DWA). ROS-free.
// All poses, people and points are in the map frame; units are SI (m, rad, s).
#pragma once

#include <stdexcept>
#include <vector>

#include "dln/robot_description.hpp"

namespace dln::navstack {

struct Pose2 {
  double x = 0.0;    // m
  double y = 0.0;    // m
  double yaw = 0.0;  // rad
};

// A tracked person: position and velocity in the map frame.
struct Person {
  double x = 0.0;   // m
  double y = 0.0;   // m
  double vx = 0.0;  // m/s
  double vy = 0.0;  // m/s
};

// A planar scan as sensor_msgs/LaserScan: beam i points at angle_min + i * angle_increment
// in the laser frame. Ranges follow REP 117: +inf = nothing within range_max, NaN = dropout,
// -inf = object closer than range_min (skipped like NaN).
struct LaserScan {
  double angle_min = 0.0;        // rad
  double angle_increment = 0.0;  // rad
  double range_min = 0.0;        // m: beams at or below this are ignored
  double range_max = 0.0;        // m: finite beams at or above this count as "no return"
  std::vector<float> ranges;     // m
};

// The robot's rectangular footprint, centred on base_link, x forward.
struct Footprint {
  double length = robot::kFootprintLength;  // m, along x (config/robot.yaml)
  double width = robot::kFootprintWidth;    // m, along y
  double padding = 0.04; // m added on every side for collision checks (covers the grid's discretisation)
};

class NavstackError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};
// A config struct holds an impossible value (negative size, inverted limits...).
class ConfigError : public NavstackError {
 public:
  using NavstackError::NavstackError;
};
// An input (map, scan) is malformed.
class InputError : public NavstackError {
 public:
  using NavstackError::NavstackError;
};

}  // namespace dln::navstack
