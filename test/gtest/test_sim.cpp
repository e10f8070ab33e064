// Tests of the simulator core against analytic geometry and physics.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "dln/sim/recorded.hpp"
#include "dln/sim/world.hpp"

using dln::scenario::ObstacleShape;
using dln::scenario::OccupancyMap;
using dln::scenario::Scenario;
using namespace dln::sim;

namespace {

constexpr double kRes = 0.05;

// A 20 x 20 m room (origin at 0,0) with 0.25 m border walls; optionally an extra wall
// filling cells with x in [wall_x0, wall_x1).
OccupancyMap room(double wall_x0 = -1.0, double wall_x1 = -1.0) {
  OccupancyMap m;
  m.resolution = kRes;
  m.width = 400;
  m.height = 400;
  m.data.assign(static_cast<size_t>(m.width) * m.height, OccupancyMap::kFree);
  for (int r = 0; r < m.height; ++r) {
    for (int c = 0; c < m.width; ++c) {
      const bool border = c < 5 || r < 5 || c >= m.width - 5 || r >= m.height - 5;
      const double x = (c + 0.5) * kRes;
      const bool wall = x > wall_x0 && x < wall_x1;
      if (border || wall) m.data[static_cast<size_t>(r) * m.width + c] = OccupancyMap::kOccupied;
    }
  }
  return m;
}

Scenario scenarioAt(double x, double y, double yaw, uint64_t seed = 1) {
  Scenario s;
  s.map = "test";
  s.seed = seed;
  s.start = {x, y, yaw};
  s.goal = {x + 8.0, y};
  return s;
}

SimConfig quietConfig() { return SimConfig{}; }

double world_tip_threshold() { return RobotConfig{}.tip_threshold; }

double beamAngle(const Scan& scan, int i) { return scan.angle_min + i * scan.angle_increment; }

void drive(World& world, double v, double w, double seconds) {
  world.setCommand(v, w);
  const int ticks = static_cast<int>(std::lround(seconds / world.config().control_period));
  for (int i = 0; i < ticks; ++i) world.step();
}

}  // namespace

TEST(Lidar, RangesToAWallMatchGeometry) {
  // Wall face at x = 12.0 m; laser at (4 + laser_x, 10) looking along +x.
  const OccupancyMap map = room(12.0, 12.5);
  World world(quietConfig(), map, scenarioAt(4.0, 10.0, 0.0));
  const Scan scan = world.scan();
  ASSERT_EQ(scan.ranges.size(), 1080u);
  EXPECT_NEAR(scan.angle_increment * 1079, 4.71238898, 1e-6);
  const double lx = 4.0 + world.config().robot.laser_x;
  int checked = 0;
  for (int i = 0; i < 1080; ++i) {
    const double a = beamAngle(scan, i);
    if (std::abs(a) > 0.6) continue;  // these beams all hit the wall face (it spans y in [0.25, 19.75])
    const double expected = (12.0 - lx) / std::cos(a);
    ASSERT_NEAR(scan.ranges[i], expected, 1e-3) << "beam " << i;
    ++checked;
  }
  EXPECT_GT(checked, 200);
}

TEST(Lidar, RangesToABoxAndACylinderMatchGeometry) {
  const OccupancyMap map = room();
  Scenario s = scenarioAt(4.0, 10.0, 0.0);
  dln::scenario::Obstacle box;
  box.shape = ObstacleShape::Box;
  box.center = {8.0, 10.0};
  box.size_x = 0.6;
  box.size_y = 0.6;
  box.height = 0.6;
  dln::scenario::Obstacle cyl;
  cyl.shape = ObstacleShape::Cylinder;
  cyl.center = {4.25, 14.0};  // straight left of the laser (at x = 4.25)
  cyl.radius = 0.3;
  cyl.height = 0.7;
  s.obstacles = {box, cyl};
  World world(quietConfig(), map, s);
  const Scan scan = world.scan();
  const double lx = 4.25, ly = 10.0;
  int box_beams = 0, cyl_beams = 0;
  for (int i = 0; i < 1080; ++i) {
    const double a = beamAngle(scan, i);
    const double dx = std::cos(a), dy = std::sin(a);
    // Box face at x = 7.7 spanning y in [9.7, 10.3].
    const double t_face = (7.7 - lx) / dx;
    if (dx > 0 && std::abs(ly + t_face * dy - 10.0) < 0.29) {
      ASSERT_NEAR(scan.ranges[i], t_face, 1e-3) << "box beam " << i;
      ++box_beams;
    }
    // Cylinder: solve |l + t d - c| = r in closed form.
    const double ox = lx - 4.25, oy = ly - 14.0;
    const double b = ox * dx + oy * dy, c = ox * ox + oy * oy - 0.09;
    const double disc = b * b - c;
    if (disc > 1e-4 && b < 0) {
      ASSERT_NEAR(scan.ranges[i], -b - std::sqrt(disc), 1e-3) << "cylinder beam " << i;
      ++cyl_beams;
    }
  }
  EXPECT_GT(box_beams, 10);
  EXPECT_GT(cyl_beams, 10);
}

