// Tests of the Nav. Stack baseline core: the proxemic layer, the obstacle layer's marking
// and clearing, inflation, the footprint check, and the DWA controller in closed loop
// (a unicycle under the acceleration limits, a ray-cast lidar, people at constant velocity).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

#include "dln/navstack/costmap.hpp"
#include "dln/navstack/dwa.hpp"

using namespace dln;
using namespace dln::navstack;

namespace {

constexpr double kRes = 0.05;

// A free room of w x h metres with 0.1 m walls around it, origin (0, 0).
planning::OccupancyGrid room(double w, double h) {
  planning::OccupancyGrid g;
  g.width = static_cast<int>(std::lround(w / kRes));
  g.height = static_cast<int>(std::lround(h / kRes));
  g.resolution = kRes;
  g.data.assign(static_cast<size_t>(g.width) * g.height, 0);
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x)
      if (x < 2 || y < 2 || x >= g.width - 2 || y >= g.height - 2) g.data[static_cast<size_t>(y) * g.width + x] = 100;
  return g;
}

planning::OccupancyGrid freeMap(double w, double h) {
  planning::OccupancyGrid g = room(w, h);
  std::fill(g.data.begin(), g.data.end(), 0);
  return g;
}

// Fills the axis-aligned box [x0, x1] x [y0, y1] (m) with obstacle cells.
void addBox(planning::OccupancyGrid& g, double x0, double y0, double x1, double y1) {
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) {
      const double cx = (x + 0.5) * kRes, cy = (y + 0.5) * kRes;
      if (cx >= x0 && cx <= x1 && cy >= y0 && cy <= y1) g.data[static_cast<size_t>(y) * g.width + x] = 100;
    }
}

bool occupiedAt(const planning::OccupancyGrid& g, double x, double y) {
  const int cx = static_cast<int>(std::floor(x / kRes)), cy = static_cast<int>(std::floor(y / kRes));
  if (cx < 0 || cy < 0 || cx >= g.width || cy >= g.height) return true;
  return g.data[static_cast<size_t>(cy) * g.width + cx] >= 65;
}

// Distance from (x, y) to the nearest obstacle cell (its square), brute force.
double wallDistance(const planning::OccupancyGrid& g, double x, double y) {
  double best = INFINITY;
  for (int cy = 0; cy < g.height; ++cy)
    for (int cx = 0; cx < g.width; ++cx) {
      if (g.data[static_cast<size_t>(cy) * g.width + cx] < 65) continue;
      const double dx = std::max({cx * kRes - x, 0.0, x - (cx + 1) * kRes});
      const double dy = std::max({cy * kRes - y, 0.0, y - (cy + 1) * kRes});
      best = std::min(best, std::hypot(dx, dy));
    }
  return best;
}

LaserScan scanTemplate() {
  LaserScan s;
  s.angle_min = -2.35619449019234;
  s.angle_increment = 4.71238898038469 / 1079.0;
  s.range_min = 0.05;
  s.range_max = 25.0;
  s.ranges.assign(1080, INFINITY);
  return s;
}

// The world for the simulated lidar: the grid plus a Chebyshev distance transform (cells) for
// sphere tracing (Euclidean distance to an occupied cell >= (chebyshev - 1) cells).
struct RayWorld {
  const planning::OccupancyGrid* grid;
  std::vector<int> cheb;
  explicit RayWorld(const planning::OccupancyGrid& g) : grid(&g), cheb(g.data.size()) {
    const int w = g.width, h = g.height, big = 1 << 20;
    for (size_t i = 0; i < cheb.size(); ++i) cheb[i] = g.data[i] >= 65 ? 0 : big;
    auto at = [&](int x, int y) -> int& { return cheb[static_cast<size_t>(y) * w + x]; };
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        for (const auto& [dx, dy] : {std::pair{-1, 0}, {-1, -1}, {0, -1}, {1, -1}})
          if (x + dx >= 0 && x + dx < w && y + dy >= 0) at(x, y) = std::min(at(x, y), at(x + dx, y + dy) + 1);
    for (int y = h - 1; y >= 0; --y)
      for (int x = w - 1; x >= 0; --x)
        for (const auto& [dx, dy] : {std::pair{1, 0}, {1, 1}, {0, 1}, {-1, 1}})
          if (x + dx >= 0 && x + dx < w && y + dy < h) at(x, y) = std::min(at(x, y), at(x + dx, y + dy) + 1);
  }
  // free distance lower bound at (x, y), m; 0 in an occupied cell or outside
  double clearance(double x, double y) const {
    const int cx = static_cast<int>(std::floor(x / kRes)), cy = static_cast<int>(std::floor(y / kRes));
    if (cx < 0 || cy < 0 || cx >= grid->width || cy >= grid->height) return 0.0;
    const int c = cheb[static_cast<size_t>(cy) * grid->width + cx];
    return c == 0 ? 0.0 : (c - 1) * kRes;
  }
};

// A 1080-beam 270 deg scan ray-cast against the world and people (circles of 0.25 m), to 8 m.
LaserScan castScan(const RayWorld& world, const Pose2& laser, const std::vector<Person>& people) {
  LaserScan scan = scanTemplate();
  for (size_t i = 0; i < scan.ranges.size(); ++i) {
    const double a = laser.yaw + scan.angle_min + i * scan.angle_increment;
    const double c = std::cos(a), s = std::sin(a);
    double r = INFINITY;
    for (const Person& p : people) {
      const double dx = p.x - laser.x, dy = p.y - laser.y;
      const double b = dx * c + dy * s, disc = b * b - (dx * dx + dy * dy - 0.0625);
      if (disc >= 0.0 && b - std::sqrt(disc) > 0.0) r = std::min(r, b - std::sqrt(disc));
    }
    for (double t = 0.0; t < std::min(r, 8.0);) {
      const double x = laser.x + t * c, y = laser.y + t * s;
      if (occupiedAt(*world.grid, x, y)) {
        r = t;
        break;
      }
      t += std::max(0.01, world.clearance(x, y));
    }
    scan.ranges[i] = static_cast<float>(r);
  }
  return scan;
}

LaserScan castScan(const planning::OccupancyGrid& world, const Pose2& laser, const std::vector<Person>& people) {
  return castScan(RayWorld(world), laser, people);
}

Pose2 laserOf(const Pose2& robot) {
  return {robot.x + 0.25 * std::cos(robot.yaw), robot.y + 0.25 * std::sin(robot.yaw), robot.yaw};
}

std::vector<planning::Point> straightPath(planning::Point a, planning::Point b) {
  std::vector<planning::Point> p;
  const double len = std::hypot(b.x - a.x, b.y - a.y);
  const int n = std::max(1, static_cast<int>(std::ceil(len / 0.05)));
  for (int i = 0; i <= n; ++i) p.push_back({a.x + (b.x - a.x) * i / n, a.y + (b.y - a.y) * i / n});
  return p;
}

// Closed loop: costmap from `static_map`, lidar from `world`, unicycle with the sim's limits.
struct Loop {
  planning::OccupancyGrid static_map, world;
  CostmapConfig cm_config;
  DwaConfig dwa_config;
  Pose2 robot;
  double v = 0.0, w = 0.0;
  std::vector<Person> people;
  std::vector<planning::Point> path;

  // results
  int ticks = 0;
  bool reached = false;
  double min_person_distance = INFINITY;
  double min_wall_distance = INFINITY;  // robot centre to world obstacles (if track_walls)
  bool footprint_hit = false;           // the true footprint overlapped a world obstacle
  std::vector<Command> commands;
  bool track_walls = false;
  bool keep_commands = false;
  int replans = 0;
  int relieved_ticks = 0;               // commands with the social patience run out

