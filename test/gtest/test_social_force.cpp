// Tests of the social force pedestrian model (src/social_force).
#include "dln/social_force/social_force.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace sf = dln::social_force;
using sf::Vec2;

namespace {

constexpr double kDt = 0.05;  // s, the step most tests use
const sf::RobotAgent kNoRobot{};
const sf::ObstacleQuery kNoObstacles{};

double dist(Vec2 a, Vec2 b) { return std::hypot(a.x - b.x, a.y - b.y); }
double speed(Vec2 v) { return std::hypot(v.x, v.y); }

sf::PersonConfig walker(Vec2 start, std::vector<Vec2> waypoints, double speed = 0.0, bool loop = false) {
  sf::PersonConfig c;
  c.start = start;
  c.waypoints = std::move(waypoints);
  c.desired_speed = speed;
  c.loop = loop;
  return c;
}

sf::PersonConfig standing(Vec2 at, std::optional<Vec2> facing = std::nullopt) {
  sf::PersonConfig c;
  c.start = at;
  c.is_static = true;
  c.facing_point = facing;
  return c;
}

Vec2 closestOnSegment(Vec2 p, Vec2 a, Vec2 b) {
  const Vec2 ab{b.x - a.x, b.y - a.y};
  const double t = std::clamp(((p.x - a.x) * ab.x + (p.y - a.y) * ab.y) / (ab.x * ab.x + ab.y * ab.y), 0.0, 1.0);
  return {a.x + t * ab.x, a.y + t * ab.y};
}

// Walls as segments, reported the way the simulator does: one closest point per segment.
sf::ObstacleQuery segmentWalls(std::vector<std::pair<Vec2, Vec2>> walls) {
  return [walls](const Vec2& p, double radius, std::vector<Vec2>& out) {
    for (const auto& [a, b] : walls) {
      const Vec2 q = closestOnSegment(p, a, b);
      if (dist(p, q) <= radius) out.push_back(q);
    }
  };
}

// Default params, with the relative-velocity anticipation on (default) or off (literal HM95).
sf::Params anticipation(bool relative) {
  sf::Params p;
  p.relative_velocity_anticipation = relative;
  return p;
}

bool allFinished(const sf::SocialForceModel& m) {
  for (const auto& p : m.people())
    if (!p.is_static && !p.finished) return false;
  return true;
}

}  // namespace

// 1. A lone walker reaches its goal in about distance / desired speed, cruising at that speed.
TEST(SocialForce, WalkerReachesGoalAtDesiredSpeed) {
  for (double v0 : {0.8, 1.34, 1.7}) {
    std::mt19937_64 rng(1);
    sf::SocialForceModel m;
    m.addPerson(walker({0, 0}, {{20, 0}}, v0), rng);
    const double tol = m.params().waypoint_tolerance;
    double t = 0.0;
    double cruise_speed = 0.0;
    while (!m.people()[0].finished && t < 60.0) {
      m.step(kDt, kNoRobot, kNoObstacles);
      t += kDt;
      if (std::abs(m.people()[0].position.x - 10.0) < 0.05) cruise_speed = speed(m.people()[0].velocity);
      ASSERT_LE(speed(m.people()[0].velocity), m.params().max_speed_factor * v0 + 1e-12);
    }
    const sf::Person& p = m.people()[0];
    ASSERT_TRUE(p.finished) << "v0 " << v0;
    const double ideal = (20.0 - tol) / v0;
    EXPECT_GT(t, ideal - 0.1) << "faster than desired speed, v0 " << v0;
    EXPECT_LT(t, ideal + 3.0 * m.params().relaxation_time) << "v0 " << v0;  // plus the speed-up
    EXPECT_NEAR(cruise_speed, v0, 0.01 * v0);
    EXPECT_LE(dist(p.position, {20, 0}), tol + 1e-9);
    EXPECT_NEAR(std::abs(p.position.y), 0.0, 1e-12);  // nothing pushed it sideways
    EXPECT_EQ(speed(p.velocity), 0.0);                 // finished people stand still
  }
}

// 2. Head-on on the same line: they side-step early, their bodies never touch, both arrive.
namespace {
void headOn(bool relative, double dt) {
  std::mt19937_64 rng(2);
  sf::SocialForceModel m(anticipation(relative));
  m.addPerson(walker({0, 0}, {{12, 0}}, 1.3), rng);
  m.addPerson(walker({12, 0}, {{0, 0}}, 1.3), rng);
  const double body = 2.0 * m.params().person_radius;
  double min_d = std::numeric_limits<double>::infinity();
  double t = 0.0;
  for (; t < 30.0 && !allFinished(m); t += dt) {
    m.step(dt, kNoRobot, kNoObstacles);
    min_d = std::min(min_d, dist(m.people()[0].position, m.people()[1].position));
  }
  EXPECT_GT(min_d, body);
  EXPECT_TRUE(allFinished(m));
  EXPECT_LT(t, 15.0);  // 11.5 m at 1.3 m/s is 8.8 s
}
}  // namespace