TEST(Lidar, ObstaclesBelowTheScanPlaneAreInvisible) {
  const OccupancyMap map = room();
  Scenario s = scenarioAt(4.0, 10.0, 0.0);
  dln::scenario::Obstacle low;
  low.center = {6.0, 10.0};
  low.height = 0.2;  // under the 0.30 m scan plane
  s.obstacles = {low};
  World world(quietConfig(), map, s);
  const Scan scan = world.scan();
  EXPECT_NEAR(scan.ranges[539], 20.0 - 0.25 - 4.25, 0.01);  // sees the far wall
}

TEST(Lidar, PeopleAreSeen) {
  const OccupancyMap map = room();
  Scenario s = scenarioAt(4.0, 10.0, 0.0);
  dln::scenario::PersonSpec person;
  person.start = {7.25, 10.0};
  person.is_static = true;
  s.people = {person};
  World world(quietConfig(), map, s);
  const Scan scan = world.scan();
  const double r = world.config().people.model.person_radius;
  // Beams 539/540 straddle 0 rad; the person's near side is at 3.0 - r from the laser.
  EXPECT_NEAR(scan.ranges[539], 3.0 - r, 1e-3);
}

TEST(Lidar, OutOfRangeIsInfAndDropoutsAreNaN) {
  const OccupancyMap map = room();
  SimConfig config;
  config.lidar.range_max = 5.0;
  config.lidar.dropout_probability = 0.2;
  config.lidar.noise_stddev = 0.01;
  World world(config, map, scenarioAt(10.0, 10.0, 0.0));
  const Scan scan = world.scan();
  int nan = 0, inf = 0;
  for (float r : scan.ranges) {
    if (std::isnan(r)) ++nan;
    else if (std::isinf(r) && r > 0) ++inf;
  }
  EXPECT_NEAR(nan / 1080.0, 0.2, 0.05);
  EXPECT_EQ(nan + inf, 1080);  // every wall is farther than 5 m
}

TEST(Lidar, NoiseHasTheConfiguredSpread) {
  const OccupancyMap map = room(12.0, 12.5);
  SimConfig config;
  config.lidar.noise_stddev = 0.02;
  World world(config, map, scenarioAt(4.0, 10.0, 0.0));
  const Scan scan = world.scan();
  const double expected = 12.0 - 4.25;
  double sum2 = 0.0;
  int n = 0;
  for (int i = 535; i <= 544; ++i) {
    for (int k = 0; k < 20; ++k) {
      const Scan s = world.scan();
      const double e = s.ranges[i] - expected / std::cos(beamAngle(s, i));
      sum2 += e * e;
      ++n;
    }
  }
  EXPECT_NEAR(std::sqrt(sum2 / n), 0.02, 0.005);
  (void)scan;
}

TEST(DiffDrive, StraightLine) {
  World world(quietConfig(), room(), scenarioAt(3.0, 10.0, 0.0));
  drive(world, 0.5, 0.0, 10.0);
  const RobotState s = world.robotState();
  // 1 m/s^2 ramp: 0.5 s to reach 0.5 m/s, v^2/(2a) = 0.125 m lost against constant speed.
  EXPECT_NEAR(s.x - 3.0, 0.5 * 10.0 - 0.125, 0.01);
  EXPECT_NEAR(s.y, 10.0, 0.01);
  EXPECT_NEAR(s.yaw, 0.0, 0.01);
  EXPECT_NEAR(s.v, 0.5, 0.01);
  EXPECT_FALSE(s.tipped);
}

