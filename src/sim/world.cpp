#include "dln/sim/world.hpp"

#include <ode/ode.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <mutex>

#include "dln/sim/recorded.hpp"
#include "dln/social_force/social_force.hpp"

namespace dln::sim {

namespace {

constexpr int kMaxContactsPerPair = 8;

// ODE keeps process-wide tables that must be set up once before any world exists; this is
// the library's requirement, not state of ours.
void ensureOdeInitialised() {
  static std::once_flag once;
  std::call_once(once, [] { dInitODE2(0); });
}

std::mt19937_64 makeStream(uint64_t seed, uint64_t stream) {
  std::seed_seq seq{static_cast<uint32_t>(seed), static_cast<uint32_t>(seed >> 32),
                    static_cast<uint32_t>(stream), 0x9e3779b9u};
  return std::mt19937_64(seq);
}

double clampAbs(double value, double limit) { return std::clamp(value, -limit, limit); }

double wrapAngle(double a) {
  while (a > M_PI) a -= 2.0 * M_PI;
  while (a <= -M_PI) a += 2.0 * M_PI;
  return a;
}

void hashBytes(uint64_t* h, const void* data, size_t n) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < n; ++i) {
    *h ^= p[i];
    *h *= 1099511628211ull;
  }
}

void hashDouble(uint64_t* h, double v) { hashBytes(h, &v, sizeof v); }

}  // namespace


double RobotConfig::circumscribedRadius() const { return 0.5 * std::hypot(length, width); }

// ---- people: social force model + their kinematic bodies ---------------------------
// Recorded people (PersonSpec::trajectory) are in the model as Scripted (replay: set to
// their recorded position every update) or MovingGoal people (react: walked towards it);
// each is present from its first sample's time to its last's.
class PeopleSim {
 public:
  PeopleSim(const PeopleConfig& config, const scenario::Scenario& scenario, std::mt19937_64& rng)
      : config_(config), model_(config.model), react_(scenario.recorded_mode == scenario::RecordedMode::React) {
    const auto& specs = scenario.people;
    for (size_t i = 0; i < specs.size(); ++i) {
      const auto& spec = specs[i];
      social_force::PersonConfig pc;
      pc.start = {spec.start.x, spec.start.y};
      if (spec.recorded()) {
        const RecordedTrajectory& traj = recorded_.emplace_back(i, spec.trajectory).trajectory;
        pc.motion = react_ ? social_force::Motion::MovingGoal : social_force::Motion::Scripted;
        pc.present = traj.presentAt(0.0);
        const Vec2 v = traj.velocityAt(traj.firstTime());
        pc.yaw = std::atan2(v.y, v.x);
        model_.addPerson(pc, rng);
        continue;
      }
      for (const auto& w : spec.waypoints) pc.waypoints.push_back({w.x, w.y});
      pc.desired_speed = spec.speed;
      pc.is_static = spec.is_static;
      pc.loop = spec.loop;
      // Static people of a group face its centre; others face their first waypoint.
      if (spec.is_static && spec.group >= 0) {
        double cx = 0.0, cy = 0.0;
        int n = 0;
        for (const auto& other : specs) {
          if (other.is_static && other.group == spec.group) {
            cx += other.start.x;
            cy += other.start.y;
            ++n;
          }
        }
        if (n > 1) pc.facing_point = social_force::Vec2{cx / n, cy / n};
      } else if (!spec.waypoints.empty()) {
        pc.yaw = std::atan2(spec.waypoints[0].y - spec.start.y, spec.waypoints[0].x - spec.start.x);
      }
      model_.addPerson(pc, rng);
    }
    for (const Recorded& r : recorded_) {
      if (model_.people()[r.index].present) {
        const Vec2 v = r.trajectory.velocityAt(0.0);
        model_.setState(r.index, model_.people()[r.index].position, {v.x, v.y});
      }
    }
  }