TEST(SocialForce, HeadOnWalkersPassWithoutTouching) {
  for (bool relative : {true, false}) {
    for (double dt : {0.005, 0.02, 0.05, 0.1}) {
      SCOPED_TRACE(testing::Message() << "relative " << relative << " dt " << dt);
      headOn(relative, dt);
    }
  }
}

// Several pairs crossing at once, with drawn speeds and small lateral offsets.
namespace {
void crossingCrowd(bool relative) {
  std::mt19937_64 rng(3);
  sf::SocialForceModel m(anticipation(relative));
  for (int k = 0; k < 4; ++k) {
    const double y = 1.0 * k;
    m.addPerson(walker({0, y}, {{14, y + 0.1}}), rng);
    m.addPerson(walker({14, y + 0.2}, {{0, y}}), rng);
  }
  const double body = 2.0 * m.params().person_radius;
  double min_d = std::numeric_limits<double>::infinity();
  for (double t = 0.0; t < 40.0 && !allFinished(m); t += kDt) {
    m.step(kDt, kNoRobot, kNoObstacles);
    const auto& ps = m.people();
    for (size_t i = 0; i < ps.size(); ++i)
      for (size_t j = i + 1; j < ps.size(); ++j) min_d = std::min(min_d, dist(ps[i].position, ps[j].position));
  }
  EXPECT_TRUE(allFinished(m));
  EXPECT_GT(min_d, 0.9 * body);  // a dense crossing may brush shoulders, never more
}
}  // namespace

TEST(SocialForce, CrossingCrowdNeverOverlapsMuch) {
  for (bool relative : {true, false}) {
    SCOPED_TRACE(testing::Message() << "relative " << relative);
    crossingCrowd(relative);
  }
}

// 3. A long wall between a walker and its goal: it stops in front and never reaches the wall.
TEST(SocialForce, NobodyCrossesAWall) {
  struct Case {
    Vec2 a, b, start, goal;
  };
  const Case cases[] = {
      {{-30, 2}, {30, 2}, {0, 0}, {0.5, 5}},    // straight at it
      {{-30, 2}, {30, 2}, {-3, 1}, {6, 4}},     // at a slant
      {{-20, -18}, {20, 22}, {2, -1}, {-2, 3}}, // a diagonal wall (y = x + 2)
  };
  for (double dt : {0.01, 0.05, 0.1}) {
    for (const Case& c : cases) {
      std::mt19937_64 rng(4);
      sf::SocialForceModel m;  // (walls do not depend on the anticipation setting)
      m.addPerson(walker(c.start, {c.goal}, 1.6), rng);
      const auto walls = segmentWalls({{c.a, c.b}});
      double min_wall = std::numeric_limits<double>::infinity();
      for (double t = 0.0; t < 60.0; t += dt) {
        m.step(dt, kNoRobot, walls);
        const Vec2 p = m.people()[0].position;
        min_wall = std::min(min_wall, dist(p, closestOnSegment(p, c.a, c.b)));
        // the start side of the wall line
        const double side = (c.b.x - c.a.x) * (p.y - c.a.y) - (c.b.y - c.a.y) * (p.x - c.a.x);
        const double start_side = (c.b.x - c.a.x) * (c.start.y - c.a.y) - (c.b.y - c.a.y) * (c.start.x - c.a.x);
        ASSERT_GT(side * start_side, 0.0) << "crossed the wall at t " << t << " dt " << dt;
      }
      EXPECT_GT(min_wall, m.params().person_radius) << "body touched the wall, dt " << dt;
      EXPECT_FALSE(m.people()[0].finished);
    }
  }
}

// A corridor 2.4 m wide: two people passing each other in it keep off both walls and arrive.
TEST(SocialForce, WalksDownACorridor) {
  std::mt19937_64 rng(5);
  sf::SocialForceModel m;
  m.addPerson(walker({0, 0.3}, {{15, -0.3}}, 1.34), rng);
  m.addPerson(walker({15, 0.0}, {{0, 0.0}}, 1.34), rng);
  const auto walls = segmentWalls({{{-5, 1.2}, {20, 1.2}}, {{-5, -1.2}, {20, -1.2}}});
  for (double t = 0.0; t < 30.0 && !allFinished(m); t += kDt) {
    m.step(kDt, kNoRobot, walls);
    for (const auto& p : m.people()) ASSERT_LT(std::abs(p.position.y), 1.2 - m.params().person_radius);
  }
  EXPECT_TRUE(allFinished(m));
}