TEST(DiffDrive, CircleOfRadiusVOverW) {
  World world(quietConfig(), room(), scenarioAt(10.0, 8.0, 0.0));
  const double v = 0.4, w = 0.8;
  drive(world, v, w, 2.0);  // past the ramp
  // Sample a full revolution and fit the centre as the mean position.
  std::vector<RobotState> samples;
  const int ticks = static_cast<int>(std::lround(2 * M_PI / w / 0.1));
  for (int i = 0; i < ticks; ++i) {
    world.step();
    samples.push_back(world.robotState());
  }
  double cx = 0, cy = 0;
  for (const auto& s : samples) { cx += s.x; cy += s.y; }
  cx /= samples.size();
  cy /= samples.size();
  for (const auto& s : samples) EXPECT_NEAR(std::hypot(s.x - cx, s.y - cy), v / w, 0.02 * v / w);
  EXPECT_NEAR(samples.back().w, w, 0.01);
}

TEST(DiffDrive, CommandsAreClampedAndNaNIsRejected) {
  World world(quietConfig(), room(), scenarioAt(3.0, 10.0, 0.0));
  EXPECT_TRUE(world.setCommand(2.0, -5.0));
  EXPECT_DOUBLE_EQ(world.commandedV(), 0.6);
  EXPECT_DOUBLE_EQ(world.commandedW(), -1.2);
  EXPECT_FALSE(world.setCommand(std::nan(""), 0.0));
  EXPECT_DOUBLE_EQ(world.commandedV(), 0.6);  // kept
  drive(world, 5.0, 0.0, 3.0);
  EXPECT_LE(world.robotState().v, 0.6 + 1e-3);
}

TEST(DiffDrive, AccelerationIsLimited) {
  World world(quietConfig(), room(), scenarioAt(3.0, 10.0, 0.0));
  world.setCommand(0.6, 0.0);
  world.step();  // 0.1 s at 1 m/s^2
  EXPECT_NEAR(world.robotState().v, 0.1, 0.01);
}

TEST(Contact, GentleContactWithAWallDoesNotTip) {
  // Wall face at x = 6; the robot's front is 0.35 m ahead of base_link.
  World world(quietConfig(), room(6.0, 6.5), scenarioAt(5.0, 10.0, 0.0));
  drive(world, 0.1, 0.0, 10.0);
  const RobotState s = world.robotState();
  EXPECT_FALSE(s.tipped);
  EXPECT_TRUE(s.in_contact);
  EXPECT_NEAR(s.x, 6.0 - 0.35, 0.03);  // pressed against the wall, not through it
  EXPECT_LT(std::abs(s.pitch), 0.05);
}

TEST(Contact, RobotCannotPassThroughAnObstacle) {
  Scenario s = scenarioAt(5.0, 10.0, 0.0);
  dln::scenario::Obstacle box;
  box.center = {7.0, 10.0};
  box.size_x = box.size_y = 0.7;
  box.height = 0.7;
  s.obstacles = {box};
  World world(quietConfig(), room(), s);
  drive(world, 0.3, 0.0, 10.0);
  EXPECT_LT(world.robotState().x, 7.0 - 0.35 - 0.35 + 0.03);
  EXPECT_GE(world.robotState().contact_events, 1u);
}

namespace {
// A person who ignores the robot walks into its side at `speed`. People are kinematic:
// they do not yield to contact forces.
RobotState personWalksIntoRobot(double speed) {
  Scenario s = scenarioAt(10.0, 10.0, 0.0);
  dln::scenario::PersonSpec person;
  person.start = {10.0, 8.5};
  person.waypoints = {{10.0, 16.0}};
  person.speed = speed;
  s.people = {person};
  SimConfig config;
  config.people.model.robot_repulsion_strength = 0.0;
  config.people.model.robot_radius = 0.0;
  World world(config, room(), s);
  drive(world, 0.0, 0.0, 8.0);
  return world.robotState();
}
}  // namespace

