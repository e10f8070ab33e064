// Social force model (Helbing & Molnar 1995) with H00 body contact; see the header.
#include "dln/social_force/social_force.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace dln::social_force {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Floor of the ellipse's semi-minor axis b in the gradient 1/(2b): on the other's anticipated
// path (b -> 0) the HM95 gradient is singular; 5 cm keeps it finite and leaves b > 5 cm exact.
constexpr double kMinSemiMinorAxis = 0.05;          // m
constexpr double kMinNorm = 1e-9;                    // below this a vector has no direction
constexpr double kHeadingMinSpeed = 0.05;            // m/s, slower walkers keep their heading

Vec2 operator+(Vec2 a, Vec2 b) { return {a.x + b.x, a.y + b.y}; }
Vec2 operator-(Vec2 a, Vec2 b) { return {a.x - b.x, a.y - b.y}; }
Vec2 operator-(Vec2 a) { return {-a.x, -a.y}; }
Vec2 operator*(double s, Vec2 a) { return {s * a.x, s * a.y}; }
Vec2& operator+=(Vec2& a, Vec2 b) {
  a.x += b.x;
  a.y += b.y;
  return a;
}
double dot(Vec2 a, Vec2 b) { return a.x * b.x + a.y * b.y; }
double norm(Vec2 a) { return std::sqrt(dot(a, a)); }
Vec2 unit(Vec2 a) {
  const double n = norm(a);
  return n > kMinNorm ? (1.0 / n) * a : Vec2{};
}
Vec2 rightOf(Vec2 e) { return {e.y, -e.x}; }
Vec2 clampNorm(Vec2 a, double max_norm) {
  const double n = norm(a);
  return n > max_norm ? (max_norm / n) * a : a;
}

bool finite(double v) { return std::isfinite(v); }
bool finite(Vec2 v) { return std::isfinite(v.x) && std::isfinite(v.y); }

void require(bool ok, const std::string& what) {
  if (!ok) throw ConfigError("social_force: " + what);
}

// Uniform in (0, 1) from the top 53 bits; the +0.5 keeps it off 0 (log below). Written out
// rather than std::uniform_real_distribution, whose algorithm differs between standard libraries.
double uniformOpen01(std::mt19937_64& rng) {
  constexpr double kTwoPowMinus53 = 1.0 / 9007199254740992.0;
  return (static_cast<double>(rng() >> 11) + 0.5) * kTwoPowMinus53;
}

// One standard normal draw (Box-Muller, second value discarded so each person costs 2 draws).
double standardNormal(std::mt19937_64& rng) {
  const double u1 = uniformOpen01(rng);
  const double u2 = uniformOpen01(rng);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
}

struct Repulsion {
  Vec2 force;        // -grad V, pointing away from the other agent
  double slope = 0;  // |dV/db| = V / range, the force scale used by the keep-right bias
};

// HM95 elliptical potential V = strength * exp(-(b - offset) / range), with
// 2b = sqrt((|r| + |r - s|)^2 - |s|^2): r = self - other, s = the anticipated step (the other's
// velocity, or the relative velocity, times step_time). offset shifts b (robot: its surface).
Repulsion ellipticalRepulsion(Vec2 r, Vec2 s, double strength, double range, double offset) {
  const Vec2 r_ahead = r - s;
  const double sum = norm(r) + norm(r_ahead);
  const double b2 = std::max(0.0, 0.25 * (sum * sum - dot(s, s)));  // >= 0 up to rounding
  const double b = std::sqrt(b2);
  // grad(b^2) = sum/2 * (r/|r| + (r-s)/|r-s|); grad b = grad(b^2) / (2b)
  const Vec2 grad_b2 = (0.5 * sum) * (unit(r) + unit(r_ahead));
  const Vec2 grad_b = (1.0 / (2.0 * std::max(b, kMinSemiMinorAxis))) * grad_b2;
  Repulsion rep;
  rep.slope = strength / range * std::exp(-(b - offset) / range);
  rep.force = rep.slope * grad_b;
  return rep;
}

// HM95 anisotropy: full weight when the force's source (direction -f) lies in the field of view.
double viewWeight(Vec2 desired_dir, Vec2 f, const Params& prm) {
  const double f_norm = norm(f);
  if (f_norm < kMinNorm || norm(desired_dir) < kMinNorm) return 1.0;
  return dot(desired_dir, -f) >= f_norm * std::cos(prm.fov_half_angle) ? 1.0 : prm.out_of_view_weight;
}