// 4. People make way for the robot: standing in the way, and driving at them.
namespace {
struct RobotRun {
  double min_distance = std::numeric_limits<double>::infinity();
  bool finished = false;
};

RobotRun runWithRobot(bool robot_present, Vec2 robot_start, Vec2 robot_velocity, double dt,
                      const sf::Params& prm = {}) {
  std::mt19937_64 rng(6);
  sf::SocialForceModel m(prm);
  m.addPerson(walker({0, 0}, {{12, 0}}, 1.34), rng);
  sf::RobotAgent robot;
  robot.present = robot_present;
  robot.position = robot_start;
  robot.velocity = robot_velocity;
  RobotRun run;
  for (double t = 0.0; t < 25.0 && !m.people()[0].finished; t += dt) {
    m.step(dt, robot, kNoObstacles);
    robot.position.x += dt * robot.velocity.x;
    robot.position.y += dt * robot.velocity.y;
    run.min_distance = std::min(run.min_distance, dist(m.people()[0].position, robot.position));
  }
  run.finished = m.people()[0].finished;
  return run;
}
}  // namespace

// The robot standing (or driving) on the walker's line: with the robot term the walker keeps
// clear of its body and still arrives; without it, it walks right through.
namespace {
void makesWay(Vec2 robot_start, Vec2 robot_velocity) {
  for (bool relative : {true, false}) {
    for (double dt : {0.01, 0.05, 0.1}) {
      SCOPED_TRACE(testing::Message() << "relative " << relative << " dt " << dt);
      const sf::Params prm = anticipation(relative);
      const RobotRun with = runWithRobot(true, robot_start, robot_velocity, dt, prm);
      const RobotRun without = runWithRobot(false, robot_start, robot_velocity, dt, prm);
      EXPECT_LT(without.min_distance, 0.1);
      EXPECT_GT(with.min_distance, prm.person_radius + prm.robot_radius + 0.1);
      EXPECT_GT(with.min_distance, without.min_distance + 0.5);
      EXPECT_TRUE(with.finished);
    }
  }
}
}  // namespace

TEST(SocialForce, PeopleMakeWayForAStandingRobot) { makesWay({6, 0}, {0, 0}); }

TEST(SocialForce, PeopleMakeWayForADrivingRobot) { makesWay({12, 0}, {-0.8, 0}); }

// A walker passes a person standing in its way without touching them (with the default
// relative-velocity anticipation; literal HM95 lets it brush into them), and keeps more room
// from the robot standing at the same spot.
TEST(SocialForce, WalkerPassesAStandingPersonAndGivesTheRobotMoreRoom) {
  for (double dt : {0.01, 0.05, 0.1}) {
    std::mt19937_64 rng(7);
    sf::SocialForceModel m;
    m.addPerson(walker({0, 0}, {{12, 0}}, 1.34), rng);
    m.addPerson(standing({6, 0}), rng);
    double min_person = std::numeric_limits<double>::infinity();
    for (double t = 0.0; t < 25.0 && !m.people()[0].finished; t += dt) {
      m.step(dt, kNoRobot, kNoObstacles);
      min_person = std::min(min_person, dist(m.people()[0].position, {6, 0}));
    }
    EXPECT_TRUE(m.people()[0].finished) << "dt " << dt;
    EXPECT_GT(min_person, 2.0 * m.params().person_radius) << "dt " << dt;
    const RobotRun robot = runWithRobot(true, {6, 0}, {0, 0}, dt);
    EXPECT_GT(robot.min_distance, min_person + 0.3) << "dt " << dt;
  }
}

// 5. Static people, alone and in a group of three, never move, even when walked into.
TEST(SocialForce, StaticPeopleNeverMove) {
  std::mt19937_64 rng(8);
  sf::SocialForceModel m;
  const Vec2 centre{5, 0};
  const std::vector<Vec2> spots = {{5.45, 0}, {4.775, 0.39}, {4.775, -0.39}, {8, 0.1}};
  for (size_t k = 0; k < 3; ++k) m.addPerson(standing(spots[k], centre), rng);
  sf::PersonConfig lone = standing(spots[3]);
  lone.yaw = 1.0;
  lone.waypoints = {{20, 20}};  // ignored
  m.addPerson(lone, rng);
  // Walkers aimed straight through the group and the lone person, and a robot driving through.
  m.addPerson(walker({0, 0}, {{12, 0}}), rng);
  m.addPerson(walker({12, 0.1}, {{0, 0.1}}), rng);
  m.addPerson(walker({5, 5}, {{5, -5}}), rng);
  sf::RobotAgent robot{true, {5, -6}, {0, 0.5}};
  for (double t = 0.0; t < 30.0; t += kDt) {
    m.step(kDt, robot, kNoObstacles);
    robot.position.y += kDt * robot.velocity.y;
    for (size_t k = 0; k < spots.size(); ++k) {
      const sf::Person& p = m.people()[k];
      ASSERT_EQ(p.position.x, spots[k].x);
      ASSERT_EQ(p.position.y, spots[k].y);
      ASSERT_EQ(p.velocity.x, 0.0);
      ASSERT_EQ(p.velocity.y, 0.0);
      ASSERT_EQ(m.force(k, robot, kNoObstacles).x, 0.0);
    }
  }
  for (size_t k = 0; k < 3; ++k) {  // the group faces its centre
    const double yaw = m.people()[k].yaw;
    const Vec2 heading{std::cos(yaw), std::sin(yaw)};
    const Vec2 to_centre{centre.x - spots[k].x, centre.y - spots[k].y};
    EXPECT_NEAR(heading.x * to_centre.y - heading.y * to_centre.x, 0.0, 1e-9);
    EXPECT_GT(heading.x * to_centre.x + heading.y * to_centre.y, 0.0);
  }
  EXPECT_EQ(m.people()[3].yaw, 1.0);  // no facing point: keeps the configured yaw
  EXPECT_FALSE(m.people()[3].finished);
}