  bool footprintHitsWorld() const {
    const double c = std::cos(robot.yaw), s = std::sin(robot.yaw);
    for (double a = -0.35; a <= 0.35001; a += 0.025)
      for (double b = -0.28; b <= 0.28001; b += 0.02)
        if (occupiedAt(world, robot.x + a * c - b * s, robot.y + a * s + b * c)) return true;
    return false;
  }

  void run(int max_ticks) {
    LayeredCostmap costmap(cm_config, static_map);
    DwaPlanner dwa(dwa_config);
    const RayWorld ray_world(world);
    for (ticks = 0; ticks < max_ticks; ++ticks) {
      for (const Person& p : people)
        min_person_distance = std::min(min_person_distance, std::hypot(p.x - robot.x, p.y - robot.y));
      if (track_walls) min_wall_distance = std::min(min_wall_distance, wallDistance(world, robot.x, robot.y));
      footprint_hit = footprint_hit || footprintHitsWorld();
      const Pose2 laser = laserOf(robot);
      costmap.update(robot, laser, castScan(ray_world, laser, people), people);
      Command cmd = dwa.compute(robot, v, w, path, costmap, people);
      if (std::getenv("DLN_NAVSTACK_DEBUG"))
        std::printf("t %4d robot %6.2f %6.2f %6.2f v %5.2f w %5.2f | cmd %5.2f %5.2f mode %d valid %3d score %.3f%s | person %s\n",
                    ticks, robot.x, robot.y, robot.yaw, v, w, cmd.v, cmd.w, static_cast<int>(cmd.mode), cmd.valid,
                    cmd.score, cmd.replanned ? " REPLAN" : "",
                    people.empty() ? "-" : (std::to_string(people[0].x) + " " + std::to_string(people[0].y) + " d " +
                                            std::to_string(std::hypot(people[0].x - robot.x, people[0].y - robot.y))).c_str());
      if (cmd.goal_reached) {
        reached = true;
        break;
      }
      // the sim ramps the velocity reference at its acceleration limits
      v += std::clamp(std::clamp(cmd.v, -0.6, 0.6) - v, -0.1, 0.1);
      w += std::clamp(std::clamp(cmd.w, -1.2, 1.2) - w, -0.25, 0.25);
      robot.x += v * 0.1 * std::cos(robot.yaw + 0.05 * w);
      robot.y += v * 0.1 * std::sin(robot.yaw + 0.05 * w);
      robot.yaw += w * 0.1;
      relieved_ticks += cmd.social_relieved;
      for (Person& p : people) {
        p.x += p.vx * 0.1;
        p.y += p.vy * 0.1;
      }
      if (keep_commands) commands.push_back(std::move(cmd));
    }
    replans = dwa.replans();
  }
};

double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }

}  // namespace

// ---------------------------------------------------------------------------------------
// proxemic layer

TEST(Proxemic, ValuesAtKnownPoints) {
  SocialConfig cfg;  // A 77, sigmas 0.6, velocity_factor 2, cutoff 2
  const Person standing{2.0, 3.0, 0.0, 0.0};
  EXPECT_NEAR(proxemicCost(cfg, standing, 2.0, 3.0), cfg.amplitude, 1e-9);
  EXPECT_NEAR(proxemicCost(cfg, standing, 2.0, 3.0 + cfg.sigma_side), cfg.amplitude * std::exp(-0.5), 1e-9);
  EXPECT_NEAR(proxemicCost(cfg, standing, 2.0, 3.0 - 2 * cfg.sigma_side), cfg.amplitude * std::exp(-2.0), 1e-9);
  // standing: front == back, isotropic with the default (equal) sigmas
  EXPECT_NEAR(proxemicCost(cfg, standing, 2.7, 3.0), proxemicCost(cfg, standing, 1.3, 3.0), 1e-12);
  EXPECT_NEAR(proxemicCost(cfg, standing, 2.7, 3.0), proxemicCost(cfg, standing, 2.0, 3.7), 1e-12);
  // far away: 0 (below the cutoff)
  EXPECT_EQ(proxemicCost(cfg, standing, 6.0, 3.0), 0.0);
  EXPECT_EQ(proxemicCost(cfg, standing, 2.0, 3.0 + 3.0 * cfg.sigma_side), 0.0);  // 3 sigma: 77 e^-4.5 = 0.86 < 2
  EXPECT_GT(proxemicCost(cfg, standing, 2.0, 3.0 + 2.5 * cfg.sigma_side), cfg.cutoff);  // 2.5 sigma: 3.4

  // walking along +y at 1.2 m/s: front sigma 0.5 * (1 + 1.2) = 1.1 m
  const Person walking{0.0, 0.0, 0.0, 1.2};
  const double sf = cfg.sigma_front * (1.0 + cfg.velocity_factor * 1.2);
  EXPECT_NEAR(proxemicCost(cfg, walking, 0.0, sf), cfg.amplitude * std::exp(-0.5), 1e-9);
  EXPECT_NEAR(proxemicCost(cfg, walking, 0.0, -cfg.sigma_rear), cfg.amplitude * std::exp(-0.5), 1e-9);
  EXPECT_NEAR(proxemicCost(cfg, walking, cfg.sigma_side, 0.0), cfg.amplitude * std::exp(-0.5), 1e-9);
  for (double d : {0.3, 0.6, 1.0, 1.4}) {
    EXPECT_GT(proxemicCost(cfg, walking, 0.0, d), proxemicCost(cfg, walking, 0.0, -d)) << d;
    EXPECT_NEAR(proxemicCost(cfg, walking, d, 0.0), proxemicCost(cfg, walking, -d, 0.0), 1e-12) << d;
  }
  // max over people
  const std::vector<Person> two{standing, walking};
  EXPECT_NEAR(socialCost(cfg, two, 0.0, 0.5), proxemicCost(cfg, walking, 0.0, 0.5), 1e-12);
  EXPECT_NEAR(socialCost(cfg, two, 2.0, 3.0), cfg.amplitude, 1e-9);
}

TEST(Proxemic, ConfigurableRearAndFrontSigmas) {
  SocialConfig cfg;
  cfg.sigma_rear = 0.3;
  cfg.sigma_front = 0.8;
  cfg.velocity_factor = 0.0;
  const Person standing{0.0, 0.0, 0.0, 0.0};  // faces +x by convention
  EXPECT_NEAR(proxemicCost(cfg, standing, 0.8, 0.0), cfg.amplitude * std::exp(-0.5), 1e-9);
  EXPECT_NEAR(proxemicCost(cfg, standing, -0.3, 0.0), cfg.amplitude * std::exp(-0.5), 1e-9);
}

TEST(Proxemic, LookupTableModelMatchesExactDefinition) {
  SocialConfig cfg;
  const ProxemicModel model(cfg);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-4.0, 4.0), sp(-1.5, 1.5);
  for (int k = 0; k < 2000; ++k) {
    const Person p{u(rng) * 0.2, u(rng) * 0.2, sp(rng), sp(rng)};
    const auto prep = model.prepare(p);
    const double x = u(rng), y = u(rng);
    EXPECT_NEAR(model.eval(prep, x, y), proxemicCost(cfg, p, x, y), 2e-3);
  }
  // prediction: the Gaussian moves with the person
  const Person p{1.0, 1.0, 0.5, -0.2};
  const auto at2 = model.prepare(p, 2.0);
  EXPECT_NEAR(model.eval(at2, 2.0, 0.6), cfg.amplitude, 1e-6);
}