  // Advances the people by dt from time t to t_end (s of episode time; the caller computes
  // both from whole steps, so no rounding accumulates): recorded people come and go, react
  // people get their recorded position at t_end as their goal, everyone the model moves
  // walks, and replay people land on their recorded position at t_end.
  void step(double t, double t_end, double dt, const social_force::RobotAgent& robot,
            const social_force::ObstacleQuery& query) {
    for (const Recorded& r : recorded_) {
      const bool present = r.trajectory.presentAt(t_end);
      const bool was = model_.people()[r.index].present;
      if (present && !was) {
        // It appears where its recording starts, walking as recorded.
        const Vec2 p = r.trajectory.positionAt(t);
        const Vec2 v = r.trajectory.velocityAt(r.trajectory.firstTime());
        model_.setState(r.index, {p.x, p.y}, {v.x, v.y});
      }
      if (present != was) model_.setPresent(r.index, present);
      if (present && react_) {
        const Vec2 g = r.trajectory.positionAt(t_end);
        const Vec2 gv = r.trajectory.velocityAt(t_end);
        model_.setMovingGoal(r.index, {g.x, g.y}, {gv.x, gv.y});
      }
    }
    model_.step(dt, robot, query);
    if (react_) return;
    for (const Recorded& r : recorded_) {
      if (!model_.people()[r.index].present) continue;
      const Vec2 p = r.trajectory.positionAt(t_end);
      const Vec2 v = r.trajectory.velocityAt(t_end);
      model_.setState(r.index, {p.x, p.y}, {v.x, v.y});
    }
  }

  const std::vector<social_force::Person>& people() const { return model_.people(); }
  double radius() const { return config_.model.person_radius; }

 private:
  struct Recorded {
    Recorded(size_t i, const std::vector<scenario::TimedPoint>& samples) : index(i), trajectory(samples) {}
    size_t index;  // into the model's people (= the scenario's)
    RecordedTrajectory trajectory;
  };

  PeopleConfig config_;
  social_force::SocialForceModel model_;
  bool react_ = false;
  std::vector<Recorded> recorded_;
};

// ---- ODE handles ---------------------------------------------------------------------
struct World::Ode {
  dWorldID world = nullptr;
  dSpaceID static_space = nullptr;   // floor, walls, obstacles
  dSpaceID people_space = nullptr;
  dJointGroupID contacts = nullptr;
  dGeomID floor = nullptr;
  dBodyID robot = nullptr;
  dGeomID robot_geom = nullptr;
  std::vector<dBodyID> person_bodies;
  std::vector<std::array<dGeomID, 2>> person_geoms;  // torso, legs
  double contact_friction = 0.4;
  double person_friction = 0.0;
  bool floor_contact = false;
  bool other_contact = false;

  ~Ode() {
    if (contacts) dJointGroupDestroy(contacts);
    if (people_space) dSpaceDestroy(people_space);
    if (static_space) dSpaceDestroy(static_space);
    if (world) dWorldDestroy(world);
  }
};

namespace {

void collideRobot(void* data, dGeomID a, dGeomID b) {
  auto* ode = static_cast<World::Ode*>(data);
  if (dGeomIsSpace(a) || dGeomIsSpace(b)) {
    dSpaceCollide2(a, b, data, &collideRobot);
    return;
  }
  dContact contact[kMaxContactsPerPair];
  const int n = dCollide(a, b, kMaxContactsPerPair, &contact[0].geom, sizeof(dContact));
  if (n == 0) return;
  const bool with_floor = (a == ode->floor || b == ode->floor);
  const bool with_person = dGeomGetSpace(a) == ode->people_space || dGeomGetSpace(b) == ode->people_space;
  if (with_floor) {
    ode->floor_contact = true;
  } else {
    ode->other_contact = true;
  }
  for (int i = 0; i < n; ++i) {
    contact[i].surface.mode = dContactSoftERP | dContactSoftCFM | dContactApprox1;
    // The floor is frictionless: the wheels' grip is the drive force (see applyDrive).
    contact[i].surface.mu = with_floor ? 0.0 : (with_person ? ode->person_friction : ode->contact_friction);
    contact[i].surface.soft_erp = 0.2;
    contact[i].surface.soft_cfm = 1e-5;
    dJointID j = dJointCreateContact(ode->world, ode->contacts, &contact[i]);
    dJointAttach(j, dGeomGetBody(contact[i].geom.g1), dGeomGetBody(contact[i].geom.g2));
  }
}

}  // namespace