TEST(Contact, HardCollisionTipsTheRobotOver) {
  const RobotState s = personWalksIntoRobot(1.3);
  EXPECT_TRUE(s.tipped);
  EXPECT_GT(std::abs(s.roll), world_tip_threshold());
}

TEST(Contact, GentleContactWithAStandingPersonDoesNotTip) {
  Scenario s = scenarioAt(10.0, 10.0, 0.0);
  dln::scenario::PersonSpec person;
  person.start = {11.0, 10.0};  // 0.35 m + 0.25 m: 0.4 m ahead of the robot's front
  person.is_static = true;
  s.people = {person};
  World world(quietConfig(), room(), s);
  drive(world, 0.1, 0.0, 8.0);
  const RobotState r = world.robotState();
  EXPECT_FALSE(r.tipped);
  EXPECT_GE(r.contact_events, 1u);
  EXPECT_LT(r.x, 11.0 - 0.25 - 0.35 + 0.03);  // stopped by the person's body
}

TEST(Contact, DrivingIntoAnObstacleAtFullSpeedDoesNotTip) {
  // 65 kg at 0.6 m/s carries 12 J; lifting the centre of mass over the footprint's edge
  // takes about 40 J, so a JackRabbot-sized base stops rather than tips.
  Scenario s = scenarioAt(5.0, 10.0, 0.0);
  dln::scenario::Obstacle box;
  box.center = {7.0, 10.0};
  box.height = 0.5;
  s.obstacles = {box};
  World world(quietConfig(), room(), s);
  drive(world, 0.6, 0.0, 6.0);
  EXPECT_FALSE(world.robotState().tipped);
}

TEST(Odometry, TracksTruthWithoutNoiseAndDriftsWithNoise) {
  World exact(quietConfig(), room(), scenarioAt(4.0, 6.0, 0.5));
  SimConfig noisy_config;
  noisy_config.odometry.linear_noise_stddev = 0.05;
  noisy_config.odometry.angular_noise_stddev = 0.05;
  World noisy(noisy_config, room(), scenarioAt(4.0, 6.0, 0.5));
  for (World* w : {&exact, &noisy}) drive(*w, 0.5, 0.3, 8.0);
  for (World* w : {&exact, &noisy}) {
    // map->odom composed with odom->base_link gives the true pose.
    const Pose2 mo = w->mapToOdom();
    const Odometry od = w->odometry();
    const RobotState t = w->robotState();
    EXPECT_NEAR(mo.x + std::cos(mo.yaw) * od.pose.x - std::sin(mo.yaw) * od.pose.y, t.x, 1e-9);
    EXPECT_NEAR(mo.y + std::sin(mo.yaw) * od.pose.x + std::cos(mo.yaw) * od.pose.y, t.y, 1e-9);
  }
  const Pose2 mo = exact.mapToOdom();
  // Without noise odometry only misses the small sideways slip in turns (~0.1%).
  EXPECT_NEAR(mo.x, 4.0, 1e-2);
  EXPECT_NEAR(mo.y, 6.0, 1e-2);
  EXPECT_NEAR(mo.yaw, 0.5, 1e-3);
  const Pose2 drift = noisy.mapToOdom();
  EXPECT_GT(std::hypot(drift.x - 4.0, drift.y - 6.0) + std::abs(drift.yaw - 0.5), 2e-2);
}

namespace {
Scenario busyScenario(uint64_t seed) {
  Scenario s = scenarioAt(3.0, 10.0, 0.0, seed);
  dln::scenario::PersonSpec walker;
  walker.start = {8.0, 4.0};
  walker.waypoints = {{8.0, 16.0}, {12.0, 4.0}};
  walker.loop = true;
  dln::scenario::PersonSpec walker2 = walker;
  walker2.start = {12.0, 16.0};
  walker2.waypoints = {{6.0, 4.0}};
  dln::scenario::PersonSpec stander;
  stander.start = {15.0, 12.0};
  stander.is_static = true;
  s.people = {walker, walker2, stander};
  dln::scenario::Obstacle box;
  box.center = {6.0, 8.0};
  box.yaw = 0.3;
  s.obstacles = {box};
  return s;
}
}  // namespace