TEST(Proxemic, RasterisedIntoTheWindowAndCombined) {
  const auto map = freeMap(12.0, 12.0);
  LayeredCostmap cm(CostmapConfig{}, map);
  const Pose2 robot{6.0, 6.0, 0.0};
  const std::vector<Person> people{{7.025, 6.525, 0.0, 1.0}};  // on a cell centre
  cm.update(robot, laserOf(robot), LaserScan{}, people);
  EXPECT_EQ(cm.socialCostAt(7.01, 6.51), 77);
  for (double x = 4.0; x < 10.0; x += 0.13)
    for (double y = 2.0; y < 11.0; y += 0.17) {
      // the raster holds the exact cost at the cell's centre, rounded
      const double cx = cm.windowOriginX() + (std::floor((x - cm.windowOriginX()) / kRes) + 0.5) * kRes;
      const double cy = cm.windowOriginY() + (std::floor((y - cm.windowOriginY()) / kRes) + 0.5) * kRes;
      EXPECT_NEAR(cm.socialCostAt(x, y), cm.socialCost(cx, cy, people), 0.51) << x << " " << y;
      EXPECT_EQ(cm.cost(x, y), std::max(cm.socialCostAt(x, y), cm.inflationCost(x, y)));
    }
  // the snapshot is stretched in front (+y) of the walking person
  EXPECT_GT(cm.socialCostAt(7.0, 7.3), cm.socialCostAt(7.0, 5.7));
  // without people the layer is empty again
  cm.update(robot, laserOf(robot), LaserScan{}, {});
  EXPECT_EQ(cm.socialCostAt(7.0, 6.5), 0);
}

// ---------------------------------------------------------------------------------------
// obstacle layer

namespace {
// One beam straight along +x from a laser at (1.025, 5.025) (a cell centre).
LaserScan oneBeam(float range) {
  LaserScan s;
  s.angle_min = 0.0;
  s.angle_increment = 0.01;
  s.range_min = 0.05;
  s.range_max = 25.0;
  s.ranges = {range};
  return s;
}
}  // namespace

TEST(ObstacleLayer, BeamMarksItsHitAndClearsBeforeIt) {
  const auto map = freeMap(10.0, 10.0);
  LayeredCostmap cm(CostmapConfig{}, map);
  const Pose2 laser{1.025, 5.025, 0.0};
  const Pose2 robot{0.5, 5.025, 0.0};
  cm.update(robot, laser, oneBeam(3.0f), {});
  EXPECT_TRUE(cm.isMarked(4.03, 5.03));
  EXPECT_EQ(cm.inflationCost(4.03, 5.03), LayeredCostmap::kObstacle);
  EXPECT_NEAR(cm.obstacleDistance(3.03, 5.03), 1.0, 1e-9);
  for (double x = 1.1; x < 3.99; x += 0.05) EXPECT_FALSE(cm.isMarked(x, 5.03)) << x;
  // a later, shorter beam does not clear the old mark; a longer one through it does
  cm.update(robot, laser, oneBeam(2.0f), {});
  EXPECT_TRUE(cm.isMarked(4.03, 5.03));
  EXPECT_TRUE(cm.isMarked(3.03, 5.03));
  cm.update(robot, laser, oneBeam(4.0f), {});
  EXPECT_FALSE(cm.isMarked(4.03, 5.03));
  EXPECT_FALSE(cm.isMarked(3.03, 5.03));
  EXPECT_TRUE(cm.isMarked(5.03, 5.03));
  // +inf clears up to the raytrace range (6 m), but a mark beyond it stays
  cm.update(robot, laser, oneBeam(INFINITY), {});
  EXPECT_FALSE(cm.isMarked(5.03, 5.03));
  cm.update(robot, laser, oneBeam(6.5f), {});  // beyond obstacle_range (5 m): not marked
  EXPECT_FALSE(cm.isMarked(7.53, 5.03));
  cm.update(robot, laser, oneBeam(4.9f), {});
  EXPECT_TRUE(cm.isMarked(5.93, 5.03));
}

TEST(ObstacleLayer, InvalidBeamsChangeNothing) {
  const auto map = freeMap(10.0, 10.0);
  LayeredCostmap cm(CostmapConfig{}, map);
  const Pose2 laser{1.025, 5.025, 0.0}, robot{0.5, 5.025, 0.0};
  cm.update(robot, laser, oneBeam(3.0f), {});
  cm.update(robot, laser, oneBeam(2.0f), {});
  const auto before = cm.windowAsOccupancy(LayeredCostmap::Layer::Obstacles).data;
  for (float r : {NAN, -INFINITY, 0.0f, 0.04f, 0.049f}) {
    cm.update(robot, laser, oneBeam(r), {});
    EXPECT_EQ(cm.windowAsOccupancy(LayeredCostmap::Layer::Obstacles).data, before) << r;
  }
  EXPECT_TRUE(cm.isMarked(4.03, 5.03));
  EXPECT_TRUE(cm.isMarked(3.03, 5.03));
  // range_max (and beyond) means "no return": clears, does not mark
  LaserScan s = oneBeam(25.0f);
  cm.update(robot, laser, s, {});
  EXPECT_FALSE(cm.isMarked(4.03, 5.03));
  cm.reset();
  cm.update(robot, laser, oneBeam(3.0f), {});
  cm.reset();
  EXPECT_FALSE(cm.isMarked(4.03, 5.03));
}

TEST(ObstacleLayer, FullScanMarksABoxAndFootprintIsCleared) {
  const auto map = room(10.0, 10.0);
  auto world = map;
  addBox(world, 6.0, 4.5, 6.6, 5.5);
  LayeredCostmap cm(CostmapConfig{}, map);
  const Pose2 robot{4.0, 5.0, 0.0};
  cm.update(robot, laserOf(robot), castScan(world, laserOf(robot), {}), {});
  EXPECT_TRUE(cm.isLethal(6.0, 5.0));
  EXPECT_TRUE(cm.isMarked(6.01, 5.0));
  EXPECT_FALSE(cm.isMarked(5.5, 5.0));
  EXPECT_FALSE(cm.isMarked(6.3, 5.0));  // inside the box: never hit
  EXPECT_GT(cm.inflationCost(5.3, 5.0), 0);
  EXPECT_EQ(cm.inflationCost(4.0, 5.0), 0);
  // the robot drives onto the (now removed) box: footprint clearing drops the marks under it
  const Pose2 on_box{6.2, 5.0, 0.0};
  cm.update(on_box, laserOf(on_box), castScan(map, laserOf(on_box), {}), {});
  EXPECT_FALSE(cm.isMarked(6.01, 5.0));
}

// ---------------------------------------------------------------------------------------
// inflation, distance field, footprint