// Repulsion from another agent (person or robot) at `other_pos` moving with `other_vel`,
// weighted for the field of view, plus the keep-right bias.
Vec2 agentRepulsion(Vec2 self_pos, Vec2 self_vel, Vec2 desired_dir, Vec2 other_pos, Vec2 other_vel,
                    double strength, double range, double offset, const Params& prm) {
  const Vec2 r = self_pos - other_pos;
  const Vec2 anticipated = prm.relative_velocity_anticipation ? other_vel - self_vel : other_vel;
  const Repulsion rep = ellipticalRepulsion(r, prm.step_time * anticipated, strength, range, offset);
  Vec2 f = viewWeight(desired_dir, rep.force, prm) * rep.force;
  const double ahead = std::max(0.0, dot(desired_dir, unit(-r)));  // 1 when squarely ahead
  f += (prm.side_preference * rep.slope * ahead) * rightOf(desired_dir);
  return f;
}

// H00 body force k * overlap / m along n (unit, from the other body to this one).
Vec2 contactForce(double distance, double contact_distance, Vec2 n, const Params& prm) {
  if (distance >= contact_distance) return {};
  return (prm.body_contact_stiffness / prm.person_mass * (contact_distance - distance)) * n;
}

void validateParams(const Params& p) {
  const double values[] = {p.relaxation_time, p.desired_speed_mean, p.desired_speed_stddev,
                           p.desired_speed_min, p.desired_speed_max, p.max_speed_factor,
                           p.person_radius, p.person_repulsion_strength, p.person_repulsion_range,
                           p.step_time, p.fov_half_angle, p.out_of_view_weight, p.side_preference,
                           p.wall_repulsion_strength, p.wall_repulsion_range, p.obstacle_query_radius,
                           p.robot_repulsion_strength, p.robot_repulsion_range, p.robot_radius,
                           p.body_contact_stiffness, p.person_mass, p.max_acceleration,
                           p.waypoint_tolerance};
  for (double v : values) require(finite(v), "Params: every value must be finite");
  require(p.relaxation_time > 0, "Params.relaxation_time must be > 0");
  require(p.desired_speed_min > 0 && p.desired_speed_min <= p.desired_speed_max,
          "Params: need 0 < desired_speed_min <= desired_speed_max");
  require(p.desired_speed_stddev >= 0, "Params.desired_speed_stddev must be >= 0");
  require(p.max_speed_factor >= 1, "Params.max_speed_factor must be >= 1");
  require(p.person_radius > 0 && p.robot_radius >= 0, "Params: radii must be > 0 (robot: >= 0)");
  require(p.person_repulsion_range > 0 && p.wall_repulsion_range > 0 && p.robot_repulsion_range > 0,
          "Params: repulsion ranges must be > 0");
  require(p.person_repulsion_strength >= 0 && p.wall_repulsion_strength >= 0 &&
              p.robot_repulsion_strength >= 0 && p.side_preference >= 0,
          "Params: repulsion strengths and side_preference must be >= 0");
  require(p.step_time >= 0, "Params.step_time must be >= 0");
  require(p.fov_half_angle > 0 && p.fov_half_angle <= kPi, "Params.fov_half_angle must be in (0, pi]");
  require(p.out_of_view_weight >= 0 && p.out_of_view_weight <= 1, "Params.out_of_view_weight must be in [0, 1]");
  require(p.obstacle_query_radius > 0, "Params.obstacle_query_radius must be > 0");
  require(p.body_contact_stiffness >= 0 && p.person_mass > 0,
          "Params: need body_contact_stiffness >= 0 and person_mass > 0");
  require(p.max_acceleration > 0, "Params.max_acceleration must be > 0");
  require(p.waypoint_tolerance > 0, "Params.waypoint_tolerance must be > 0");
  require(finite(p.moving_goal_time) && p.moving_goal_time > 0, "Params.moving_goal_time must be > 0");
  require(finite(p.moving_goal_max_speed) && p.moving_goal_max_speed > 0,
          "Params.moving_goal_max_speed must be > 0");
}

}  // namespace

SocialForceModel::SocialForceModel(Params params) : params_(params) { validateParams(params_); }

