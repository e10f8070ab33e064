// Social force model of pedestrian motion (Helbing & Molnar 1995), ROS-free.
// The caller owns time (dt per step) and randomness (an RNG passed in).
#pragma once

#include <cstdint>
#include <functional>
#include <random>
#include <stdexcept>
#include <vector>

namespace dln::social_force {

struct Vec2 {
  double x = 0.0;
  double y = 0.0;
};

// All parameters of the model. Units in the names' comments; defaults from the literature
// cited in each line (HM95 = Helbing & Molnar 1995, Phys. Rev. E 51:4282;
// H00 = Helbing, Farkas & Vicsek 2000, Nature 407:487; M09 = Moussaid et al. 2009).
struct Params {
  double relaxation_time = 0.5;         // s, tau: time to reach the desired velocity (HM95)
  double desired_speed_mean = 1.34;     // m/s, mean of the per-person desired speed (HM95)
  double desired_speed_stddev = 0.26;   // m/s (HM95)
  double desired_speed_min = 0.6;       // m/s, clamp of the drawn speed
  double desired_speed_max = 1.8;       // m/s
  double max_speed_factor = 1.3;        // v_max = factor * desired speed (HM95)
  double person_radius = 0.25;          // m, body radius (shoulders) (H00: 0.25-0.35)
  double person_repulsion_strength = 2.1;  // m^2/s^2, V0 of the person-person potential (HM95)
  double person_repulsion_range = 0.3;     // m, sigma of the person-person potential (HM95)
  double step_time = 2.0;               // s, Delta t: how far ahead the other's step is anticipated (HM95)
  double fov_half_angle = 1.745;        // rad, phi = 100 deg: half of the field of view (HM95)
  double out_of_view_weight = 0.5;      // c: weight of forces from behind (HM95)
  double wall_repulsion_strength = 10.0;   // m^2/s^2, U0 of the wall potential (HM95)
  double wall_repulsion_range = 0.2;       // m, R of the wall potential (HM95)
  double obstacle_query_radius = 2.0;   // m, obstacles farther than this are ignored
  double robot_repulsion_strength = 4.0;   // m^2/s^2, people keep more distance from the robot than from each other
  double robot_repulsion_range = 0.6;      // m
  double robot_radius = 0.45;           // m, circumscribed radius of the robot
  double body_contact_stiffness = 1.2e5;  // kg/s^2 per kg... (H00 k = 1.2e5 kg/s^2, divided by an 80 kg mass)
  double person_mass = 80.0;            // kg (H00)
  double waypoint_tolerance = 0.5;      // m, a waypoint counts as reached within this distance
};

struct PersonConfig {
  Vec2 start;
  std::vector<Vec2> waypoints;   // visited in order
  double desired_speed = 0.0;    // m/s; <= 0 draws from N(mean, stddev) clamped to [min, max]
  bool is_static = false;        // stands still at start (and faces facing_point if given)
  bool loop = false;             // after the last waypoint, start over at the first
};

struct Person {
  int id = 0;
  Vec2 position;                 // m
  Vec2 velocity;                 // m/s
  double desired_speed = 0.0;    // m/s
  bool is_static = false;
  bool loop = false;
  std::vector<Vec2> waypoints;
  size_t next_waypoint = 0;      // index into waypoints
  bool finished = false;         // walked its last waypoint (non-looping); then stands still
};

// The robot as an agent people react to (they do not know its intent: its velocity only
// shifts the anticipated position, like another pedestrian's).
struct RobotAgent {
  bool present = false;
  Vec2 position;
  Vec2 velocity;
};

// Source of obstacle geometry: for position p, report the closest point of every wall or
// obstacle within `radius` (one point per distinct obstacle is enough).
using ObstacleQuery = std::function<void(const Vec2& p, double radius, std::vector<Vec2>& closest_points)>;

class ConfigError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

class SocialForceModel {
 public:
  explicit SocialForceModel(Params params = {});

  // Adds a person, drawing its desired speed from `rng` when the config leaves it at 0.
  // Returns its id (0, 1, 2, ... in order of addition). Throws ConfigError on bad input
  // (walking person without waypoints, non-finite numbers).
  int addPerson(const PersonConfig& config, std::mt19937_64& rng);

  // Advances every walking person by dt seconds (semi-implicit Euler on the social force).
  void step(double dt, const RobotAgent& robot, const ObstacleQuery& obstacles);

  // The total social force (acceleration, m/s^2) on person `index` in the current state;
  // exposed for tests and visualisation.
  Vec2 force(size_t index, const RobotAgent& robot, const ObstacleQuery& obstacles) const;

  const std::vector<Person>& people() const { return people_; }
  const Params& params() const { return params_; }

 private:
  Params params_;
  std::vector<Person> people_;
};

}  // namespace dln::social_force