TEST(Inflation, LethalWithinRadiusDecayingBeyond) {
  auto map = freeMap(10.0, 10.0);
  addBox(map, 5.0, 0.0, 5.04, 10.0);  // one column of cells at x in [5.0, 5.05)
  CostmapConfig cfg;
  LayeredCostmap cm(cfg, map);
  const Pose2 robot{3.0, 5.0, 0.0};
  cm.update(robot, laserOf(robot), LaserScan{}, {});
  EXPECT_EQ(cm.inflationCost(5.025, 5.0), LayeredCostmap::kObstacle);
  int last = 255;
  for (int k = 1; k <= 24; ++k) {  // cell centres k cells left of the wall
    const double x = 5.025 - k * kRes, d = k * kRes;
    const int c = cm.inflationCost(x, 5.0);
    if (d < cfg.lethal_radius - 1e-9) {
      EXPECT_EQ(c, LayeredCostmap::kLethal) << d;
      EXPECT_TRUE(cm.isLethal(x, 5.0));
    } else if (d <= cfg.inflation_radius + 1e-9) {
      EXPECT_EQ(c, std::lround(252.0 * std::exp(-cfg.cost_scaling * (d - cfg.lethal_radius)))) << d;
      EXPECT_FALSE(cm.isLethal(x, 5.0));
    } else {
      EXPECT_EQ(c, 0) << d;
    }
    EXPECT_LE(c, last);
    last = c;
  }
  EXPECT_EQ(cm.inflationCost(5.025 - 0.5, 5.0), 196);  // 252 e^-0.25
  const auto occ = cm.windowAsOccupancy();
  EXPECT_EQ(occ.width, 200);
  EXPECT_EQ(occ.height, 200);
  const int i = static_cast<int>((5.025 - occ.origin_x) / kRes), j = static_cast<int>((5.0 - occ.origin_y) / kRes);
  EXPECT_EQ(occ.data[static_cast<size_t>(j) * occ.width + i], 100);
  EXPECT_EQ(occ.data[static_cast<size_t>(j) * occ.width + i - 3], 99);
  EXPECT_EQ(occ.data[static_cast<size_t>(j) * occ.width + i - 30], 0);
}

TEST(Inflation, DistanceFieldMatchesBruteForce) {
  auto map = freeMap(8.0, 8.0);
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> cell(0, 159);
  for (int k = 0; k < 40; ++k) map.data[static_cast<size_t>(cell(rng)) * map.width + cell(rng)] = 100;
  CostmapConfig cfg;
  cfg.window_width = 6.0;
  cfg.window_height = 5.0;
  LayeredCostmap cm(cfg, map);
  const Pose2 robot{4.1, 3.7, 0.0};
  cm.update(robot, laserOf(robot), LaserScan{}, {});
  EXPECT_NEAR(cm.maxDistance(), 1.1, 1e-9);
  int checked = 0, near = 0;
  for (int j = 0; j < cm.windowHeight(); j += 3)
    for (int i = 0; i < cm.windowWidth(); i += 3) {
      const double x = cm.windowOriginX() + (i + 0.5) * kRes, y = cm.windowOriginY() + (j + 0.5) * kRes;
      double best = INFINITY;
      for (int cy = 0; cy < map.height; ++cy)
        for (int cx = 0; cx < map.width; ++cx) {
          if (map.data[static_cast<size_t>(cy) * map.width + cx] < 65) continue;
          const double ox = (cx + 0.5) * kRes, oy = (cy + 0.5) * kRes;
          if (ox < cm.windowOriginX() || oy < cm.windowOriginY() || ox > cm.windowOriginX() + 6.0 ||
              oy > cm.windowOriginY() + 5.0)
            continue;  // only obstacles inside the window count
          best = std::min(best, std::hypot(ox - x, oy - y));
        }
      if (best <= cm.maxDistance()) ++near;
      if (best <= cm.maxDistance()) {
        ASSERT_NEAR(cm.obstacleDistance(x, y), best, 1e-4) << i << " " << j;
      } else {
        ASSERT_GT(cm.obstacleDistance(x, y), cm.maxDistance()) << i << " " << j;
      }
      ++checked;
    }
  EXPECT_GT(near, checked / 2);
}

TEST(Footprint, RectangleCheckIsExactUpToACell) {
  auto map = freeMap(8.0, 8.0);
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> cell(20, 139);
  std::vector<std::pair<double, double>> obstacles;
  for (int k = 0; k < 25; ++k) {
    const int cx = cell(rng), cy = cell(rng);
    map.data[static_cast<size_t>(cy) * map.width + cx] = 100;
    obstacles.push_back({(cx + 0.5) * kRes, (cy + 0.5) * kRes});
  }
  LayeredCostmap cm(CostmapConfig{}, map);
  const Pose2 robot{4.0, 4.0, 0.0};
  cm.update(robot, laserOf(robot), LaserScan{}, {});
  Footprint fp;  // 0.70 x 0.56, padding 0.04
  std::uniform_real_distribution<double> pos(2.0, 6.0), yaw(-M_PI, M_PI);
  int hits = 0, frees = 0;
  for (int k = 0; k < 3000; ++k) {
    const Pose2 p{pos(rng), pos(rng), yaw(rng)};
    const double c = std::cos(p.yaw), s = std::sin(p.yaw);
    // signed "outside distance" of the nearest obstacle centre from the unpadded rectangle
    double inside_margin = INFINITY;  // how far outside the rectangle the closest obstacle is (<0: inside)
    for (const auto& o : obstacles) {
      const double dx = o.first - p.x, dy = o.second - p.y;
      const double a = std::abs(dx * c + dy * s) - 0.35, b = std::abs(-dx * s + dy * c) - 0.28;
      const double out = (a > 0 || b > 0) ? std::hypot(std::max(a, 0.0), std::max(b, 0.0)) : std::max(a, b);
      inside_margin = std::min(inside_margin, out);
    }
    const bool collides = cm.footprintInCollision(p, fp);
    if (inside_margin <= fp.padding) {
      EXPECT_TRUE(collides) << "obstacle inside the padded footprint missed";
      ++hits;
    }
    if (inside_margin > fp.padding + 2.0 * kRes) {
      EXPECT_FALSE(collides) << "free pose reported in collision, margin " << inside_margin;
      ++frees;
    }
  }
  EXPECT_GT(hits, 50);
  EXPECT_GT(frees, 1000);
}

TEST(Costmap, BadConfigAndInputsThrowTypedErrors) {
  const auto map = freeMap(5.0, 5.0);
  CostmapConfig bad;
  bad.inflation_radius = 0.2;  // < lethal_radius
  EXPECT_THROW(LayeredCostmap(bad, map), ConfigError);
  bad = CostmapConfig{};
  bad.window_width = -1.0;
  EXPECT_THROW(LayeredCostmap(bad, map), ConfigError);
  bad = CostmapConfig{};
  bad.social.sigma_side = 0.0;
  EXPECT_THROW(LayeredCostmap(bad, map), ConfigError);
  bad = CostmapConfig{};
  bad.social.cutoff = 100.0;
  EXPECT_THROW(LayeredCostmap(bad, map), ConfigError);
  auto broken = map;
  broken.data.pop_back();
  EXPECT_THROW(LayeredCostmap(CostmapConfig{}, broken), InputError);
  LayeredCostmap cm(CostmapConfig{}, map);
  LaserScan s = oneBeam(1.0f);
  s.angle_increment = NAN;
  EXPECT_THROW(cm.update({2, 2, 0}, {2, 2, 0}, s, {}), InputError);
  DwaConfig dbad;
  dbad.min_v = 1.0;
  EXPECT_THROW(DwaPlanner{dbad}, ConfigError);
  dbad = DwaConfig{};
  dbad.sim_step = 0.0;
  EXPECT_THROW(DwaPlanner{dbad}, ConfigError);
  dbad = DwaConfig{};
  dbad.v_samples = 0;
  EXPECT_THROW(DwaPlanner{dbad}, ConfigError);
  dbad = DwaConfig{};
  dbad.progress_timeout = -1.0;
  EXPECT_THROW(DwaPlanner{dbad}, ConfigError);
  dbad = DwaConfig{};
  dbad.person_reject_time = NAN;
  EXPECT_THROW(DwaPlanner{dbad}, ConfigError);
  EXPECT_NO_THROW(DwaPlanner{DwaConfig::expert()});
}

// ---------------------------------------------------------------------------------------
// DWA controller