// 6. Looping people visit their waypoints in order, again and again; others finish and stop.
TEST(SocialForce, LoopingAndFinishing) {
  const std::vector<Vec2> square = {{4, 0}, {4, 4}, {0, 4}, {0, 0}};
  std::mt19937_64 rng(9);
  sf::SocialForceModel m;
  m.addPerson(walker({0, 0}, square, 1.3, true), rng);
  m.addPerson(walker({20, 0}, {{24, 0}, {24, 4}, {20, 4}}, 1.3, false), rng);
  std::vector<size_t> visits[2];
  size_t last[2] = {m.people()[0].next_waypoint, m.people()[1].next_waypoint};
  double finished_at = -1.0;
  Vec2 finished_pos;
  for (double t = 0.0; t < 60.0; t += kDt) {
    m.step(kDt, kNoRobot, kNoObstacles);
    for (size_t i = 0; i < 2; ++i) {
      const sf::Person& p = m.people()[i];
      if (p.next_waypoint != last[i]) visits[i].push_back(p.next_waypoint);
      last[i] = p.next_waypoint;
    }
    const sf::Person& q = m.people()[1];
    if (q.finished && finished_at < 0) {
      finished_at = t;
      finished_pos = q.position;
    }
    if (finished_at >= 0) {
      ASSERT_EQ(q.position.x, finished_pos.x);
      ASSERT_EQ(q.position.y, finished_pos.y);
      ASSERT_EQ(speed(q.velocity), 0.0);
    }
  }
  // 60 s at 1.3 m/s is ~4.5 laps of the 16 m square.
  ASSERT_GE(visits[0].size(), 12u);
  for (size_t k = 0; k < visits[0].size(); ++k) EXPECT_EQ(visits[0][k], (k + 1) % square.size()) << k;
  EXPECT_FALSE(m.people()[0].finished);
  EXPECT_EQ(visits[1], (std::vector<size_t>{1, 2}));
  EXPECT_TRUE(m.people()[1].finished);
  EXPECT_GT(finished_at, 0.0);
  EXPECT_LE(dist(finished_pos, {20, 4}), m.params().waypoint_tolerance);
}

// 7. Determinism and the desired-speed distribution.
namespace {
sf::SocialForceModel busyScene(uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> cell(0, 9);  // ints: portable across standard libraries
  sf::SocialForceModel m;
  for (int k = 0; k < 12; ++k) {
    const Vec2 a{1.0 * cell(rng), 1.0 * cell(rng)};
    const Vec2 b{1.0 * cell(rng), 1.0 * cell(rng) + 0.5};
    m.addPerson(walker(a, {b, a}, 0.0, k % 2 == 0), rng);
  }
  m.addPerson(standing({4.5, 4.5}), rng);
  return m;
}

void runBusyScene(sf::SocialForceModel& m) {
  const auto walls = segmentWalls({{{-1, -1}, {11, -1}}, {{-1, 11}, {11, 11}}, {{-1, -1}, {-1, 11}}});
  sf::RobotAgent robot{true, {0, 5}, {0.5, 0}};
  for (int k = 0; k < 1000; ++k) {
    m.step(0.02, robot, walls);
    robot.position.x += 0.02 * robot.velocity.x;
  }
}
}  // namespace