TEST(Determinism, SameScenarioAndSeedGiveIdenticalRuns) {
  SimConfig config;
  config.lidar.noise_stddev = 0.01;
  config.odometry.linear_noise_stddev = 0.01;
  World a(config, room(), busyScenario(7));
  World b(config, room(), busyScenario(7));
  World c(config, room(), busyScenario(8));
  for (int i = 0; i < 300; ++i) {
    const double v = 0.4 + 0.2 * std::sin(i * 0.05), w = 0.5 * std::cos(i * 0.03);
    for (World* wd : {&a, &b, &c}) {
      wd->setCommand(v, w);
      wd->step();
    }
  }
  EXPECT_EQ(a.stateHash(), b.stateHash());
  EXPECT_NE(a.stateHash(), c.stateHash());  // other seed: other desired speeds and noise
  const Scan sa = a.scan(), sb = b.scan();
  EXPECT_EQ(0, std::memcmp(sa.ranges.data(), sb.ranges.data(), sa.ranges.size() * sizeof(float)));
}

TEST(People, WalkersMoveAndStandersStand) {
  World world(quietConfig(), room(), busyScenario(3));
  const auto before = world.people();
  drive(world, 0.0, 0.0, 3.0);
  const auto after = world.people();
  ASSERT_EQ(after.size(), 3u);
  EXPECT_GT(std::hypot(after[0].x - before[0].x, after[0].y - before[0].y), 2.0);
  EXPECT_EQ(after[2].x, before[2].x);
  EXPECT_EQ(after[2].y, before[2].y);
  EXPECT_TRUE(after[2].is_static);
}

TEST(StaticGrid, RectanglesCoverExactlyTheBlockedCells) {
  const OccupancyMap map = room(12.0, 12.5);
  StaticGrid grid(map);
  const auto rects = grid.blockedRectangles();
  EXPECT_LT(rects.size(), 10u);
  double area = 0.0;
  for (const auto& r : rects) area += (r.x1 - r.x0) * (r.y1 - r.y0);
  int blocked = 0;
  for (int8_t v : map.data) blocked += v != OccupancyMap::kFree;
  EXPECT_NEAR(area, blocked * kRes * kRes, 1e-6);
}

TEST(StaticGrid, FanCastEqualsSingleRaysOnTheFoyer) {
  const OccupancyMap map = dln::scenario::loadMap(std::string(DLN_SOURCE_DIR) + "/worlds/maps/foyer.yaml");
  StaticGrid grid(map);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> ux(1.0, 24.0), uy(1.0, 19.0), ua(-M_PI, M_PI);
  int compared = 0;
  for (int pose = 0; pose < 40; ++pose) {
    const Vec2 o{ux(rng), uy(rng)};
    if (grid.blockedWorld(o.x, o.y)) continue;
    const double first = ua(rng), inc = 4.71238898 / 1079;
    std::vector<Vec2> dirs(1080);
    for (int i = 0; i < 1080; ++i) dirs[i] = {std::cos(first + i * inc), std::sin(first + i * inc)};
    std::vector<double> fan;
    grid.castFan(o, first, inc, dirs, 25.0, fan);
    for (int i = 0; i < 1080; ++i) {
      const double single = grid.castRay(o, dirs[i], 25.0);
      if (std::isinf(single)) {
        ASSERT_TRUE(std::isinf(fan[i])) << "pose " << pose << " beam " << i;
      } else {
        ASSERT_NEAR(fan[i], single, 1e-9) << "pose " << pose << " beam " << i;
      }
      ++compared;
    }
  }
  EXPECT_GT(compared, 20000);
}

// ------------------------------------------------------------------ recorded people