TEST(Dwa, StopsBeforeAWallWithTheGoalBehindIt) {
  for (const auto model : {FootprintModel::Rectangle, FootprintModel::Circle}) {
    Loop loop;
    loop.static_map = room(12.0, 10.0);
    loop.world = loop.static_map;
    addBox(loop.world, 6.0, 0.0, 6.2, 10.0);  // a wall across the room, unknown to the map
    loop.dwa_config.footprint_model = model;
    loop.robot = {2.0, 5.0, 0.0};
    loop.v = 0.5;  // already driving toward it
    loop.path = straightPath({2.0, 5.0}, {9.0, 5.0});
    loop.track_walls = true;
    loop.run(100);
    EXPECT_FALSE(loop.reached);
    EXPECT_FALSE(loop.footprint_hit);
    EXPECT_GT(loop.min_wall_distance, 0.45) << "model " << static_cast<int>(model);
    EXPECT_GT(loop.robot.x, 4.0);  // it did drive up to the wall
  }
}

TEST(Dwa, TurnsTowardAGoalBehind) {
  const auto map = room(10.0, 10.0);
  LayeredCostmap cm(CostmapConfig{}, map);
  DwaPlanner dwa;
  Pose2 robot{5.0, 5.0, 0.0};
  // goal behind and to the left (heading error +150 deg)
  const planning::Point goal{5.0 + 3.0 * std::cos(2.618), 5.0 + 3.0 * std::sin(2.618)};
  const auto path = straightPath({5.0, 5.0}, goal);
  double v = 0.0, w = 0.0;
  double err = std::abs(wrap(std::atan2(goal.y - robot.y, goal.x - robot.x) - robot.yaw));
  const double err0 = err;
  for (int k = 0; k < 15; ++k) {
    cm.update(robot, laserOf(robot), castScan(map, laserOf(robot), {}), {});
    const Command cmd = dwa.compute(robot, v, w, path, cm, {});
    ASSERT_FALSE(cmd.recovery);
    if (k < 5) {
      EXPECT_GT(cmd.w, 0.0) << k;
    }
    v += std::clamp(cmd.v - v, -0.1, 0.1);
    w += std::clamp(cmd.w - w, -0.25, 0.25);
    robot.x += v * 0.1 * std::cos(robot.yaw + 0.05 * w);
    robot.y += v * 0.1 * std::sin(robot.yaw + 0.05 * w);
    robot.yaw += w * 0.1;
    const double e = std::abs(wrap(std::atan2(goal.y - robot.y, goal.x - robot.x) - robot.yaw));
    EXPECT_LE(e, err + 1e-9) << k;
    err = e;
  }
  EXPECT_LT(err, err0 - 1.0);
  // the mirror image turns the other way
  Pose2 r2{5.0, 5.0, 0.0};
  const planning::Point g2{5.0 + 3.0 * std::cos(-2.618), 5.0 + 3.0 * std::sin(-2.618)};
  DwaPlanner dwa2;
  cm.update(r2, laserOf(r2), castScan(map, laserOf(r2), {}), {});
  EXPECT_LT(dwa2.compute(r2, 0.0, 0.0, straightPath({5.0, 5.0}, g2), cm, {}).w, 0.0);
}

TEST(Dwa, ReachesAGoal8mAwayInAnEmptyRoom) {
  Loop loop;
  loop.static_map = room(12.0, 8.0);
  loop.world = loop.static_map;
  loop.robot = {2.0, 4.0, 0.3};
  loop.path = straightPath({2.0, 4.0}, {10.0, 4.0});
  loop.run(300);
  ASSERT_TRUE(loop.reached);
  EXPECT_LT(loop.ticks, 190);  // 8 m at 0.6 m/s is 13.3 s; allow for the start and the approach
  EXPECT_LT(std::hypot(loop.robot.x - 10.0, loop.robot.y - 4.0), 0.3 + 1e-9);
  EXPECT_FALSE(loop.footprint_hit);
}

TEST(Dwa, DrivesAroundABoxTheMapDoesNotKnow) {
  Loop loop;
  loop.static_map = room(14.0, 8.0);
  loop.world = loop.static_map;
  addBox(loop.world, 6.0, 3.6, 6.7, 4.3);  // 0.7 m box on the path
  loop.robot = {2.0, 4.0, 0.0};
  loop.path = straightPath({2.0, 4.0}, {11.0, 4.0});
  loop.run(400);
  EXPECT_TRUE(loop.reached);
  EXPECT_FALSE(loop.footprint_hit);
}

TEST(Dwa, ReplansAroundAWallTheMapDoesNotKnow) {
  // the static path runs straight through a wall; the way round (its far end) lies outside
  // the 10 m window, so only re-planning on the lidar's marks finds it
  Loop loop;
  loop.static_map = room(20.0, 16.0);
  loop.world = loop.static_map;
  addBox(loop.world, 10.0, 0.0, 10.2, 13.8);  // gap y 13.8 .. 15.9
  loop.robot = {5.0, 3.0, 0.0};
  loop.path = straightPath({5.0, 3.0}, {15.0, 3.0});
  loop.run(900);
  EXPECT_TRUE(loop.reached);
  EXPECT_GE(loop.replans, 1);
  EXPECT_FALSE(loop.footprint_hit);
  // without re-planning it stays on this side
  Loop stuck = loop;
  stuck.robot = {5.0, 3.0, 0.0};
  stuck.v = stuck.w = 0.0;
  stuck.reached = false;
  stuck.dwa_config.replan = false;
  stuck.run(300);
  EXPECT_FALSE(stuck.reached);
  EXPECT_LT(stuck.robot.x, 10.0);
}

TEST(Dwa, WithoutCutOffReplansItReplansOnlyInTheStuckRecovery) {
  // the wall of the test above: with replan_on_cut_off the DWA replans as soon as its
  // wavefront finds the local goal cut off; without, only a no-progress recovery replans
  Loop eager;
  eager.static_map = room(20.0, 16.0);
  eager.world = eager.static_map;
  addBox(eager.world, 10.0, 0.0, 10.2, 13.8);
  eager.robot = {5.0, 3.0, 0.0};
  eager.path = straightPath({5.0, 3.0}, {15.0, 3.0});
  eager.keep_commands = true;
  Loop patient = eager;
  patient.dwa_config.replan_on_cut_off = false;
  eager.run(300);
  patient.run(300);
  const auto firstReplan = [](const Loop& l) {
    for (size_t i = 0; i < l.commands.size(); ++i)
      if (l.commands[i].replanned) return static_cast<int>(i);
    return -1;
  };
  ASSERT_GE(firstReplan(eager), 0);
  for (const Command& c : patient.commands) {
    if (c.replanned) {
      EXPECT_TRUE(c.recovery) << "a replan outside the stuck recovery";
    }
  }
  const int patient_first = firstReplan(patient);
  EXPECT_TRUE(patient_first < 0 || patient_first > firstReplan(eager));
}

TEST(Dwa, GoesAroundAStandingPersonOnThePath) {
  Loop loop;
  loop.static_map = room(14.0, 8.0);
  loop.world = loop.static_map;
  loop.robot = {2.0, 4.0, 0.0};
  loop.path = straightPath({2.0, 4.0}, {12.0, 4.0});
  loop.people = {{7.0, 4.05, 0.0, 0.0}};
  loop.run(400);
  EXPECT_TRUE(loop.reached);
  EXPECT_GT(loop.min_person_distance, 1.0);
  EXPECT_LT(loop.ticks, 330);
}