TEST(SocialForce, SameSeedGivesBitIdenticalRuns) {
  sf::SocialForceModel a = busyScene(42);
  sf::SocialForceModel b = busyScene(42);
  runBusyScene(a);
  runBusyScene(b);
  ASSERT_EQ(a.people().size(), b.people().size());
  bool someone_moved = false;
  for (size_t i = 0; i < a.people().size(); ++i) {
    const sf::Person& p = a.people()[i];
    const sf::Person& q = b.people()[i];
    EXPECT_EQ(p.position.x, q.position.x);  // exact: bit-identical
    EXPECT_EQ(p.position.y, q.position.y);
    EXPECT_EQ(p.velocity.x, q.velocity.x);
    EXPECT_EQ(p.velocity.y, q.velocity.y);
    EXPECT_EQ(p.yaw, q.yaw);
    EXPECT_EQ(p.desired_speed, q.desired_speed);
    EXPECT_EQ(p.next_waypoint, q.next_waypoint);
    EXPECT_EQ(p.finished, q.finished);
    EXPECT_TRUE(std::isfinite(p.position.x) && std::isfinite(p.position.y));
    someone_moved = someone_moved || p.velocity.x != 0.0 || p.finished;
  }
  EXPECT_TRUE(someone_moved);
}

TEST(SocialForce, DesiredSpeedsFollowTheSeed) {
  sf::SocialForceModel a = busyScene(1);
  sf::SocialForceModel b = busyScene(2);
  int differ = 0;
  for (size_t i = 0; i < 12; ++i) differ += a.people()[i].desired_speed != b.people()[i].desired_speed;
  EXPECT_GE(differ, 11);

  // A given speed is used as is and draws nothing from the RNG.
  std::mt19937_64 r1(5), r2(5);
  sf::SocialForceModel m;
  m.addPerson(walker({0, 0}, {{1, 0}}, 1.1), r1);
  EXPECT_EQ(m.people()[0].desired_speed, 1.1);
  EXPECT_EQ(r1(), r2());
}

TEST(SocialForce, DrawnSpeedsHaveTheLiteratureDistribution) {
  const sf::Params prm;
  std::mt19937_64 rng(123);
  sf::SocialForceModel m;
  const int n = 20000;
  double sum = 0.0, sum_sq = 0.0;
  for (int k = 0; k < n; ++k) {
    m.addPerson(walker({0, 0}, {{1, 0}}), rng);
    const double v = m.people().back().desired_speed;
    ASSERT_GE(v, prm.desired_speed_min);
    ASSERT_LE(v, prm.desired_speed_max);
    sum += v;
    sum_sq += v * v;
  }
  const double mean = sum / n;
  const double sd = std::sqrt(sum_sq / n - mean * mean);
  EXPECT_NEAR(mean, 1.34, 0.01);  // clamping the tails shifts it by < 0.005
  EXPECT_NEAR(sd, 0.26, 0.015);   // and narrows it a little
}

// 8. Bad input throws ConfigError.
TEST(SocialForce, BadInputThrowsConfigError) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  std::mt19937_64 rng(10);
  sf::SocialForceModel m;
  EXPECT_THROW(m.addPerson(walker({0, 0}, {}), rng), sf::ConfigError);
  EXPECT_THROW(m.addPerson(walker({nan, 0}, {{1, 0}}), rng), sf::ConfigError);
  EXPECT_THROW(m.addPerson(walker({0, 0}, {{1, 0}, {inf, 0}}), rng), sf::ConfigError);
  EXPECT_THROW(m.addPerson(walker({0, 0}, {{1, 0}}, nan), rng), sf::ConfigError);
  EXPECT_THROW(m.addPerson(walker({0, 0}, {{1, 0}}, -1.0), rng), sf::ConfigError);
  EXPECT_THROW(m.addPerson(standing({0, 0}, Vec2{nan, 1}), rng), sf::ConfigError);
  EXPECT_TRUE(m.people().empty());
  EXPECT_NO_THROW(m.addPerson(standing({0, 0}), rng));  // static people need no waypoints
  m.addPerson(walker({3, 0}, {{9, 0}}), rng);

  EXPECT_THROW(m.step(0.0, kNoRobot, kNoObstacles), sf::ConfigError);
  EXPECT_THROW(m.step(-0.01, kNoRobot, kNoObstacles), sf::ConfigError);
  EXPECT_THROW(m.step(nan, kNoRobot, kNoObstacles), sf::ConfigError);
  EXPECT_THROW(m.step(inf, kNoRobot, kNoObstacles), sf::ConfigError);
  EXPECT_THROW(m.step(kDt, sf::RobotAgent{true, {nan, 0}, {0, 0}}, kNoObstacles), sf::ConfigError);
  EXPECT_NO_THROW(m.step(kDt, sf::RobotAgent{false, {nan, 0}, {0, 0}}, kNoObstacles));  // absent: ignored
  const Vec2 before = m.people()[1].position;
  const sf::ObstacleQuery bad_query = [&](const Vec2&, double, std::vector<Vec2>& out) { out.push_back({nan, 0}); };
  EXPECT_THROW(m.step(kDt, kNoRobot, bad_query), sf::ConfigError);
  EXPECT_EQ(m.people()[1].position.x, before.x);  // a failed step changes nothing
  EXPECT_THROW(m.force(5, kNoRobot, kNoObstacles), std::out_of_range);

  sf::Params p;
  p.relaxation_time = 0.0;
  EXPECT_THROW(sf::SocialForceModel{p}, sf::ConfigError);
  p = {};
  p.person_repulsion_range = nan;
  EXPECT_THROW(sf::SocialForceModel{p}, sf::ConfigError);
  p = {};
  p.desired_speed_min = 2.0;  // above max
  EXPECT_THROW(sf::SocialForceModel{p}, sf::ConfigError);
  p = {};
  p.out_of_view_weight = 1.5;
  EXPECT_THROW(sf::SocialForceModel{p}, sf::ConfigError);
}