int SocialForceModel::addPerson(const PersonConfig& config, std::mt19937_64& rng) {
  const std::string who = "person " + std::to_string(people_.size()) + ": ";
  require(finite(config.start), who + "start must be finite");
  require(finite(config.yaw), who + "yaw must be finite");
  require(!config.facing_point || finite(*config.facing_point), who + "facing_point must be finite");
  for (const Vec2& w : config.waypoints) require(finite(w), who + "waypoints must be finite");
  const bool walk = config.motion == Motion::Walk;
  require(!walk || config.is_static || !config.waypoints.empty(), who + "a walking person needs waypoints");
  require(walk || (!config.is_static && !config.loop && config.waypoints.empty()),
          who + "a Scripted or MovingGoal person has no waypoints and is neither static nor looping");
  require(finite(config.desired_speed) && config.desired_speed >= 0,
          who + "desired_speed must be finite and >= 0 (0 = draw)");

  Person p;
  p.id = static_cast<int>(people_.size());
  p.position = config.start;
  p.is_static = config.is_static;
  p.loop = config.loop;
  p.waypoints = config.waypoints;
  p.motion = config.motion;
  p.present = config.present;
  p.goal = config.start;
  if (!walk) {
    p.desired_speed = config.desired_speed;  // not drawn: the caller moves the person or its goal
  } else if (config.desired_speed > 0) {
    p.desired_speed = config.desired_speed;
  } else {
    const double drawn = params_.desired_speed_mean + params_.desired_speed_stddev * standardNormal(rng);
    p.desired_speed = std::clamp(drawn, params_.desired_speed_min, params_.desired_speed_max);
  }
  p.yaw = config.yaw;  // Scripted and MovingGoal people keep it until they walk
  if (walk && p.is_static) {
    const Vec2 to_face = config.facing_point ? *config.facing_point - p.position : Vec2{};
    if (norm(to_face) > kMinNorm) p.yaw = std::atan2(to_face.y, to_face.x);
  } else if (walk) {
    advanceWaypoints(p);
    const Vec2 e = desiredDirection(p);
    if (norm(e) > kMinNorm) p.yaw = std::atan2(e.y, e.x);
  }
  people_.push_back(std::move(p));
  return people_.back().id;
}

bool SocialForceModel::moves(const Person& p) const {
  return p.present && !p.is_static && !p.finished && p.motion != Motion::Scripted;
}

Vec2 SocialForceModel::desiredVelocity(const Person& p) const {
  const Vec2 v = p.goal_velocity + (1.0 / params_.moving_goal_time) * (p.goal - p.position);
  return clampNorm(v, params_.moving_goal_max_speed);
}

void SocialForceModel::setPresent(size_t index, bool present) {
  Person& p = people_.at(index);
  p.present = present;
  if (!present) p.velocity = {};
}

void SocialForceModel::setState(size_t index, Vec2 position, Vec2 velocity) {
  Person& p = people_.at(index);
  require(finite(position) && finite(velocity), "person " + std::to_string(index) + ": state must be finite");
  p.position = position;
  p.velocity = velocity;
  if (norm(velocity) > kHeadingMinSpeed) p.yaw = std::atan2(velocity.y, velocity.x);
}

void SocialForceModel::setMovingGoal(size_t index, Vec2 goal, Vec2 goal_velocity) {
  Person& p = people_.at(index);
  const std::string who = "person " + std::to_string(index) + ": ";
  require(p.motion == Motion::MovingGoal, who + "setMovingGoal needs a MovingGoal person");
  require(finite(goal) && finite(goal_velocity), who + "moving goal must be finite");
  p.goal = goal;
  p.goal_velocity = goal_velocity;
}

Vec2 SocialForceModel::desiredDirection(const Person& p) const {
  if (p.motion == Motion::MovingGoal) return unit(desiredVelocity(p));
  if (p.motion == Motion::Scripted) return unit(p.velocity);
  if (p.is_static || p.finished || p.next_waypoint >= p.waypoints.size()) return {};
  return unit(p.waypoints[p.next_waypoint] - p.position);
}

// Moves past every waypoint within tolerance (at most one full lap, so a looping person whose
// waypoints all lie within tolerance cannot spin); a non-looping person finishes at its last.
void SocialForceModel::advanceWaypoints(Person& p) const {
  if (p.is_static || p.finished || p.motion != Motion::Walk) return;
  for (size_t hops = 0; hops < p.waypoints.size(); ++hops) {
    if (norm(p.waypoints[p.next_waypoint] - p.position) > params_.waypoint_tolerance) return;
    if (p.next_waypoint + 1 < p.waypoints.size()) {
      ++p.next_waypoint;
    } else if (p.loop) {
      p.next_waypoint = 0;
    } else {
      p.finished = true;
      p.velocity = {};
      return;
    }
  }
}

Vec2 SocialForceModel::relaxationForce(const Person& p) const {
  if (p.motion == Motion::MovingGoal) return (1.0 / params_.relaxation_time) * (desiredVelocity(p) - p.velocity);
  return (1.0 / params_.relaxation_time) * (p.desired_speed * desiredDirection(p) - p.velocity);
}