TEST(ObstacleLayer, WalkingPeopleLeaveNoTrailStandingPeopleStayMarked) {
  const auto map = room(12.0, 10.0);
  CostmapConfig cfg;
  LayeredCostmap cm(cfg, map);
  const RayWorld world(map);
  const Pose2 robot{2.0, 5.0, 0.0};
  // a person walks across 3 m ahead, while another one stands 2.5 m ahead-left
  Person walker{5.0, 2.0, 0.0, 1.2};
  const Person stander{4.0, 6.5, 0.0, 0.0};
  bool walker_marked = false;
  for (int k = 0; k < 50; ++k) {
    const std::vector<Person> people{walker, stander};
    cm.update(robot, laserOf(robot), castScan(world, laserOf(robot), people), people);
    if (k == 10) walker_marked = cm.isMarked(walker.x - 0.24, walker.y) || cm.isMarked(walker.x - 0.2, walker.y);
    walker.y += 0.12;
  }
  EXPECT_TRUE(walker_marked);
  // the walker (now at y = 8) is the only thing near its old path
  for (double y = 2.0; y < 7.2; y += 0.05)
    for (double x = 4.6; x < 5.4; x += 0.05) EXPECT_FALSE(cm.isMarked(x, y)) << x << " " << y;
  int stander_marks = 0;
  for (double y = 6.15; y < 6.85; y += 0.05)
    for (double x = 3.65; x < 4.35; x += 0.05) stander_marks += cm.isMarked(x, y);
  EXPECT_GT(stander_marks, 5);
  // with the clearing off, the trail stays (in the shadow of the walker nothing clears it)
  CostmapConfig off = cfg;
  off.people_clearing_radius = 0.0;
  LayeredCostmap cm2(off, map);
  walker = {5.0, 2.0, 0.0, 1.2};
  for (int k = 0; k < 50; ++k) {
    const std::vector<Person> people{walker, stander};
    cm2.update(robot, laserOf(robot), castScan(world, laserOf(robot), people), people);
    walker.y += 0.12;
  }
  int trail = 0;
  for (double y = 2.0; y < 7.2; y += 0.05)
    for (double x = 4.6; x < 5.4; x += 0.05) trail += cm2.isMarked(x, y);
  EXPECT_GT(trail, 0);
}

namespace {
// A person crossing the robot's straight path (along +x at y = 6) at x = 5.5, `dir` = +1
// walking up (+y), -1 down, reaching the path `when` seconds after the start. The robot
// starts at rest and reaches x ~ 5.5 after ~6.5 s, so when = 6.5 is a collision course.
Loop crossing(const DwaConfig& config, double when, double dir, double speed = 1.2) {
  Loop loop;
  loop.static_map = room(16.0, 12.0);
  loop.world = loop.static_map;
  loop.dwa_config = config;
  loop.robot = {2.0, 6.0, 0.0};
  loop.path = straightPath({2.0, 6.0}, {14.0, 6.0});
  loop.people = {{5.5, 6.0 - dir * speed * when, 0.0, dir * speed}};
  loop.run(300);
  return loop;
}
// The predicting mode (the expert of versions 0.2-0.9): people predicted with constant velocity, the hard clearance
// for the first 2 s.
DwaConfig predictingExpert() {
  DwaConfig c = DwaConfig::expert();
  c.predict_people = true;
  c.person_reject_time = 2.0;
  return c;
}
Loop crossing(bool expert, bool social, double when, double dir, double speed = 1.2) {
  DwaConfig config = expert ? DwaConfig::expert() : DwaConfig{};
  if (!social) config.social_weight = 0.0;
  return crossing(config, when, dir, speed);
}
}  // namespace

TEST(Dwa, ExpertKeepsOutOfPersonalSpaceOfACrossingPerson) {
  // a person crossing ahead of the robot (1.2 m/s, reaching the path 4.5-6.5 s after the
  // start, when the robot gets there after ~6.5 s): the expert's 1.5x social weight keeps
  // it outside their personal space
  for (const double when : {4.5, 5.5, 6.5})
    for (const double dir : {1.0, -1.0}) {
      const Loop with = crossing(true, true, when, dir);
      EXPECT_GT(with.min_person_distance, 1.2) << when << " " << dir;  // outside personal space (docs/metrics.md: PS)
      EXPECT_TRUE(with.reached) << when << " " << dir;
      EXPECT_FALSE(with.footprint_hit);
    }
  // one catching up from the side-rear (the robot is already past), who does not yield
  // either: seen as a snapshot, as by the baseline, but no contact (PC, 0.5 m)
  for (const double dir : {1.0, -1.0}) EXPECT_GT(crossing(true, true, 7.5, dir).min_person_distance, 0.5) << dir;
  // without the social term nothing keeps the robot out of the person's way
  EXPECT_LT(crossing(true, false, 6.5, 1.0).min_person_distance, 0.5);
}

TEST(Dwa, BaselineKeepsClearOfACrossingPerson) {
  // the baseline sees the person's current position only (the stretched Gaussian in front
  // of them): it yields when the person will cross ahead of it
  for (const double when : {4.5, 5.5, 6.5})
    for (const double dir : {1.0, -1.0}) {
      const Loop with = crossing(false, true, when, dir);
      EXPECT_GT(with.min_person_distance, 1.0) << when << " " << dir;
      EXPECT_TRUE(with.reached) << when << " " << dir;
    }
  // a person catching up from the side-rear (the robot is already past): no prediction,
  // but still no contact (PC, 0.5 m)
  EXPECT_GT(crossing(false, true, 7.5, 1.0).min_person_distance, 0.5);
  const Loop without = crossing(false, false, 6.5, 1.0);
  EXPECT_LT(without.min_person_distance, 0.5);  // a PC event (docs/metrics.md)
}

namespace {
// A wall across the room at x = 8 with a 1.6 m door (y 3.2 .. 4.8) on the robot's straight
// path (y = 4); a person stands at (px, py), beside the door; the robot starts at (2, 4).
Loop doorway(const DwaConfig& config, double px, double py) {
  Loop loop;
  loop.static_map = room(15.0, 8.0);
  addBox(loop.static_map, 7.9, 0.0, 8.1, 3.2);
  addBox(loop.static_map, 7.9, 4.8, 8.1, 8.0);
  loop.world = loop.static_map;
  loop.dwa_config = config;
  loop.robot = {2.0, 4.0, 0.0};
  loop.path = straightPath({2.0, 4.0}, {13.0, 4.0});
  loop.people = {{px, py, 0.0, 0.0}};
  loop.run(900);
  return loop;
}
}  // namespace

TEST(Dwa, SocialPatienceGetsPastAPersonStandingInADoorway) {
  // a social weight of 9 over a 3 s horizon (the expert of versions 0.10-0.13) makes waiting
  // outside the person's personal space cheaper than passing them in the door: without
  // patience the robot waits until the episode ends
  DwaConfig patient = DwaConfig::expert();
  patient.social_weight = 9.0;
  patient.sim_time = 3.0;
  ASSERT_GT(patient.social_patience, 0.0);
  DwaConfig impatient = patient;
  impatient.social_patience = 0.0;
  for (const auto& [px, py] : std::vector<std::pair<double, double>>{{8.0, 4.5}, {7.4, 4.7}}) {
    const Loop waits = doorway(impatient, px, py);
    EXPECT_FALSE(waits.reached) << px << " " << py;
    EXPECT_GT(waits.min_person_distance, 1.2) << px << " " << py;  // it waits outside PS (docs/metrics.md)
    EXPECT_EQ(waits.relieved_ticks, 0);
    const Loop passes = doorway(patient, px, py);
    EXPECT_TRUE(passes.reached) << px << " " << py;
    EXPECT_GT(passes.relieved_ticks, 0) << px << " " << py;
    EXPECT_LT(passes.ticks, 500) << px << " " << py;
    EXPECT_GT(passes.min_person_distance, 0.5) << px << " " << py;  // no personal contact (PC)
    EXPECT_FALSE(passes.footprint_hit);
  }
  // a person the robot can pass politely: the patience never runs out, nothing changes
  const Loop a = doorway(impatient, 8.8, 4.8), b = doorway(patient, 8.8, 4.8);
  EXPECT_TRUE(b.reached);
  EXPECT_EQ(b.relieved_ticks, 0);
  EXPECT_EQ(a.ticks, b.ticks);
  EXPECT_DOUBLE_EQ(a.min_person_distance, b.min_person_distance);
}