// 9. Force terms against their formulas.
TEST(SocialForce, RelaxationTermAlone) {
  std::mt19937_64 rng(11);
  sf::SocialForceModel m;
  m.addPerson(walker({1, 2}, {{4, 6}}, 1.2), rng);  // direction (0.6, 0.8)
  const sf::Params& prm = m.params();
  for (int k = 0; k < 5; ++k) {
    const sf::Person& p = m.people()[0];
    const Vec2 e{(4 - p.position.x), (6 - p.position.y)};
    const double n = std::hypot(e.x, e.y);
    const Vec2 f = m.force(0, kNoRobot, kNoObstacles);
    EXPECT_NEAR(f.x, (1.2 * e.x / n - p.velocity.x) / prm.relaxation_time, 1e-12);
    EXPECT_NEAR(f.y, (1.2 * e.y / n - p.velocity.y) / prm.relaxation_time, 1e-12);
    if (k == 0) {
      EXPECT_NEAR(f.x, 1.2 * 0.6 / prm.relaxation_time, 1e-12);
    }
    m.step(0.1, kNoRobot, kNoObstacles);  // so that v != 0 on the next round
  }
  EXPECT_GT(speed(m.people()[0].velocity), 0.5);
}

TEST(SocialForce, IntegrationIsSemiImplicitEuler) {
  std::mt19937_64 rng(12);
  sf::SocialForceModel m;
  m.addPerson(walker({0, 0}, {{10, 0}}, 1.0), rng);
  const double dt = 0.1;
  const Vec2 a = m.force(0, kNoRobot, kNoObstacles);  // (2, 0)
  m.step(dt, kNoRobot, kNoObstacles);
  EXPECT_NEAR(m.people()[0].velocity.x, a.x * dt, 1e-15);
  EXPECT_NEAR(m.people()[0].position.x, a.x * dt * dt, 1e-15);
}

TEST(SocialForce, RepulsionTermsMatchTheirFormulas) {
  sf::Params prm;
  prm.side_preference = 0.0;  // plain HM95
  std::mt19937_64 rng(13);
  const Vec2 start{0, 0};

  // A standing person (circular potential, b = distance) ahead and behind: weight 1 and c.
  for (const Vec2 other : {Vec2{0.8, 0.3}, Vec2{-0.8, 0.3}}) {
    sf::SocialForceModel alone(prm), pair(prm);
    alone.addPerson(walker(start, {{10, 0}}, 1.0), rng);
    pair.addPerson(walker(start, {{10, 0}}, 1.0), rng);
    pair.addPerson(standing(other), rng);
    const Vec2 f0 = alone.force(0, kNoRobot, kNoObstacles);
    const Vec2 f = pair.force(0, kNoRobot, kNoObstacles);
    const double d = std::hypot(other.x, other.y);
    const double mag = prm.person_repulsion_strength / prm.person_repulsion_range *
                       std::exp(-d / prm.person_repulsion_range);
    const double w = other.x > 0 ? 1.0 : prm.out_of_view_weight;
    EXPECT_NEAR(f.x - f0.x, -w * mag * other.x / d, 1e-12);
    EXPECT_NEAR(f.y - f0.y, -w * mag * other.y / d, 1e-12);
  }

  // A wall point 0.4 m to the side: U0/R exp(-d/R); at 0.2 m add the contact push k (r - d) / m,
  // which takes the total over max_acceleration: then it is scaled down to the cap, direction kept.
  for (const double d : {0.4, 0.2}) {
    sf::SocialForceModel m(prm);
    m.addPerson(walker(start, {{10, 0}}, 1.0), rng);
    const sf::ObstacleQuery wall = [d](const Vec2& p, double, std::vector<Vec2>& out) { out.push_back({p.x, p.y + d}); };
    const Vec2 f0 = m.force(0, kNoRobot, kNoObstacles);
    double push = prm.wall_repulsion_strength / prm.wall_repulsion_range * std::exp(-d / prm.wall_repulsion_range);
    if (d < prm.person_radius) push += prm.body_contact_stiffness / prm.person_mass * (prm.person_radius - d);
    const Vec2 total{f0.x, f0.y - push};
    const double scale = std::min(1.0, prm.max_acceleration / std::hypot(total.x, total.y));
    if (d < prm.person_radius) {
      EXPECT_LT(scale, 1.0);
    }
    const Vec2 f = m.force(0, kNoRobot, wall);
    EXPECT_NEAR(f.x, scale * total.x, 1e-12);
    EXPECT_NEAR(f.y, scale * total.y, 1e-12);
  }

  // Anticipation (step_time): an agent coming at the walker repels far more than one standing at
  // the same spot, and pushes it away from its path. Shown with the robot, whose velocity is set.
  sf::SocialForceModel m(prm);
  m.addPerson(walker(start, {{10, 0}}, 1.0), rng);
  const Vec2 f0 = m.force(0, kNoRobot, kNoObstacles);
  const sf::RobotAgent still{true, {3, 0.4}, {0, 0}};
  const sf::RobotAgent coming{true, {3, 0.4}, {-1.3, 0}};
  const Vec2 f_still = m.force(0, still, kNoObstacles);
  const Vec2 f_coming = m.force(0, coming, kNoObstacles);
  const double push_still = std::hypot(f_still.x - f0.x, f_still.y - f0.y);
  const double push_coming = std::hypot(f_coming.x - f0.x, f_coming.y - f0.y);
  EXPECT_GT(push_coming, 10.0 * push_still);
  EXPECT_LT(f_coming.y, -1.0);
}