Vec2 SocialForceModel::peopleForce(size_t index, Vec2 desired_dir) const {
  const Person& self = people_[index];
  const double contact_distance = 2.0 * params_.person_radius;
  Vec2 f;
  for (size_t j = 0; j < people_.size(); ++j) {
    if (j == index || !people_[j].present) continue;
    const Person& other = people_[j];
    f += agentRepulsion(self.position, self.velocity, desired_dir, other.position, other.velocity,
                        params_.person_repulsion_strength, params_.person_repulsion_range, 0.0, params_);
    const Vec2 r = self.position - other.position;
    const double d = norm(r);
    // Two people on the same spot: push apart along x, by index, so the result is deterministic.
    const Vec2 n = d > kMinNorm ? (1.0 / d) * r : Vec2{index < j ? -1.0 : 1.0, 0.0};
    f += contactForce(d, contact_distance, n, params_);
  }
  return f;
}

Vec2 SocialForceModel::robotForce(const Person& p, Vec2 desired_dir, const RobotAgent& robot) const {
  if (!robot.present) return {};
  const double contact_distance = params_.person_radius + params_.robot_radius;
  Vec2 f = agentRepulsion(p.position, p.velocity, desired_dir, robot.position, robot.velocity,
                          params_.robot_repulsion_strength, params_.robot_repulsion_range,
                          contact_distance, params_);
  const Vec2 r = p.position - robot.position;
  f += contactForce(norm(r), contact_distance, unit(r), params_);
  return f;
}

Vec2 SocialForceModel::obstacleForce(const Person& p, const ObstacleQuery& obstacles,
                                     std::vector<Vec2>& scratch) const {
  if (!obstacles) return {};
  scratch.clear();
  obstacles(p.position, params_.obstacle_query_radius, scratch);
  Vec2 f;
  for (const Vec2& q : scratch) {
    require(finite(q), "obstacle query returned a non-finite point");
    const Vec2 r = p.position - q;
    const double d = norm(r);
    if (d > params_.obstacle_query_radius || d < kMinNorm) continue;  // too far / no direction
    const Vec2 n = (1.0 / d) * r;
    const double slope = params_.wall_repulsion_strength / params_.wall_repulsion_range;
    f += (slope * std::exp(-d / params_.wall_repulsion_range)) * n;
    f += contactForce(d, params_.person_radius, n, params_);
  }
  return f;
}

Vec2 SocialForceModel::computeForce(size_t index, const RobotAgent& robot, const ObstacleQuery& obstacles,
                                    std::vector<Vec2>& scratch) const {
  const Person& p = people_.at(index);
  if (!moves(p)) return {};
  const Vec2 e = desiredDirection(p);
  Vec2 f = relaxationForce(p);
  f += peopleForce(index, e);
  f += robotForce(p, e, robot);
  f += obstacleForce(p, obstacles, scratch);
  return clampNorm(f, params_.max_acceleration);
}

Vec2 SocialForceModel::force(size_t index, const RobotAgent& robot, const ObstacleQuery& obstacles) const {
  require(!robot.present || (finite(robot.position) && finite(robot.velocity)), "robot state must be finite");
  std::vector<Vec2> scratch;
  return computeForce(index, robot, obstacles, scratch);
}

void SocialForceModel::step(double dt, const RobotAgent& robot, const ObstacleQuery& obstacles) {
  require(finite(dt) && dt > 0, "dt must be finite and > 0");
  require(!robot.present || (finite(robot.position) && finite(robot.velocity)), "robot state must be finite");

  // All forces from the state at the start of the step (order-independent, deterministic).
  std::vector<Vec2> accelerations(people_.size());
  std::vector<Vec2> scratch;
  for (size_t i = 0; i < people_.size(); ++i) accelerations[i] = computeForce(i, robot, obstacles, scratch);

  for (size_t i = 0; i < people_.size(); ++i) {
    Person& p = people_[i];
    if (!moves(p)) continue;
    const double cap = p.motion == Motion::MovingGoal ? params_.moving_goal_max_speed
                                                      : params_.max_speed_factor * p.desired_speed;
    p.velocity = clampNorm(p.velocity + dt * accelerations[i], cap);
    p.position += dt * p.velocity;
    if (norm(p.velocity) > kHeadingMinSpeed) p.yaw = std::atan2(p.velocity.y, p.velocity.x);
    advanceWaypoints(p);
  }
}

}  // namespace dln::social_force