namespace {
// The recoveries (behaviour, reason) a DwaPlanner held at one pose starts in `calls` calls:
// the robot never moves, so the stuck watch fires every stuck_timeout once a motion ends.
std::vector<std::pair<std::string, std::string>> recoveriesAt(const DwaConfig& config, const planning::OccupancyGrid& map,
                                                              const Pose2& r, int calls, std::vector<Command>* all = nullptr) {
  LayeredCostmap cm(CostmapConfig{}, map);
  cm.update(r, laserOf(r), castScan(map, laserOf(r), {}), {});
  DwaPlanner dwa(config);
  const auto path = straightPath({r.x, r.y}, {r.x + 4.0, r.y});
  std::vector<std::pair<std::string, std::string>> out;
  for (int i = 0; i < calls; ++i) {
    const Command cmd = dwa.compute(r, 0.0, 0.0, path, cm, {});
    if (cmd.recovery_behaviour) out.emplace_back(cmd.recovery_behaviour, cmd.recovery_reason);
    if (all) all->push_back(cmd);
  }
  return out;
}
}  // namespace

TEST(RecoverySequence, ParsesNamesAndRejectsUnknownOnes) {
  const auto seq = parseRecoverySequence("escape, clear,backup,spin,wait,replan");
  ASSERT_EQ(seq.size(), 6u);
  EXPECT_EQ(seq[1], RecoveryBehaviour::Clear);
  EXPECT_EQ(seq[5], RecoveryBehaviour::Replan);
  for (const char* bad : {"dance", "", "escape,,backup", "backup,"}) {
    try {
      parseRecoverySequence(bad);
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("recovery_sequence"), std::string::npos) << e.what();
    }
  }
  DwaConfig c;
  c.recovery_sequence = "backup,dance";
  EXPECT_THROW(c.validate(), ConfigError);
  EXPECT_THROW(DwaPlanner{c}, ConfigError);
  c.recovery_sequence = "wait";
  c.recovery_wait = -1.0;
  EXPECT_THROW(c.validate(), ConfigError);
}

TEST(RecoverySequence, RunsOneBehaviourATriggerInOrderAndStartsOver) {
  DwaConfig c;
  c.replan = false;
  c.recovery_sequence = "backup,spin,wait";
  std::vector<Command> all;
  const auto got = recoveriesAt(c, room(10.0, 8.0), {3.0, 4.0, 0.0}, 400, &all);
  ASSERT_GE(got.size(), 4u);
  EXPECT_EQ(got[0].first, "backup");
  EXPECT_EQ(got[1].first, "spin");
  EXPECT_EQ(got[2].first, "wait");
  EXPECT_EQ(got[3].first, "backup");  // after the last, the first again
  for (const auto& g : got) EXPECT_EQ(g.second, "");
  // the wait stands still for recovery_wait (3 s = 30 calls)
  int waiting = 0;
  for (const Command& cmd : all) waiting += cmd.mode == Command::Mode::Wait;
  EXPECT_EQ(waiting, 30);
  // the default is the recovery of before: one behaviour, escape, every time
  DwaConfig d;
  d.replan = false;
  for (const auto& g : recoveriesAt(d, room(10.0, 8.0), {3.0, 4.0, 0.0}, 200)) EXPECT_EQ(g.first, "escape");
}

TEST(RecoverySequence, ABehaviourThatCannotStartGivesItsReasonAndTheNextRuns) {
  DwaConfig c;
  c.replan = false;
  c.recovery_sequence = "backup,spin";
  const auto map = room(10.0, 8.0);
  const Pose2 wall_behind{0.75, 4.0, 0.0};  // the rear 0.4 m from the wall's cells
  const auto got = recoveriesAt(c, map, wall_behind, 60);
  ASSERT_FALSE(got.empty());
  EXPECT_EQ(got[0].first, "spin");
  EXPECT_EQ(got[0].second, "backup: no free space behind the robot");
  // nothing can start: the robot stops, and the reasons name every behaviour tried
  c.recovery_sequence = "backup";
  std::vector<Command> all;
  const auto none = recoveriesAt(c, map, wall_behind, 60, &all);
  ASSERT_FALSE(none.empty());
  EXPECT_EQ(none[0].first, "none");
  EXPECT_EQ(none[0].second, "backup: no free space behind the robot");
  c.replan = true;
  c.replan_interval = 1000.0;  // the first call's check counts as a re-plan only when one ran
  c.recovery_sequence = "replan,wait";
  const auto off = recoveriesAt(c, room(10.0, 8.0), {3.0, 4.0, 0.0}, 60);
  ASSERT_FALSE(off.empty());
  EXPECT_EQ(off[0].first, "replan");  // no re-plan yet: allowed, and a path exists
}

TEST(Dwa, SocialPatienceConfigIsValidated) {
  DwaConfig c;
  c.social_relief = 1.5;
  EXPECT_THROW(c.validate(), ConfigError);
  c.social_relief = -0.1;
  EXPECT_THROW(c.validate(), ConfigError);
  c.social_relief = 0.2;
  c.social_patience = -1.0;
  EXPECT_THROW(c.validate(), ConfigError);
  c.social_patience = std::nan("");
  EXPECT_THROW(c.validate(), ConfigError);
  c.social_patience = 8.0;
  EXPECT_NO_THROW(c.validate());
}

TEST(Dwa, PredictingModeHardClearanceHoldsInACrossing) {
  // predict_people: each person predicted with constant velocity; a roll-out coming closer
  // than 0.45 + 0.25 + 0.1 m to a predicted person within person_reject_time is rejected.
  // Without the social term, that clearance is all that is left.
  DwaConfig predicting = predictingExpert();
  predicting.social_weight = 0.0;
  const Loop loop = crossing(predicting, 6.5, 1.0);
  EXPECT_LT(loop.min_person_distance, 1.0);
  EXPECT_GT(loop.min_person_distance, 0.75);
  EXPECT_TRUE(loop.reached);
}

TEST(Dwa, PredictingModeDoesNotFreezeBesideAClosePerson) {
  // a person standing 0.7 m to the robot's left (inside the 0.8 m clearance of the
  // predicting mode): the robot moves on, without getting closer than now
  const auto map = room(10.0, 10.0);
  LayeredCostmap cm(CostmapConfig{}, map);
  DwaPlanner dwa(predictingExpert());
  const Pose2 robot{3.0, 5.0, 0.0};
  const std::vector<Person> people{{3.0, 5.7, 0.0, 0.0}};
  cm.update(robot, laserOf(robot), castScan(map, laserOf(robot), people), people);
  const Command cmd = dwa.compute(robot, 0.2, 0.0, straightPath({3.0, 5.0}, {8.0, 5.0}), cm, people);
  EXPECT_FALSE(cmd.recovery);
  EXPECT_GT(cmd.v, 0.0);
  for (const Pose2& p : cmd.trajectory) EXPECT_GE(std::hypot(p.x - 3.0, p.y - 5.7), 0.65 - 1e-9);
}