namespace {

using dln::scenario::TimedPoint;

// A recorded person walking from a to b at constant speed between t0 and t1, sampled every 0.4 s
// (the ETH/UCY annotation step) and at t1.
dln::scenario::PersonSpec recordedWalk(Vec2 a, Vec2 b, double t0, double t1) {
  dln::scenario::PersonSpec p;
  const int n = static_cast<int>(std::ceil((t1 - t0) / 0.4 - 1e-9));
  for (int i = 0; i <= n; ++i) {
    const double t = std::min(t0 + 0.4 * i, t1);
    const double u = (t - t0) / (t1 - t0);
    p.trajectory.push_back(TimedPoint{t, a.x + u * (b.x - a.x), a.y + u * (b.y - a.y)});
  }
  p.start = {a.x, a.y};
  return p;
}

}  // namespace

TEST(RecordedTrajectory, InterpolatesBetweenSamples) {
  const RecordedTrajectory tr({{1.0, 2.0, 2.0}, {1.4, 3.0, 2.0}, {2.2, 3.0, 4.0}});
  EXPECT_EQ(tr.firstTime(), 1.0);
  EXPECT_EQ(tr.lastTime(), 2.2);
  const auto near = [](Vec2 a, double x, double y) {
    EXPECT_NEAR(a.x, x, 1e-12);
    EXPECT_NEAR(a.y, y, 1e-12);
  };
  near(tr.positionAt(1.0), 2.0, 2.0);
  near(tr.positionAt(1.2), 2.5, 2.0);
  near(tr.positionAt(1.4), 3.0, 2.0);
  near(tr.positionAt(1.8), 3.0, 3.0);
  near(tr.positionAt(2.2), 3.0, 4.0);
  near(tr.positionAt(0.0), 2.0, 2.0);  // before: the first sample
  near(tr.positionAt(9.0), 3.0, 4.0);  // after: the last
  near(tr.velocityAt(1.2), 2.5, 0.0);
  near(tr.velocityAt(1.4), 0.0, 2.5);  // at a sample: the segment that starts there
  near(tr.velocityAt(2.2), 0.0, 2.5);  // at the last: the last segment
  near(tr.velocityAt(0.9), 0.0, 0.0);
  near(tr.velocityAt(2.3), 0.0, 0.0);
  EXPECT_FALSE(tr.presentAt(0.99));
  EXPECT_TRUE(tr.presentAt(1.0));
  EXPECT_TRUE(tr.presentAt(2.2));
  EXPECT_FALSE(tr.presentAt(2.21));
  EXPECT_THROW(RecordedTrajectory({{0.0, 1.0, 1.0}}), TrajectoryError);
  EXPECT_THROW(RecordedTrajectory({{0.0, 1.0, 1.0}, {0.0, 2.0, 1.0}}), TrajectoryError);
  EXPECT_THROW(RecordedTrajectory({{0.4, 1.0, 1.0}, {0.0, 2.0, 1.0}}), TrajectoryError);
  EXPECT_THROW(RecordedTrajectory({{0.0, 1.0, 1.0}, {0.4, std::nan(""), 1.0}}), TrajectoryError);
}

// A recorded person is out of the world (people(), scan, contacts) before its first sample's
// time and after its last; in between it is exactly where its recording puts it.
TEST(RecordedPeople, AppearWalkTheirRecordingAndLeave) {
  Scenario s = scenarioAt(4.0, 10.0, 0.0);
  s.people = {recordedWalk({7.0, 12.0}, {7.0, 8.0}, 1.0, 3.0)};  // crosses the beam at 0 rad at t = 2 s
  World world(quietConfig(), room(), s);
  const double r = world.config().people.model.person_radius;
  const double laser_x = 4.0 + world.config().robot.laser_x;
  int seen = 0;
  for (int k = 0; k <= 45; ++k) {
    const double t = world.time();
    const auto people = world.people();
    const bool boundary = std::abs(t - 1.0) < 1e-6 || std::abs(t - 3.0) < 1e-6;
    if (!boundary) {
      ASSERT_EQ(people.size(), (t > 1.0 && t < 3.0) ? 1u : 0u) << "t " << t;
    }
    if (!people.empty()) {
      EXPECT_NEAR(people[0].x, 7.0, 1e-9) << "t " << t;
      EXPECT_NEAR(people[0].y, 12.0 - 2.0 * (t - 1.0), 1e-9) << "t " << t;
      EXPECT_EQ(people[0].id, 0);
      EXPECT_FALSE(people[0].is_static);
      if (!boundary) {
        EXPECT_NEAR(people[0].vy, -2.0, 1e-6) << "t " << t;
      }
    }
    const Scan scan = world.scan();
    if (std::abs(t - 2.0) < 1e-6) {
      EXPECT_NEAR(scan.ranges[539], 7.0 - laser_x - r, 2e-3);
      ++seen;
    } else if (t < 0.95 || t > 3.05) {
      EXPECT_GT(scan.ranges[539], 10.0) << "t " << t;  // the far wall, nobody in between
    }
    world.step();
  }
  EXPECT_EQ(seen, 1);
  EXPECT_EQ(world.robotState().contact_events, 0u);
}

