// Social force model of pedestrian motion (Helbing & Molnar 1995), ROS-free.
// The caller owns time (dt per step) and randomness (an RNG passed in).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <random>
#include <stdexcept>
#include <vector>

#include "dln/robot_description.hpp"

namespace dln::social_force {

struct Vec2 {
  double x = 0.0;
  double y = 0.0;
};

// All parameters of the model, with units and the literature each default comes from
// (HM95 = Helbing & Molnar 1995, Phys. Rev. E 51:4282; H00 = Helbing, Farkas & Vicsek 2000,
// Nature 407:487). "Acceleration" below means force per unit mass (m/s^2): the model is
// written per unit mass, as in HM95, except the H00 body force, which is divided by person_mass.
struct Params {
  // --- driving term: (v0 * e - v) / tau
  double relaxation_time = 0.5;         // s, tau: time to reach the desired velocity (HM95)
  double desired_speed_mean = 1.34;     // m/s, mean of the per-person desired speed v0 (HM95)
  double desired_speed_stddev = 0.26;   // m/s (HM95)
  double desired_speed_min = 0.6;       // m/s, the drawn speed is clamped to [min, max]
  double desired_speed_max = 1.8;       // m/s
  double max_speed_factor = 1.3;        // speed cap v_max = factor * v0 (HM95)
  // --- person-person: HM95 elliptical potential V0 exp(-b/sigma), b from centre to centre
  double person_radius = 0.25;          // m, body radius (shoulders) (H00: 0.25-0.35)
  double person_repulsion_strength = 2.1;  // m^2/s^2, V0 (HM95)
  double person_repulsion_range = 0.3;     // m, sigma (HM95)
  double step_time = 2.0;               // s, Delta t: the other's step s = v * Delta t is anticipated (HM95)
  // true: s = (v_b - v_a) * Delta t, the relative velocity ("elliptical specification II",
  // Johansson, Helbing & Shukla 2007, Adv. Complex Syst. 10:271), so a walker also anticipates
  // its own motion and swerves early round people standing in its way (plain HM95 lets it
  // walk into them). false: s = v_b * Delta t, literal HM95.
  bool relative_velocity_anticipation = true;
  double fov_half_angle = 1.745;        // rad, phi = 100 deg: half of the field of view (HM95)
  double out_of_view_weight = 0.5;      // c in [0, 1]: weight of forces from outside the field of view (HM95)
  // Keep-right bias (not in the HM95 equations): a sideways push to the walker's right of
  // side_preference * |V'(b)|, scaled by how squarely the other agent is ahead. It breaks the
  // symmetry of exact head-on encounters, where the HM95 gradient has no sideways part
  // (cf. the right-hand preference behind lane formation, Helbing et al. 2001,
  // Environ. Plann. B 28:361). 0 gives plain HM95.
  double side_preference = 0.3;         // dimensionless
  // --- walls and obstacles: HM95 potential U0 exp(-d/R), d from the person's centre
  double wall_repulsion_strength = 10.0;   // m^2/s^2, U0 (HM95)
  double wall_repulsion_range = 0.2;       // m, R (HM95)
  double obstacle_query_radius = 2.0;   // m, obstacles farther than this are ignored (force < 1e-3 m/s^2 there)
  // --- the robot: the same elliptical potential (its velocity anticipated like a person's),
  // but b is measured from the robot's surface to the person's body, i.e. b - robot_radius -
  // person_radius, so people keep clear of the larger robot (own choice, not from the literature).
  double robot_repulsion_strength = 4.0;   // m^2/s^2
  double robot_repulsion_range = 0.6;      // m
  double robot_radius = robot::kCircumscribedRadius;  // m, circumscribed radius of the robot
  // --- body contact (H00): k * overlap / mass, pushing overlapping bodies apart
  double body_contact_stiffness = 1.2e5;  // kg/s^2, k (H00)
  double person_mass = 80.0;            // kg, m (H00)
  // --- numerics
  double max_acceleration = 10.0;       // m/s^2, cap on the total force: keeps the stiff contact term and
                                        // the near-singular ellipse gradient from blowing up at dt ~ 0.1 s
  // --- waypoints
  double waypoint_tolerance = 0.5;      // m, a waypoint counts as reached within this distance
  // --- moving goals (recorded people in react mode): the desired velocity is the goal's own
  // velocity plus the gap to the goal closed in moving_goal_time, capped at
  // moving_goal_max_speed, which also caps the walking speed (own choice: a tracking law,
  // so a person follows its recorded path where nothing is in the way and leaves it where
  // the robot or another person is)
  double moving_goal_time = 1.0;        // s, time constant of closing the gap to the goal
  double moving_goal_max_speed = 2.5;   // m/s, cap on the desired and the actual speed
};

// How a person moves. Walk: the HM95 walker (static, or along its waypoints). Scripted: the
// caller sets position and velocity (setState) and the model only lets others react to it.
// MovingGoal: the model moves it towards a goal that the caller moves (setMovingGoal).
enum class Motion { Walk, Scripted, MovingGoal };

struct PersonConfig {
  Vec2 start;
  std::vector<Vec2> waypoints;   // visited in order; required (non-empty) for a walking person
  double desired_speed = 0.0;    // m/s; 0 draws from N(mean, stddev) clamped to [min, max]; < 0 is an error
  bool is_static = false;        // stands still at start for ever (waypoints are ignored)
  bool loop = false;             // after the last waypoint, start over at the first
  // Heading of a static person: it faces facing_point when given (e.g. its group's centre),
  // else it keeps `yaw`. A walking person starts facing its first waypoint.
  std::optional<Vec2> facing_point;
  double yaw = 0.0;              // rad
  // Scripted and MovingGoal people need no waypoints and draw no desired speed; a MovingGoal
  // person walks towards `start` until the caller gives it a goal.
  Motion motion = Motion::Walk;
  // An absent person is out of the world: it neither moves nor feels nor exerts any force
  // (recorded people before their first and after their last sample).
  bool present = true;
};

struct Person {
  int id = 0;
  Vec2 position;                 // m
  Vec2 velocity;                 // m/s
  double yaw = 0.0;              // rad, heading: direction of motion while walking faster than 0.05 m/s
  double desired_speed = 0.0;    // m/s, v0
  bool is_static = false;
  bool loop = false;
  std::vector<Vec2> waypoints;
  size_t next_waypoint = 0;      // index into waypoints of the one walked to
  bool finished = false;         // reached its last waypoint (non-looping); then stands still for ever
  Motion motion = Motion::Walk;
  bool present = true;
  Vec2 goal;                     // m, MovingGoal: where the person should be now
  Vec2 goal_velocity;            // m/s, MovingGoal: the goal's velocity
};

// The robot as an agent people react to (they do not know its intent: its velocity only
// shifts the anticipated position, like another pedestrian's). It is not moved by the model.
struct RobotAgent {
  bool present = false;
  Vec2 position;                 // m
  Vec2 velocity;                 // m/s
};

// Source of obstacle geometry: for position p, append to closest_points (given empty) the
// closest point of every wall or obstacle within `radius` (one point per distinct obstacle,
// or per wall segment). An empty std::function means no obstacles.
using ObstacleQuery = std::function<void(const Vec2& p, double radius, std::vector<Vec2>& closest_points)>;

// Bad input: walking person without waypoints, non-finite numbers, negative speed, dt <= 0,
// inconsistent Params.
class ConfigError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

class SocialForceModel {
 public:
  // Throws ConfigError when a parameter is non-finite or out of its range.
  explicit SocialForceModel(Params params = {});