// ---- World ---------------------------------------------------------------------------
World::World(const SimConfig& config, const scenario::OccupancyMap& map, const scenario::Scenario& scenario)
    : config_(config),
      scenario_(scenario),
      grid_(map),
      ode_(std::make_unique<Ode>()),
      lidar_rng_(makeStream(scenario.seed, 1)),
      odom_rng_(makeStream(scenario.seed, 2)) {
  if (!(config.physics_dt > 0.0) || !(config.control_period >= config.physics_dt))
    throw SimError("physics_dt must be > 0 and <= control_period");
  if (config.lidar.beams < 1 || !(config.lidar.fov > 0.0) || !(config.lidar.range_max > config.lidar.range_min))
    throw SimError("lidar config: need beams >= 1, fov > 0, range_max > range_min");
  ensureOdeInitialised();
  const RobotConfig& rc = config_.robot;
  Ode& o = *ode_;
  o.contact_friction = rc.contact_friction;
  o.person_friction = rc.person_friction;
  o.world = dWorldCreate();
  dWorldSetGravity(o.world, 0, 0, -config_.gravity);
  dWorldSetERP(o.world, 0.2);
  dWorldSetCFM(o.world, 1e-5);
  dWorldSetAutoDisableFlag(o.world, 0);
  o.static_space = dHashSpaceCreate(nullptr);
  o.people_space = dSimpleSpaceCreate(nullptr);
  o.contacts = dJointGroupCreate(0);
  o.floor = dCreatePlane(o.static_space, 0, 0, 1, 0);

  // Walls: the map's blocked cells merged into boxes, 2 m tall.
  constexpr double kWallHeight = 2.0;
  for (const Rect& r : grid_.blockedRectangles()) {
    dGeomID g = dCreateBox(o.static_space, r.x1 - r.x0, r.y1 - r.y0, kWallHeight);
    dGeomSetPosition(g, 0.5 * (r.x0 + r.x1), 0.5 * (r.y0 + r.y1), 0.5 * kWallHeight);
  }
  // Obstacles: fixed to the floor.
  for (const auto& ob : scenario_.obstacles) {
    if (ob.shape == scenario::ObstacleShape::Box) {
      dGeomID g = dCreateBox(o.static_space, ob.size_x, ob.size_y, ob.height);
      dGeomSetPosition(g, ob.center.x, ob.center.y, 0.5 * ob.height);
      dMatrix3 R;
      dRFromAxisAndAngle(R, 0, 0, 1, ob.yaw);
      dGeomSetRotation(g, R);
      if (ob.height > rc.laser_z) boxes_.push_back({{ob.center.x, ob.center.y}, ob.yaw, 0.5 * ob.size_x, 0.5 * ob.size_y});
    } else {
      dGeomID g = dCreateCylinder(o.static_space, ob.radius, ob.height);
      dGeomSetPosition(g, ob.center.x, ob.center.y, 0.5 * ob.height);
      if (ob.height > rc.laser_z) cylinders_.push_back({{ob.center.x, ob.center.y}, ob.radius});
    }
  }

  // Robot: one box body; ODE wants the centre of mass at the body origin, so the box geom
  // is offset upwards to put its bottom on the floor.
  o.robot = dBodyCreate(o.world);
  dMass m;
  dMassSetBoxTotal(&m, rc.mass, rc.length, rc.width, rc.height);
  dBodySetMass(o.robot, &m);
  o.robot_geom = dCreateBox(nullptr, rc.length, rc.width, rc.height);
  dGeomSetBody(o.robot_geom, o.robot);
  dGeomSetOffsetPosition(o.robot_geom, 0, 0, 0.5 * rc.height - rc.com_height);
  const auto& s = scenario_.start;
  dBodySetPosition(o.robot, s.x, s.y, rc.com_height);
  dMatrix3 R;
  dRFromAxisAndAngle(R, 0, 0, 1, s.yaw);
  dBodySetRotation(o.robot, R);

  std::mt19937_64 people_rng = makeStream(scenario_.seed, 0);
  buildPeople(people_rng);
  odom_.pose = {0.0, 0.0, 0.0};
}

