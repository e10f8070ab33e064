// The simulated world: ODE rigid-body robot, static walls and obstacles, kinematic
// people moved by the social force model, lidar and odometry. ROS-free; the caller owns
// time (step() advances one control period) and the seed comes from the scenario.
#pragma once

#include <cstdint>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "dln/scenario/scenario.hpp"
#include "dln/sim/config.hpp"
#include "dln/sim/geometry.hpp"

namespace dln::sim {

class SimError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Pose2 {
  double x = 0.0, y = 0.0, yaw = 0.0;
};

struct RobotState {
  double x = 0.0, y = 0.0, z = 0.0;          // m, base_link origin (on the floor) in map
  double roll = 0.0, pitch = 0.0, yaw = 0.0; // rad
  double qx = 0.0, qy = 0.0, qz = 0.0, qw = 1.0;  // orientation quaternion
  double v = 0.0;                             // m/s, forward velocity in base_link
  double v_lateral = 0.0;                     // m/s
  double w = 0.0;                             // rad/s, yaw rate
  bool tipped = false;                        // tipped over at some point in this episode
  bool in_contact = false;                    // touched a wall/obstacle/person during the last tick
  uint32_t contact_events = 0;                // rising edges of in_contact
};

struct PersonState {
  int id = 0;
  double x = 0.0, y = 0.0;    // m, map
  double vx = 0.0, vy = 0.0;  // m/s, map
  double yaw = 0.0;           // rad, heading (direction of motion; static people face their group)
  bool is_static = false;
};

struct Odometry {
  Pose2 pose;                 // base_link in odom
  double v = 0.0, w = 0.0;    // measured, base_link
};

struct Scan {
  double angle_min = 0.0, angle_increment = 0.0, range_min = 0.0, range_max = 0.0;
  std::vector<float> ranges;  // REP 117: +inf no return, NaN dropout
};

class World {
 public:
  World(const SimConfig& config, const scenario::OccupancyMap& map, const scenario::Scenario& scenario);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  // Sets the velocity command for the next ticks, clamped to the robot's limits.
  // Returns false (and keeps the previous command) when v or w is not finite.
  bool setCommand(double v, double w);
  // Advances one control period.
  void step();

  double time() const { return time_; }           // s since the episode started
  uint64_t tick() const { return tick_; }
  RobotState robotState() const;
  Odometry odometry() const { return odom_; }
  // map -> odom (the localisation correction): true pose composed with inverse odometry.
  Pose2 mapToOdom() const;
  // The people in the world now (recorded people only between their first and last sample).
  std::vector<PersonState> people() const;
  // Lidar scan at the current state (draws noise from the world's RNG when enabled).
  Scan scan();
  // Hash of the full dynamic state (robot pose/velocity, people, time), for determinism tests.
  uint64_t stateHash() const;

  const SimConfig& config() const { return config_; }
  struct Ode;  // ODE handles, opaque outside world.cpp
  const scenario::Scenario& scenario() const { return scenario_; }
  const StaticGrid& grid() const { return grid_; }
  double commandedV() const { return cmd_v_; }
  double commandedW() const { return cmd_w_; }

 private:
  void buildPeople(std::mt19937_64& rng);
  void physicsSubstep(double dt, bool update_people);
  void applyDrive(double dt, bool on_floor);
  void updateOdometry(double dt);

  SimConfig config_;
  scenario::Scenario scenario_;
  StaticGrid grid_;
  std::vector<OrientedBox> boxes_;
  std::vector<Circle> cylinders_;
  std::unique_ptr<Ode> ode_;
  std::unique_ptr<class PeopleSim> people_;
  std::mt19937_64 lidar_rng_;
  std::mt19937_64 odom_rng_;
  double cmd_v_ = 0.0, cmd_w_ = 0.0;   // clamped command
  double ref_v_ = 0.0, ref_w_ = 0.0;   // acceleration-limited reference
  double time_ = 0.0;
  uint64_t tick_ = 0;
  uint64_t substep_ = 0;
  uint64_t people_updates_ = 0;        // social force steps so far; people's time = this * update_period
  Odometry odom_;
  bool tipped_ = false;
  bool contact_this_tick_ = false;
  bool contact_last_tick_ = false;
  uint32_t contact_events_ = 0;
};

}  // namespace dln::sim