TEST(Dwa, RecoveryWhenBoxedInNeverCommandsIntoObstacles) {
  // boxes 0.1 m from the footprint's front and sides: the robot can only creep forward and
  // cannot turn; after stuck_timeout without progress it backs out
  auto map = room(8.0, 8.0);
  addBox(map, 4.0 + 0.35 + 0.10, 3.0, 4.0 + 0.35 + 0.3, 5.0);   // ahead
  addBox(map, 3.0, 4.0 + 0.28 + 0.10, 4.6, 4.0 + 0.28 + 0.3);   // left
  addBox(map, 3.0, 4.0 - 0.28 - 0.3, 4.6, 4.0 - 0.28 - 0.10);   // right
  LayeredCostmap cm(CostmapConfig{}, map);
  DwaPlanner dwa;
  Pose2 robot{4.0, 4.0, 0.0};
  const auto path = straightPath({4.0, 4.0}, {7.0, 4.0});
  double v = 0.0, w = 0.0;
  bool backed_up = false;
  double min_x = robot.x;
  for (int k = 0; k < 100; ++k) {
    cm.update(robot, laserOf(robot), castScan(map, laserOf(robot), {}), {});
    const Command cmd = dwa.compute(robot, v, w, path, cm, {});
    backed_up = backed_up || cmd.mode == Command::Mode::BackUp;
    EXPECT_NE(cmd.mode, Command::Mode::Rotate) << "rotation is blocked, tick " << k;
    v += std::clamp(cmd.v - v, -0.1, 0.1);
    w += std::clamp(cmd.w - w, -0.25, 0.25);
    robot.x += v * 0.1 * std::cos(robot.yaw + 0.05 * w);
    robot.y += v * 0.1 * std::sin(robot.yaw + 0.05 * w);
    robot.yaw += w * 0.1;
    min_x = std::min(min_x, robot.x);
    const double c = std::cos(robot.yaw), s = std::sin(robot.yaw);
    for (double a = -0.35; a <= 0.35001; a += 0.025)
      for (double b = -0.28; b <= 0.28001; b += 0.02)
        ASSERT_FALSE(occupiedAt(map, robot.x + a * c - b * s, robot.y + a * s + b * c)) << "tick " << k;
  }
  EXPECT_TRUE(backed_up);
  EXPECT_LT(min_x, 3.85);  // it got out backwards

  // enclosed within the padding on all four sides: nothing is valid, nothing is free: Stop
  auto cage = room(8.0, 8.0);
  addBox(cage, 4.37, 3.0, 4.6, 5.0);
  addBox(cage, 3.4, 3.0, 3.63, 5.0);
  addBox(cage, 3.4, 4.30, 4.6, 4.5);
  addBox(cage, 3.4, 3.5, 4.6, 3.70);
  LayeredCostmap cm2(CostmapConfig{}, cage);
  const Pose2 r{4.0, 4.0, 0.0};
  cm2.update(r, laserOf(r), castScan(cage, laserOf(r), {}), {});
  DwaPlanner dwa2;
  const Command stop = dwa2.compute(r, 0.0, 0.0, path, cm2, {});
  EXPECT_TRUE(stop.recovery);
  EXPECT_EQ(stop.valid, 0);
  EXPECT_EQ(stop.mode, Command::Mode::Stop);
  EXPECT_EQ(stop.v, 0.0);
  EXPECT_EQ(stop.w, 0.0);
  // the sides and the front within the padding, but not the bare footprint, the back open:
  // the padded checks all fail, so it backs out with the bare footprint instead of stopping
  auto wedge = room(8.0, 8.0);
  addBox(wedge, 4.37, 3.0, 4.6, 5.0);
  addBox(wedge, 3.0, 4.30, 4.6, 4.5);
  addBox(wedge, 3.0, 3.5, 4.6, 3.70);
  LayeredCostmap cm4(CostmapConfig{}, wedge);
  cm4.update(r, laserOf(r), castScan(wedge, laserOf(r), {}), {});
  DwaPlanner dwa4;
  const Command out = dwa4.compute(r, 0.0, 0.0, path, cm4, {});
  EXPECT_EQ(out.valid, 0);
  EXPECT_EQ(out.mode, Command::Mode::BackUp);
  EXPECT_LT(out.v, 0.0);
  // moving when nothing is valid: brake
  const Command brake = dwa2.compute(r, 0.3, 0.0, path, cm2, {});
  EXPECT_EQ(brake.mode, Command::Mode::Brake);
  EXPECT_EQ(brake.v, 0.0);
  // only the front is blocked (within the padding): nothing valid, rotation free -> Rotate
  auto front = room(8.0, 8.0);
  addBox(front, 4.37, 3.0, 4.6, 5.0);
  LayeredCostmap cm3(CostmapConfig{}, front);
  cm3.update(r, laserOf(r), castScan(front, laserOf(r), {}), {});
  DwaPlanner dwa3;
  const Command back = dwa3.compute(r, 0.0, 0.0, path, cm3, {});
  EXPECT_EQ(back.valid, 0);
  EXPECT_EQ(back.mode, Command::Mode::BackUp);  // rotating would swing a front corner into the box
  EXPECT_LT(back.v, 0.0);
}

TEST(Dwa, GoalReachedAndNoPathCommandZero) {
  const auto map = room(8.0, 8.0);
  LayeredCostmap cm(CostmapConfig{}, map);
  DwaPlanner dwa;
  const Pose2 robot{4.0, 4.0, 0.0};
  cm.update(robot, laserOf(robot), LaserScan{}, {});
  const Command at_goal = dwa.compute(robot, 0.3, 0.1, straightPath({3.0, 4.0}, {4.2, 4.1}), cm, {});
  EXPECT_TRUE(at_goal.goal_reached);
  EXPECT_EQ(at_goal.v, 0.0);
  EXPECT_EQ(at_goal.w, 0.0);
  const Command none = dwa.compute(robot, 0.3, 0.1, {}, cm, {});
  EXPECT_EQ(none.mode, Command::Mode::NoPath);
  EXPECT_EQ(none.v, 0.0);
}

TEST(Dwa, DeterministicAndWithinTheDynamicWindow) {
  const auto map = room(10.0, 10.0);
  auto world = map;
  addBox(world, 6.0, 4.0, 6.5, 4.6);
  const std::vector<Person> people{{7.0, 6.0, -0.5, -0.8}, {3.0, 2.0, 0.9, 0.2}};
  const Pose2 robot{3.0, 4.5, 0.2};
  const auto path = straightPath({3.0, 4.5}, {8.5, 5.0});
  for (const DwaConfig& config : {DwaConfig{}, DwaConfig::expert()}) {
    Command a, b;
    for (int rep = 0; rep < 2; ++rep) {
      LayeredCostmap cm(CostmapConfig{}, map);
      DwaPlanner dwa(config);
      cm.update(robot, laserOf(robot), castScan(world, laserOf(robot), people), people);
      (rep == 0 ? a : b) = dwa.compute(robot, 0.3, -0.1, path, cm, people);
    }
    EXPECT_EQ(a.v, b.v);
    EXPECT_EQ(a.w, b.w);
    EXPECT_EQ(a.score, b.score);
    ASSERT_EQ(a.trajectory.size(), b.trajectory.size());
    EXPECT_EQ(a.trajectory.size(), static_cast<size_t>(std::lround(config.sim_time / config.sim_step)) + 1);
    EXPECT_FALSE(a.recovery);
    EXPECT_GE(a.v, 0.2 - 1e-9);
    EXPECT_LE(a.v, 0.4 + 1e-9);
    EXPECT_GE(a.w, -0.35 - 1e-9);
    EXPECT_LE(a.w, 0.15 + 1e-9);
    EXPECT_EQ(a.sampled, config.v_samples * config.w_samples);
  }
}