// Robustness: overlapping bodies separate smoothly; dense crowds stay finite at every dt.
TEST(SocialForce, OverlappingPeopleSeparateWithoutExploding) {
  for (double dt : {0.005, 0.05, 0.1}) {
    std::mt19937_64 rng(14);
    sf::SocialForceModel m;
    // Three bodies on top of each other, walking side by side: contact must spread them.
    m.addPerson(walker({0, 0}, {{0, 3}}, 1.0), rng);
    m.addPerson(walker({0.1, 0}, {{0.1, 3}}, 1.0), rng);
    m.addPerson(walker({0.1, 0}, {{0.1, 3}}, 1.0), rng);  // exactly on top of the previous one
    for (double t = 0.0; t < 2.0; t += dt) {
      const auto before = m.people();
      m.step(dt, kNoRobot, kNoObstacles);
      for (size_t i = 0; i < before.size(); ++i) {
        const sf::Person& p = m.people()[i];
        ASSERT_TRUE(std::isfinite(p.position.x) && std::isfinite(p.position.y));
        ASSERT_LE(speed(p.velocity), m.params().max_speed_factor * p.desired_speed + 1e-12);
        ASSERT_LE(dist(p.position, before[i].position), speed(p.velocity) * dt + 1e-12);
      }
    }
    const auto& ps = m.people();
    for (size_t i = 0; i < ps.size(); ++i)
      for (size_t j = i + 1; j < ps.size(); ++j)
        EXPECT_GT(dist(ps[i].position, ps[j].position), 2.0 * m.params().person_radius - 0.05) << "dt " << dt;
  }
}

TEST(SocialForce, DenseCrowdStaysFiniteAndUnderTheSpeedCap) {
  for (double dt : {0.005, 0.1}) {
    std::mt19937_64 rng(15);
    sf::SocialForceModel m;
    for (int k = 0; k < 30; ++k) {  // a 6 x 5 block packed at 0.45 m, everyone heading across
      const Vec2 a{0.45 * (k % 6), 0.45 * (k / 6)};
      m.addPerson(walker(a, {{4.0 - a.x, 3.0 - a.y}, a}, 0.0, true), rng);
    }
    const auto walls = segmentWalls({{{-20, -1}, {20, -1}}, {{-20, 3.5}, {20, 3.5}}});
    for (double t = 0.0; t < 10.0; t += dt) {
      m.step(dt, sf::RobotAgent{true, {1.5, 1.0}, {0.3, 0.1}}, walls);
      for (const auto& p : m.people()) {
        ASSERT_TRUE(std::isfinite(p.position.x) && std::isfinite(p.velocity.x));
        ASSERT_LE(speed(p.velocity), m.params().max_speed_factor * p.desired_speed + 1e-12);
        ASSERT_GT(p.position.y, -1.0) << p.position.x << " t " << t << " id " << p.id;
        ASSERT_LT(p.position.y, 3.5) << p.position.x << " t " << t << " id " << p.id << " dt " << dt;
      }
    }
  }
}

// ------------------------------------------------------------------ scripted, moving goals, absence

namespace {
sf::PersonConfig moving(sf::Motion motion, Vec2 start) {
  sf::PersonConfig c;
  c.start = start;
  c.motion = motion;
  return c;
}
}  // namespace