// A recorded person walking straight through the robot's spot: replayed, it walks its
// recording exactly and runs into the robot; reacting, it goes round the robot and is back on
// its recording at the end.
TEST(RecordedPeople, ReplayIgnoresTheRobotReactMakesWay) {
  for (auto mode : {dln::scenario::RecordedMode::Replay, dln::scenario::RecordedMode::React}) {
    const bool react = mode == dln::scenario::RecordedMode::React;
    SCOPED_TRACE(react ? "react" : "replay");
    Scenario s = scenarioAt(10.0, 10.0, M_PI / 2);
    s.recorded_mode = mode;
    s.people = {recordedWalk({4.0, 10.0}, {16.0, 10.0}, 0.0, 10.0)};
    World world(quietConfig(), room(), s);
    double min_robot = std::numeric_limits<double>::infinity();
    double max_off_recording = 0.0;
    Vec2 last{};
    for (int k = 0; k < 100; ++k) {
      world.step();
      const auto people = world.people();
      ASSERT_EQ(people.size(), 1u) << "t " << world.time();
      const RobotState rs = world.robotState();
      min_robot = std::min(min_robot, std::hypot(people[0].x - rs.x, people[0].y - rs.y));
      const double expected_x = 4.0 + 1.2 * world.time();
      max_off_recording = std::max(max_off_recording, std::hypot(people[0].x - expected_x, people[0].y - 10.0));
      last = {people[0].x, people[0].y};
    }
    EXPECT_NEAR(world.time(), 10.0, 1e-9);
    if (react) {
      EXPECT_GT(min_robot, 0.7);  // person radius 0.25 + the robot's circumscribed radius 0.45
      EXPECT_EQ(world.robotState().contact_events, 0u);
      EXPECT_GT(max_off_recording, 0.5);  // it left its recording to go round
      EXPECT_LT(std::hypot(last.x - 16.0, last.y - 10.0), 0.5);
    } else {
      EXPECT_LT(max_off_recording, 1e-6);
      EXPECT_GE(world.robotState().contact_events, 1u);
    }
    world.step();
    EXPECT_TRUE(world.people().empty());  // after its last sample
  }
}

TEST(Determinism, RecordedCrowdRunsAreIdentical) {
  for (auto mode : {dln::scenario::RecordedMode::Replay, dln::scenario::RecordedMode::React}) {
    Scenario s = scenarioAt(4.0, 10.0, 0.0);
    s.recorded_mode = mode;
    for (int i = 0; i < 8; ++i) {
      s.people.push_back(recordedWalk({6.0 + i, 3.0}, {6.0 + 0.5 * i, 17.0}, 0.4 * i, 12.0 + 0.4 * i));
      s.people.push_back(recordedWalk({17.0, 4.0 + i}, {3.0, 15.0 - i}, 1.0 + 0.8 * i, 14.0));
    }
    World a(quietConfig(), room(), s);
    World b(quietConfig(), room(), s);
    for (int k = 0; k < 160; ++k) {
      for (World* w : {&a, &b}) {
        w->setCommand(0.5, 0.2 * std::sin(0.05 * k));
        w->step();
      }
      ASSERT_EQ(a.stateHash(), b.stateHash()) << "tick " << k;
    }
    EXPECT_EQ(a.people().size(), b.people().size());
  }
}