World::~World() = default;

void World::buildPeople(std::mt19937_64& rng) {
  people_ = std::make_unique<PeopleSim>(config_.people, scenario_, rng);
  Ode& o = *ode_;
  const double r = people_->radius();
  const PeopleConfig& pc = config_.people;
  for (const auto& p : people_->people()) {
    dBodyID b = dBodyCreate(o.world);
    dBodySetKinematic(b);
    dBodySetPosition(b, p.position.x, p.position.y, 0.0);  // body origin on the floor
    const double torso = pc.height - pc.torso_bottom;
    dGeomID torso_geom = dCreateCylinder(o.people_space, r, torso);
    dGeomSetBody(torso_geom, b);
    dGeomSetOffsetPosition(torso_geom, 0, 0, pc.torso_bottom + 0.5 * torso);
    dGeomID legs_geom = dCreateCylinder(o.people_space, pc.leg_radius, pc.torso_bottom);
    dGeomSetBody(legs_geom, b);
    dGeomSetOffsetPosition(legs_geom, 0, 0, 0.5 * pc.torso_bottom);
    if (!p.present) {  // a recorded person who has not appeared yet: nothing touches it
      dGeomDisable(torso_geom);
      dGeomDisable(legs_geom);
    }
    o.person_bodies.push_back(b);
    o.person_geoms.push_back({torso_geom, legs_geom});
  }
}

bool World::setCommand(double v, double w) {
  if (!std::isfinite(v) || !std::isfinite(w)) return false;
  cmd_v_ = clampAbs(v, config_.robot.max_linear_speed);
  cmd_w_ = clampAbs(w, config_.robot.max_angular_speed);
  return true;
}

void World::applyDrive(double dt, bool on_floor) {
  const RobotConfig& rc = config_.robot;
  // Acceleration-limited reference, as a base controller would ramp it.
  ref_v_ += std::clamp(cmd_v_ - ref_v_, -rc.max_linear_accel * dt, rc.max_linear_accel * dt);
  ref_w_ += std::clamp(cmd_w_ - ref_w_, -rc.max_angular_accel * dt, rc.max_angular_accel * dt);
  if (!on_floor || tipped_) return;  // wheels without grip push nothing
  dBodyID b = ode_->robot;
  const dReal* R = dBodyGetRotation(b);
  // Heading projected on the floor.
  double hx = R[0], hy = R[4];
  const double hn = std::hypot(hx, hy);
  if (hn < 1e-6) return;
  hx /= hn;
  hy /= hn;
  const dReal* lv = dBodyGetLinearVel(b);
  const dReal* av = dBodyGetAngularVel(b);
  const double v_fwd = lv[0] * hx + lv[1] * hy;
  const double v_lat = -lv[0] * hy + lv[1] * hx;
  const double weight = rc.mass * config_.gravity;
  const double max_force = rc.traction_coefficient * weight;
  double f_fwd = std::clamp(rc.mass * (ref_v_ - v_fwd) / dt, -rc.max_drive_force, rc.max_drive_force);
  double f_lat = -rc.mass * v_lat / dt;  // wheels do not slide sideways, up to their grip
  const double f_norm = std::hypot(f_fwd, f_lat);
  if (f_norm > max_force) {
    f_fwd *= max_force / f_norm;
    f_lat *= max_force / f_norm;
  }
  const dReal* com = dBodyGetPosition(b);
  const double fx = f_fwd * hx - f_lat * hy, fy = f_fwd * hy + f_lat * hx;
  // Traction acts where the wheels touch the floor, below the centre of mass.
  dBodyAddForceAtPos(b, fx, fy, 0.0, com[0], com[1], 0.0);
  dMass m;
  dBodyGetMass(b, &m);
  const double izz = m.I[10];
  const double max_torque = max_force * 0.5 * rc.width;  // differential drive: opposite wheel forces
  const double tz = clampAbs(izz * (ref_w_ - av[2]) / dt, max_torque);
  dBodyAddTorque(b, 0.0, 0.0, tz);
}

