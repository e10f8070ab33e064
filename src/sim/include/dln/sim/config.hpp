// Configuration of the simulator: units in comments, defaults in the initialisers.
#pragma once

#include <cstdint>

#include "dln/robot_description.hpp"
#include "dln/social_force/social_force.hpp"

namespace dln::sim {

// A JackRabbot-2-like differential-drive base, modelled as one rigid box standing on
// four frictionless contact points (casters); the wheels' traction is applied as a
// force at floor level, limited to traction_coefficient * weight, so that contacts can
// stop, push and tip the robot like a real base.
struct RobotConfig {
  // Geometry and limits: config/robot.yaml (dln/robot_description.hpp).
  double length = robot::kFootprintLength;  // m, footprint along x (base_link x forward)
  double width = robot::kFootprintWidth;    // m, footprint along y
  double height = robot::kHeight;           // m, body box height
  double mass = 65.0;                 // kg
  double com_height = 0.55;           // m, centre of mass above the floor
  double max_linear_speed = robot::kMaxLinearSpeed;    // m/s, |v| clamp
  double max_angular_speed = robot::kMaxAngularSpeed;  // rad/s, |w| clamp
  double max_linear_accel = robot::kMaxLinearAccel;    // m/s^2, ramp of the velocity reference
  double max_angular_accel = robot::kMaxAngularAccel;  // rad/s^2
  double traction_coefficient = 0.8;  // max wheel grip force / weight (rubber wheels on a hard floor)
  double max_drive_force = 200.0;     // N, motors' force limit along the heading (~3 m/s^2 at 65 kg)
  double tip_threshold = 0.5236;      // rad (30 deg): |roll| or |pitch| beyond this is a tip-over
  double laser_x = robot::kLaserX;    // m, lidar position in base_link (forward-facing, front of the base)
  double laser_z = robot::kLaserZ;    // m, lidar scan plane height above the floor
  double contact_friction = 0.4;      // Coulomb mu of the body against walls and obstacles
  double person_friction = 0.0;       // mu against people (clothes slide over the shell)
  // Circumscribed radius of the footprint, m.
  double circumscribedRadius() const;
};

// 2D lidar (SICK LMS class). Beam i points at angle_min + i * increment in the laser
// frame, angle_min = -fov/2, increment = fov/(beams-1). Ranges follow REP 117: +inf
// when nothing is within range_max, NaN for a dropout.
struct LidarConfig {
  int beams = 1080;
  double fov = 4.71238898038469;      // rad (270 deg)
  double range_min = 0.05;            // m
  double range_max = 25.0;            // m
  double noise_stddev = 0.0;          // m, Gaussian noise on each valid range
  double dropout_probability = 0.0;   // probability that a beam returns NaN
  double angleIncrement() const { return beams > 1 ? fov / (beams - 1) : 0.0; }
};

// Wheel odometry: integrates the base's measured velocity; noise is multiplicative-free,
// additive Gaussian on v and w before integration, so odom drifts from the true pose.
struct OdometryConfig {
  double linear_noise_stddev = 0.0;   // m/s
  double angular_noise_stddev = 0.0;  // rad/s
};

struct PeopleConfig {
  social_force::Params model;
  // Collision shape of a person: a torso cylinder of model.person_radius from torso_bottom
  // to height, on a leg cylinder of leg_radius below it. People are kinematic: whatever
  // they walk into gets pushed, and a push on the robot's upper body can tip it over.
  // The lidar sees a person as a circle of model.person_radius.
  double height = 1.75;               // m
  double torso_bottom = 0.5;          // m
  double leg_radius = 0.12;           // m
  double update_period = 0.05;        // s, social force integration step (people move smoothly in between)
};

struct SimConfig {
  double physics_dt = 0.01;           // s, ODE step
  double control_period = 0.1;        // s, one tick: sensors published, one cmd_vel applied
  double gravity = 9.81;              // m/s^2
  RobotConfig robot;
  LidarConfig lidar;
  OdometryConfig odometry;
  PeopleConfig people;
};

}  // namespace dln::sim
