// bench_navstack [MAP_YAML] [--ticks N] [--expert]
// MAP_YAML (first argument, or --map MAP_YAML): default worlds/maps/foyer.yaml, relative to
// the current directory (run it from the repository root).
// Times one Nav. Stack control tick (LayeredCostmap::update with a 1080-beam scan and 6
// people + DwaPlanner::compute) in a closed loop on the foyer map: the robot follows a
// Dijkstra path across the hall (unicycle integration under the acceleration limits) while
// six people walk across it at constant velocity. Scans are ray-cast from the map and the
// people (not timed). Prints the median as "navstack_tick_ms: X" (and the 90th percentile
// and the split between costmap and controller). Without a readable map it uses a synthetic
// 20 x 15 m room with pillars.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "dln/navstack/costmap.hpp"
#include "dln/navstack/dwa.hpp"
#include "dln/planning/global_path.hpp"
#include "dln/scenario/scenario.hpp"

using namespace dln;
using namespace dln::navstack;

namespace {

planning::OccupancyGrid syntheticRoom() {
  planning::OccupancyGrid g;
  g.width = 400;
  g.height = 300;
  g.resolution = 0.05;
  g.data.assign(static_cast<size_t>(g.width) * g.height, 0);
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) {
      const bool wall = x < 2 || y < 2 || x >= g.width - 2 || y >= g.height - 2;
      const bool pillar = (x % 100 > 45 && x % 100 < 55) && (y % 100 > 45 && y % 100 < 55);
      if (wall || pillar) g.data[static_cast<size_t>(y) * g.width + x] = 100;
    }
  return g;
}

bool occupied(const planning::OccupancyGrid& g, double x, double y) {
  const int cx = static_cast<int>(std::floor((x - g.origin_x) / g.resolution));
  const int cy = static_cast<int>(std::floor((y - g.origin_y) / g.resolution));
  if (cx < 0 || cy < 0 || cx >= g.width || cy >= g.height) return true;
  return g.data[static_cast<size_t>(cy) * g.width + cx] >= 65;
}

LaserScan castScan(const planning::OccupancyGrid& g, const Pose2& laser, const std::vector<Person>& people) {
  LaserScan scan;
  scan.angle_min = -2.35619449019234;
  scan.angle_increment = 4.71238898038469 / 1079.0;
  scan.range_min = 0.05;
  scan.range_max = 25.0;
  scan.ranges.resize(1080);
  for (int i = 0; i < 1080; ++i) {
    const double a = laser.yaw + scan.angle_min + i * scan.angle_increment;
    const double c = std::cos(a), s = std::sin(a);
    double r = INFINITY;
    for (const Person& p : people) {  // circle of 0.25 m
      const double dx = p.x - laser.x, dy = p.y - laser.y;
      const double b = dx * c + dy * s, q = dx * dx + dy * dy - 0.0625;
      const double disc = b * b - q;
      if (disc >= 0.0 && b - std::sqrt(disc) > 0.0) r = std::min(r, b - std::sqrt(disc));
    }
    for (double t = 0.0; t < std::min(r, 12.0); t += 0.02)
      if (occupied(g, laser.x + t * c, laser.y + t * s)) {
        r = t;
        break;
      }
    scan.ranges[static_cast<size_t>(i)] = static_cast<float>(r);
  }
  return scan;
}

double percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(p * (v.size() - 1))];
}

}  // namespace

int main(int argc, char** argv) {
  std::string map_path = "worlds/maps/foyer.yaml";  // relative to the repository root
  int ticks = 600;
  bool expert = false;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (i == 1 && flag.rfind("--", 0) != 0) map_path = flag;
    else if (flag == "--map" && i + 1 < argc) map_path = argv[++i];
    else if (flag == "--ticks" && i + 1 < argc) ticks = std::max(10, std::atoi(argv[++i]));
    else if (flag == "--expert") expert = true;
  }
  planning::OccupancyGrid grid;
  planning::Point start{2.5, 8.0}, goal{23.0, 12.0};
  try {
    const auto map = scenario::loadMap(map_path);
    grid = {map.width, map.height, map.resolution, map.origin_x, map.origin_y, map.data};
    std::printf("map %s: %d x %d cells\n", map_path.c_str(), map.width, map.height);
  } catch (const std::exception& e) {
    std::printf("bench_navstack: %s; using a synthetic room\n", e.what());
    grid = syntheticRoom();
    start = {1.5, 1.5};
    goal = {18.0, 13.0};
  }
  planning::Dijkstra dijkstra;
  const planning::CostGrid cost_grid(grid, planning::CostGridConfig{});
  const auto path = planning::planGlobalPath(cost_grid, start, goal, planning::GlobalPlannerConfig{}, dijkstra).points;

  LayeredCostmap costmap(CostmapConfig{}, grid);
  DwaPlanner dwa(expert ? DwaConfig::expert() : DwaConfig{});
  std::vector<Person> people;
  for (int k = 0; k < 6; ++k) {  // walking across the path, back and forth
    const double x = start.x + 3.0 + 3.0 * k;
    people.push_back({x, (k % 2) ? 4.0 : 16.0, 0.1 * (k - 3), (k % 2) ? 1.1 : -1.1});
  }
  Pose2 robot{start.x, start.y, std::atan2(goal.y - start.y, goal.x - start.x)};
  double v = 0.0, w = 0.0;
  std::vector<double> total, t_costmap, t_dwa;
  int tick = 0, recoveries = 0;
  bool reached = false;
  for (; tick < ticks && !reached; ++tick) {
    const Pose2 laser{robot.x + 0.25 * std::cos(robot.yaw), robot.y + 0.25 * std::sin(robot.yaw), robot.yaw};
    const LaserScan scan = castScan(grid, laser, people);
    const auto t0 = std::chrono::steady_clock::now();
    costmap.update(robot, laser, scan, people);
    const auto t1 = std::chrono::steady_clock::now();
    const Command cmd = dwa.compute(robot, v, w, path, costmap, people);
    const auto t2 = std::chrono::steady_clock::now();
    t_costmap.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    t_dwa.push_back(std::chrono::duration<double, std::milli>(t2 - t1).count());
    total.push_back(t_costmap.back() + t_dwa.back());
    recoveries += cmd.recovery ? 1 : 0;
    reached = cmd.goal_reached;
    // unicycle under the acceleration limits
    v += std::clamp(cmd.v - v, -0.1, 0.1);
    w += std::clamp(cmd.w - w, -0.25, 0.25);
    robot.x += v * 0.1 * std::cos(robot.yaw + 0.05 * w);
    robot.y += v * 0.1 * std::sin(robot.yaw + 0.05 * w);
    robot.yaw += w * 0.1;
    for (Person& p : people) {
      p.x += p.vx * 0.1;
      p.y += p.vy * 0.1;
      if (p.y < 2.0 || p.y > 18.0) p.vy = -p.vy;
    }
  }
  std::printf("%d ticks (%s mode), goal %s, %d recovery ticks, final distance to goal %.2f m\n", tick,
              expert ? "expert" : "baseline", reached ? "reached" : "not reached", recoveries,
              std::hypot(goal.x - robot.x, goal.y - robot.y));
  std::printf("costmap update median %.3f ms, dwa compute median %.3f ms, tick p90 %.3f ms, max %.3f ms\n",
              percentile(t_costmap, 0.5), percentile(t_dwa, 0.5), percentile(total, 0.9), percentile(total, 1.0));
  std::printf("navstack_tick_ms: %.3f\n", percentile(total, 0.5));
  return 0;
}