void World::physicsSubstep(double dt, bool update_people) {
  Ode& o = *ode_;
  if (update_people && !o.person_bodies.empty()) {
    const RobotState rs = robotState();
    social_force::RobotAgent agent;
    agent.present = true;
    agent.position = {rs.x, rs.y};
    const double c = std::cos(rs.yaw), s = std::sin(rs.yaw);
    agent.velocity = {rs.v * c - rs.v_lateral * s, rs.v * s + rs.v_lateral * c};
    const auto query = [this](const social_force::Vec2& p, double radius, std::vector<social_force::Vec2>& out) {
      Vec2 q;
      if (grid_.nearestBlocked({p.x, p.y}, radius, &q)) out.push_back({q.x, q.y});
      for (const auto& b : boxes_) {
        const Vec2 c = closestPointOnBox(b, {p.x, p.y});
        if (std::hypot(c.x - p.x, c.y - p.y) <= radius) out.push_back({c.x, c.y});
      }
      for (const auto& cy : cylinders_) {
        const Vec2 c = closestPointOnCircle(cy, {p.x, p.y});
        if (std::hypot(c.x - p.x, c.y - p.y) <= radius) out.push_back({c.x, c.y});
      }
    };
    const auto& before = people_->people();
    std::vector<social_force::Vec2> old_positions;
    old_positions.reserve(before.size());
    for (const auto& p : before) old_positions.push_back(p.position);
    const double period = config_.people.update_period;
    people_->step(static_cast<double>(people_updates_) * period, static_cast<double>(people_updates_ + 1) * period,
                  period, agent, query);
    ++people_updates_;
    const auto& after = people_->people();
    for (size_t i = 0; i < after.size(); ++i) {
      for (dGeomID g : o.person_geoms[i]) {
        if (after[i].present) {
          dGeomEnable(g);
        } else {
          dGeomDisable(g);
        }
      }
      if (!after[i].present) {  // out of the world: the body rests where the model keeps the person
        dBodySetPosition(o.person_bodies[i], after[i].position.x, after[i].position.y, 0.0);
        dBodySetLinearVel(o.person_bodies[i], 0.0, 0.0, 0.0);
        continue;
      }
      // The body starts from the model's previous position and moves with the new
      // velocity, so it lands exactly where the model put the person.
      dBodySetPosition(o.person_bodies[i], old_positions[i].x, old_positions[i].y, 0.0);
      const double k = 1.0 / period;
      dBodySetLinearVel(o.person_bodies[i], (after[i].position.x - old_positions[i].x) * k,
                        (after[i].position.y - old_positions[i].y) * k, 0.0);
    }
  }
  o.floor_contact = false;
  o.other_contact = false;
  dSpaceCollide2(o.robot_geom, reinterpret_cast<dGeomID>(o.static_space), &o, &collideRobot);
  dSpaceCollide2(o.robot_geom, reinterpret_cast<dGeomID>(o.people_space), &o, &collideRobot);
  if (o.other_contact) contact_this_tick_ = true;
  applyDrive(dt, o.floor_contact);
  dWorldStep(o.world, dt);
  dJointGroupEmpty(o.contacts);
  updateOdometry(dt);
  const RobotState rs = robotState();
  if (std::abs(rs.roll) > config_.robot.tip_threshold || std::abs(rs.pitch) > config_.robot.tip_threshold)
    tipped_ = true;
}

void World::updateOdometry(double dt) {
  const dReal* lv = dBodyGetLinearVel(ode_->robot);
  const dReal* av = dBodyGetAngularVel(ode_->robot);
  const dReal* R = dBodyGetRotation(ode_->robot);
  const double yaw = std::atan2(R[4], R[0]);
  double v = lv[0] * std::cos(yaw) + lv[1] * std::sin(yaw);
  double w = av[2];
  const auto& oc = config_.odometry;
  if (oc.linear_noise_stddev > 0.0) v += std::normal_distribution<double>(0.0, oc.linear_noise_stddev)(odom_rng_);
  if (oc.angular_noise_stddev > 0.0) w += std::normal_distribution<double>(0.0, oc.angular_noise_stddev)(odom_rng_);
  const double mid_yaw = odom_.pose.yaw + 0.5 * w * dt;
  odom_.pose.x += v * std::cos(mid_yaw) * dt;
  odom_.pose.y += v * std::sin(mid_yaw) * dt;
  odom_.pose.yaw = wrapAngle(odom_.pose.yaw + w * dt);
  odom_.v = v;
  odom_.w = w;
}