// A MovingGoal person follows a goal walking at 1.2 m/s along x, a little behind it, and
// draws nothing from the RNG; with the robot standing on the goal's line it keeps clear of
// the robot's body and then catches up with the goal again.
TEST(SocialForce, MovingGoalFollowsItsGoalAndMakesWayForTheRobot) {
  for (bool robot_there : {false, true}) {
    SCOPED_TRACE(testing::Message() << "robot " << robot_there);
    std::mt19937_64 rng(3);
    const std::mt19937_64 untouched = rng;
    sf::SocialForceModel m;
    m.addPerson(moving(sf::Motion::MovingGoal, {0, 0}), rng);
    EXPECT_TRUE(rng == untouched);
    const sf::RobotAgent robot{robot_there, {6, 0}, {0, 0}};
    double min_robot = std::numeric_limits<double>::infinity();
    double max_lag_late = 0.0;
    for (int k = 0; k < 240; ++k) {  // 12 s
      const double t_end = (k + 1) * kDt;
      m.setMovingGoal(0, {1.2 * t_end, 0.0}, {1.2, 0.0});
      m.step(kDt, robot, kNoObstacles);
      const sf::Person& p = m.people()[0];
      min_robot = std::min(min_robot, dist(p.position, robot.position));
      if (t_end > 10.0) max_lag_late = std::max(max_lag_late, dist(p.position, {1.2 * t_end, 0.0}));
      ASSERT_LE(speed(p.velocity), m.params().moving_goal_max_speed + 1e-9);
    }
    EXPECT_LT(max_lag_late, 0.2);
    if (robot_there) {
      EXPECT_GT(min_robot, m.params().person_radius + m.params().robot_radius);
    } else {
      EXPECT_LT(min_robot, 0.1);  // nothing in the way: right over the robot's spot
    }
  }
}

// A Scripted person is moved only by setState; others walk round it. An absent person
// neither moves nor pushes anyone, and is not pushed.
TEST(SocialForce, ScriptedAndAbsentPeople) {
  std::mt19937_64 rng(4);
  sf::SocialForceModel m;
  m.addPerson(moving(sf::Motion::Scripted, {6, 0}), rng);
  m.addPerson(walker({0, 0}, {{12, 0}}, 1.2), rng);
  m.addPerson(walker({0, 5}, {{12, 5}}, 1.2), rng);
  m.addPerson(standing({6, 5}), rng);
  m.setPresent(3, false);
  double min_scripted = std::numeric_limits<double>::infinity();
  double max_off_line = 0.0;
  for (int k = 0; k < 300 && !(m.people()[1].finished && m.people()[2].finished); ++k) {
    m.step(kDt, kNoRobot, kNoObstacles);
    EXPECT_EQ(m.people()[0].position.x, 6.0);
    EXPECT_EQ(m.force(0, kNoRobot, kNoObstacles).x, 0.0);
    min_scripted = std::min(min_scripted, dist(m.people()[1].position, {6, 0}));
    max_off_line = std::max(max_off_line, std::abs(m.people()[2].position.y - 5.0));
  }
  EXPECT_TRUE(m.people()[1].finished && m.people()[2].finished);
  EXPECT_GT(min_scripted, 2.0 * m.params().person_radius);  // walked round the scripted one
  EXPECT_LT(max_off_line, 1e-6);                              // walked through the absent one
  EXPECT_EQ(m.people()[3].position.x, 6.0);
  m.setState(0, {7, 1}, {0.5, 0});
  EXPECT_EQ(m.people()[0].position.x, 7.0);
  EXPECT_EQ(m.people()[0].velocity.x, 0.5);
  EXPECT_EQ(m.people()[0].yaw, 0.0);
  // Leaving zeroes the velocity.
  m.setPresent(0, false);
  EXPECT_EQ(m.people()[0].velocity.x, 0.0);
  EXPECT_FALSE(m.people()[0].present);
}

TEST(SocialForce, MovingGoalBadInput) {
  std::mt19937_64 rng(5);
  sf::SocialForceModel m;
  m.addPerson(moving(sf::Motion::MovingGoal, {0, 0}), rng);
  m.addPerson(walker({0, 0}, {{1, 0}}), rng);
  EXPECT_THROW(m.setMovingGoal(0, {std::nan(""), 0}, {0, 0}), sf::ConfigError);
  EXPECT_THROW(m.setMovingGoal(1, {1, 0}, {0, 0}), sf::ConfigError);  // a walker has waypoints, no moving goal
  EXPECT_THROW(m.setMovingGoal(2, {1, 0}, {0, 0}), std::out_of_range);
  EXPECT_THROW(m.setState(0, {0, 0}, {std::numeric_limits<double>::infinity(), 0}), sf::ConfigError);
  sf::PersonConfig bad = moving(sf::Motion::Scripted, {0, 0});
  bad.waypoints = {{1, 1}};
  EXPECT_THROW(m.addPerson(bad, rng), sf::ConfigError);
  sf::Params p;
  p.moving_goal_time = 0.0;
  EXPECT_THROW(sf::SocialForceModel{p}, sf::ConfigError);
}