  // Adds a person, drawing its desired speed from `rng` when the config leaves it at 0
  // (exactly one draw then; none otherwise). Returns its id (0, 1, 2, ... in order of addition).
  // Throws ConfigError on bad input (walking person without waypoints, non-finite numbers,
  // negative desired speed).
  int addPerson(const PersonConfig& config, std::mt19937_64& rng);

  // Puts person `index` in or out of the world. Leaving zeroes its velocity; it stays where
  // it was until it comes back (setState moves it). Throws std::out_of_range on a bad index.
  void setPresent(size_t index, bool present);
  // Position and velocity of a person, e.g. a Scripted one each step or any one when it
  // appears. Throws ConfigError on non-finite values, std::out_of_range on a bad index.
  void setState(size_t index, Vec2 position, Vec2 velocity);
  // The goal of a MovingGoal person: where it should be now and how fast that point moves.
  // Throws ConfigError on non-finite values or a person of another Motion.
  void setMovingGoal(size_t index, Vec2 goal, Vec2 goal_velocity);

  // Advances every walking person by dt seconds: all forces are taken from the state at the
  // start of the step, then v += a dt (speed capped), x += v dt (semi-implicit Euler).
  // Static, finished, Scripted and absent people do not move. Throws ConfigError (state unchanged) on dt <= 0,
  // non-finite dt, robot state or obstacle points.
  void step(double dt, const RobotAgent& robot, const ObstacleQuery& obstacles);

  // The acceleration (m/s^2, capped at max_acceleration) that step() would apply to person
  // `index` in the current state; zero for static, finished, Scripted and absent people. Exposed for tests and
  // visualisation. Throws std::out_of_range on a bad index.
  Vec2 force(size_t index, const RobotAgent& robot, const ObstacleQuery& obstacles) const;

  const std::vector<Person>& people() const { return people_; }
  const Params& params() const { return params_; }

 private:
  // force() with a caller-provided scratch buffer for the obstacle query.
  Vec2 computeForce(size_t index, const RobotAgent& robot, const ObstacleQuery& obstacles,
                    std::vector<Vec2>& scratch) const;
  Vec2 relaxationForce(const Person& p) const;
  Vec2 peopleForce(size_t index, Vec2 desired_dir) const;
  Vec2 robotForce(const Person& p, Vec2 desired_dir, const RobotAgent& robot) const;
  Vec2 obstacleForce(const Person& p, const ObstacleQuery& obstacles, std::vector<Vec2>& scratch) const;
  Vec2 desiredDirection(const Person& p) const;
  Vec2 desiredVelocity(const Person& p) const;  // MovingGoal only
  bool moves(const Person& p) const;
  void advanceWaypoints(Person& p) const;

  Params params_;
  std::vector<Person> people_;
};

}  // namespace dln::social_force