void World::step() {
  const int substeps = std::max(1, static_cast<int>(std::lround(config_.control_period / config_.physics_dt)));
  const double dt = config_.control_period / substeps;
  const int people_every = std::max(1, static_cast<int>(std::lround(config_.people.update_period / dt)));
  contact_this_tick_ = false;
  for (int i = 0; i < substeps; ++i) {
    physicsSubstep(dt, substep_ % people_every == 0);
    ++substep_;
  }
  if (contact_this_tick_ && !contact_last_tick_) ++contact_events_;
  contact_last_tick_ = contact_this_tick_;
  ++tick_;
  time_ = tick_ * config_.control_period;
}

RobotState World::robotState() const {
  RobotState s;
  const dReal* p = dBodyGetPosition(ode_->robot);
  const dReal* R = dBodyGetRotation(ode_->robot);
  const dReal* q = dBodyGetQuaternion(ode_->robot);  // w, x, y, z
  const dReal* lv = dBodyGetLinearVel(ode_->robot);
  const dReal* av = dBodyGetAngularVel(ode_->robot);
  // base_link sits on the floor below the centre of mass (body z axis).
  const double h = config_.robot.com_height;
  s.x = p[0] - R[2] * h;
  s.y = p[1] - R[6] * h;
  s.z = p[2] - R[10] * h;
  s.qw = q[0];
  s.qx = q[1];
  s.qy = q[2];
  s.qz = q[3];
  // ZYX Euler angles from the rotation matrix (row-major 3x4 in ODE).
  s.yaw = std::atan2(R[4], R[0]);
  s.pitch = std::asin(std::clamp(-static_cast<double>(R[8]), -1.0, 1.0));
  s.roll = std::atan2(R[9], R[10]);
  const double c = std::cos(s.yaw), sn = std::sin(s.yaw);
  s.v = lv[0] * c + lv[1] * sn;
  s.v_lateral = -lv[0] * sn + lv[1] * c;
  s.w = av[2];
  s.tipped = tipped_;
  s.in_contact = contact_last_tick_;
  s.contact_events = contact_events_;
  return s;
}

Pose2 World::mapToOdom() const {
  const RobotState t = robotState();
  // T_map_odom = T_map_base * inverse(T_odom_base)
  const Pose2& od = odom_.pose;
  const double yaw = wrapAngle(t.yaw - od.yaw);
  const double c = std::cos(yaw), s = std::sin(yaw);
  return {t.x - (c * od.x - s * od.y), t.y - (s * od.x + c * od.y), yaw};
}

std::vector<PersonState> World::people() const {
  std::vector<PersonState> out;
  const auto& people = people_->people();
  out.reserve(people.size());
  for (size_t i = 0; i < people.size(); ++i) {
    if (!people[i].present) continue;  // a recorded person before its first or after its last sample
    const dReal* p = dBodyGetPosition(ode_->person_bodies[i]);
    const dReal* v = dBodyGetLinearVel(ode_->person_bodies[i]);
    out.push_back({people[i].id, p[0], p[1], v[0], v[1], people[i].yaw, people[i].is_static});
  }
  return out;
}

Scan World::scan() {
  const LidarConfig& lc = config_.lidar;
  Scan scan;
  scan.angle_min = -0.5 * lc.fov;
  scan.angle_increment = lc.angleIncrement();
  scan.range_min = lc.range_min;
  scan.range_max = lc.range_max;
  scan.ranges.assign(static_cast<size_t>(lc.beams), 0.0f);
  const RobotState rs = robotState();
  const double cy = std::cos(rs.yaw), sy = std::sin(rs.yaw);
  const Vec2 origin{rs.x + cy * config_.robot.laser_x, rs.y + sy * config_.robot.laser_x};
  std::vector<double> t(static_cast<size_t>(lc.beams));
  std::vector<Vec2> dirs(static_cast<size_t>(lc.beams));
  for (int i = 0; i < lc.beams; ++i) {
    const double a = rs.yaw + scan.angle_min + i * scan.angle_increment;
    dirs[i] = {std::cos(a), std::sin(a)};
  }
  grid_.castFan(origin, rs.yaw + scan.angle_min, scan.angle_increment, dirs, lc.range_max, t);
  // Dynamic and obstacle shapes: only the beams inside each shape's angular extent.
  auto for_beams_near = [&](const Vec2& center, double bound_radius, auto&& hit) {
    const double dx = center.x - origin.x, dy = center.y - origin.y;
    const double d = std::hypot(dx, dy);
    if (d - bound_radius > lc.range_max) return;
    int first = 0, last = lc.beams - 1;
    if (d > bound_radius && scan.angle_increment > 0.0) {
      const double half = std::asin(bound_radius / d);
      const double rel = wrapAngle(std::atan2(dy, dx) - rs.yaw);
      first = std::max(0, static_cast<int>(std::floor((rel - half - scan.angle_min) / scan.angle_increment)));
      last = std::min(lc.beams - 1, static_cast<int>(std::ceil((rel + half - scan.angle_min) / scan.angle_increment)));
    }
    for (int i = first; i <= last; ++i) t[i] = std::min(t[i], hit(dirs[i]));
  };
  for (const auto& b : boxes_)
    for_beams_near(b.center, std::hypot(b.hx, b.hy), [&](const Vec2& d) { return rayBox(origin, d, b); });
  for (const auto& c : cylinders_)
    for_beams_near(c.center, c.radius, [&](const Vec2& d) { return rayCircle(origin, d, c); });
  const double pr = people_->radius();
  for (const auto& p : people()) {
    const Circle c{{p.x, p.y}, pr};
    for_beams_near(c.center, pr, [&](const Vec2& d) { return rayCircle(origin, d, c); });
  }
  std::normal_distribution<double> noise(0.0, lc.noise_stddev > 0.0 ? lc.noise_stddev : 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  for (int i = 0; i < lc.beams; ++i) {
    double r = t[i];
    if (r > lc.range_max) r = kInf;
    if (std::isfinite(r) && lc.noise_stddev > 0.0) r = std::max(0.0, r + noise(lidar_rng_));
    if (std::isfinite(r) && r < lc.range_min) r = -kInf;  // REP 117: too close to measure
    if (lc.dropout_probability > 0.0 && uniform(lidar_rng_) < lc.dropout_probability)
      r = std::numeric_limits<double>::quiet_NaN();
    scan.ranges[i] = static_cast<float>(r);
  }
  return scan;
}

uint64_t World::stateHash() const {
  uint64_t h = 1469598103934665603ull;
  auto hash_vec = [&h](const dReal* v, int n) {
    for (int i = 0; i < n; ++i) hashDouble(&h, v[i]);
  };
  hash_vec(dBodyGetPosition(ode_->robot), 3);
  hash_vec(dBodyGetQuaternion(ode_->robot), 4);
  hash_vec(dBodyGetLinearVel(ode_->robot), 3);
  hash_vec(dBodyGetAngularVel(ode_->robot), 3);
  for (size_t i = 0; i < ode_->person_bodies.size(); ++i) {
    const dBodyID b = ode_->person_bodies[i];
    hash_vec(dBodyGetPosition(b), 3);
    hash_vec(dBodyGetLinearVel(b), 3);
    const unsigned char present = people_->people()[i].present ? 1 : 0;
    hashBytes(&h, &present, 1);
  }
  hashDouble(&h, odom_.pose.x);
  hashDouble(&h, odom_.pose.y);
  hashDouble(&h, odom_.pose.yaw);
  hashDouble(&h, time_);
  return h;
}

}  // namespace dln::sim
