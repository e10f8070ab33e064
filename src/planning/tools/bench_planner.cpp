// bench_planner [--foyer MAP_YAML] [--repeats N]
// Times plain Dijkstra (the search and path extraction, not building the cost grid) on a
// 1000 x 1000 cluttered grid and on the foyer map, corner to corner, and prints the
// medians as "dijkstra_1000x1000_ms: X" and "dijkstra_foyer_ms: Y"; "astar_*_ms" are the
// same searches as the planner runs them, towards the goal (A*). On the foyer it also
// times the obstacle layer: one 1080-beam scan into the layer ("layer_scan_foyer_ms", the
// planner's cost per tick), the combined cost grid with eight sensed obstacles, built
// incrementally as the planner does ("combined_grid_foyer_ms") and by a full distance
// transform ("combined_grid_full_foyer_ms"), and a replan ("replan_foyer_ms": the combined
// grid, then the global path corner to corner, as the node replans: A* bounded by the
// cost-to-go on the static grid, computed at the goal's first plan). The first plan for a
// goal, which computes that cost-to-go, is "plan_new_goal_foyer_ms".
#include <algorithm>
#include <array>
#include <cmath>
#include <chrono>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "dln/planning/cost_grid.hpp"
#include "dln/planning/dijkstra.hpp"
#include "dln/planning/global_path.hpp"
#include "dln/planning/obstacle_layer.hpp"
#include "dln/scenario/scenario.hpp"

using namespace dln::planning;

namespace {

OccupancyGrid clutteredGrid(int size, uint64_t seed) {
  OccupancyGrid g;
  g.width = g.height = size;
  g.resolution = 0.05;
  g.data.assign(static_cast<size_t>(size) * size, 0);
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> pos(0, size - 1), len(4, 30);
  // Random boxes and thin walls over about 8% of the cells; with the robot's inflation
  // they leave winding corridors.
  for (int k = 0; k < 500; ++k) {
    const int x = pos(rng), y = pos(rng), w = len(rng), h = (k % 3 == 0) ? 2 : len(rng);
    for (int yy = y; yy < std::min(size, y + h); ++yy)
      for (int xx = x; xx < std::min(size, x + w); ++xx) g.data[static_cast<size_t>(yy) * size + xx] = 100;
  }
  // Keep the two corners free so that start and goal exist.
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 40; ++x) {
      g.data[static_cast<size_t>(y) * size + x] = 0;
      g.data[static_cast<size_t>(size - 1 - y) * size + (size - 1 - x)] = 0;
    }
  return g;
}

Cell nearestTraversable(const CostGrid& grid, Cell c) {
  for (int r = 0; r < std::max(grid.width(), grid.height()); ++r)
    for (int dy = -r; dy <= r; ++dy)
      for (int dx = -r; dx <= r; ++dx)
        if (grid.traversable({c.x + dx, c.y + dy})) return {c.x + dx, c.y + dy};
  return c;
}

double medianMs(const CostGrid& grid, int repeats, bool towards_goal, size_t* path_cells, size_t* expanded) {
  const Cell start = nearestTraversable(grid, {2, 2});
  const Cell goal = nearestTraversable(grid, {grid.width() - 3, grid.height() - 3});
  DijkstraConfig config;
  config.goal_heuristic = towards_goal;
  Dijkstra dijkstra(config);
  std::vector<double> ms;
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto path = dijkstra.plan(grid, start, goal);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    *path_cells = path.size();
    *expanded = dijkstra.lastExpanded();
  }
  std::sort(ms.begin(), ms.end());
  return ms[ms.size() / 2];
}

// A 1080-beam, 270 degree scan from (x, y, yaw) of discs (cx, cy, r): the first disc each
// beam meets, +inf where it meets none (walls are the static map's, not needed here).
std::vector<float> discScan(double x, double y, double yaw, const std::vector<std::array<double, 3>>& discs) {
  std::vector<float> ranges(1080, INFINITY);
  for (int b = 0; b < 1080; ++b) {
    const double a = yaw - 0.75 * M_PI + b * (1.5 * M_PI / 1080);
    const double dx = std::cos(a), dy = std::sin(a);
    for (const auto& d : discs) {
      const double fx = d[0] - x, fy = d[1] - y, t = fx * dx + fy * dy;
      const double h2 = d[2] * d[2] - (fx * fx + fy * fy - t * t);
      if (t > 0.0 && h2 >= 0.0) ranges[b] = std::min(ranges[b], static_cast<float>(t - std::sqrt(h2)));
    }
  }
  return ranges;
}

template <typename F>
double medianOf(int repeats, F&& f) {
  std::vector<double> ms;
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  return ms[ms.size() / 2];
}

struct LayerTimes {
  double scan_ms = 0.0, grid_ms = 0.0, full_grid_ms = 0.0, replan_ms = 0.0, new_goal_ms = 0.0;
  size_t marks = 0, replan_expanded = 0;
};

// Eight discs along the foyer's diagonal, seen from three poses; then replans corner to corner.
LayerTimes timeLayer(const CostGrid& grid, int repeats) {
  std::vector<std::array<double, 3>> discs;
  const double w = grid.width() * grid.resolution(), h = grid.height() * grid.resolution();
  for (int k = 0; k < 8; ++k)
    discs.push_back({grid.originX() + w * (0.25 + 0.06 * k), grid.originY() + h * (0.3 + 0.05 * k), 0.3});
  ObstacleLayer layer(grid, ObstacleLayerConfig{});
  std::vector<double> scan_ms;
  for (int r = 0; r < repeats; ++r) {
    for (int pose = 0; pose < 3; ++pose) {
      const double x = grid.originX() + w * (0.2 + 0.15 * pose), y = grid.originY() + h * (0.2 + 0.1 * pose);
      const std::vector<float> ranges = discScan(x, y, 0.8, discs);
      ScanView v;
      v.x = x;
      v.y = y;
      v.yaw = 0.8;
      v.angle_min = -0.75 * M_PI;
      v.angle_increment = 1.5 * M_PI / 1080;
      v.range_min = 0.05;
      v.range_max = 25.0;
      v.ranges = ranges.data();
      v.count = ranges.size();
      v.stamp = r;
      const auto t0 = std::chrono::steady_clock::now();
      layer.addScan(v, {});
      scan_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
  }
  const Point start = grid.cellCenter(nearestTraversable(grid, {2, 2}));
  const Point goal = grid.cellCenter(nearestTraversable(grid, {grid.width() - 3, grid.height() - 3}));
  std::vector<uint8_t> mask(static_cast<size_t>(grid.width()) * grid.height(), 0);
  for (int y = 0; y < grid.height(); ++y)
    for (int x = 0; x < grid.width(); ++x) mask[grid.index({x, y})] = layer.marked({x, y}) ? 1 : 0;
  LayerTimes t;
  t.grid_ms = medianOf(repeats, [&] { static_cast<void>(layer.combined(grid)); });
  t.full_grid_ms = medianOf(repeats, [&] { static_cast<void>(grid.withObstacles(mask)); });
  GlobalPlannerConfig planner;  // as global_planner_node plans
  planner.dijkstra.goal_heuristic = true;
  t.new_goal_ms = medianOf(repeats, [&] {
    Dijkstra fresh(planner.dijkstra);
    static_cast<void>(planGlobalPath(layer.combined(grid), start, goal, planner, fresh, &grid));
  });
  Dijkstra dijkstra(planner.dijkstra);
  planGlobalPath(layer.combined(grid), start, goal, planner, dijkstra, &grid);  // the goal's first plan, untimed
  t.replan_ms = medianOf(repeats, [&] {
    static_cast<void>(planGlobalPath(layer.combined(grid), start, goal, planner, dijkstra, &grid));
  });
  t.replan_expanded = dijkstra.lastExpanded();
  std::sort(scan_ms.begin(), scan_ms.end());
  t.scan_ms = scan_ms[scan_ms.size() / 2];
  t.marks = layer.marks();
  return t;
}

}  // namespace

int main(int argc, char** argv) {
  std::string foyer;
  int repeats = 11;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--foyer") foyer = argv[i + 1];
    else if (flag == "--repeats") repeats = std::max(1, std::atoi(argv[i + 1]));
  }
  size_t cells = 0, expanded = 0;
  const CostGrid big(clutteredGrid(1000, 7), CostGridConfig{});
  const double big_ms = medianMs(big, repeats, false, &cells, &expanded);
  std::printf("1000x1000 cluttered grid: path of %zu cells, %zu cells expanded\n", cells, expanded);
  const double big_astar_ms = medianMs(big, repeats, true, &cells, &expanded);
  std::printf("1000x1000 cluttered grid, A*: path of %zu cells, %zu cells expanded\n", cells, expanded);
  double foyer_ms = -1.0, foyer_astar_ms = -1.0;
  LayerTimes layer;
  if (!foyer.empty()) {
    try {
      const auto map = dln::scenario::loadMap(foyer);
      OccupancyGrid g{map.width, map.height, map.resolution, map.origin_x, map.origin_y, map.data};
      const CostGrid grid(g, CostGridConfig{});
      foyer_ms = medianMs(grid, repeats, false, &cells, &expanded);
      std::printf("foyer %dx%d: path of %zu cells, %zu cells expanded\n", map.width, map.height, cells, expanded);
      foyer_astar_ms = medianMs(grid, repeats, true, &cells, &expanded);
      std::printf("foyer, A*: path of %zu cells, %zu cells expanded\n", cells, expanded);
      layer = timeLayer(grid, repeats);
      std::printf("foyer obstacle layer: %zu marked cells; a replan settles %zu cells\n", layer.marks,
                  layer.replan_expanded);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "bench_planner: %s\n", e.what());
      return 1;
    }
  }
  std::printf("dijkstra_1000x1000_ms: %.1f\n", big_ms);
  std::printf("astar_1000x1000_ms: %.1f\n", big_astar_ms);
  if (foyer_ms >= 0.0) {
    std::printf("dijkstra_foyer_ms: %.1f\n", foyer_ms);
    std::printf("astar_foyer_ms: %.1f\n", foyer_astar_ms);
    std::printf("layer_scan_foyer_ms: %.2f\n", layer.scan_ms);
    std::printf("combined_grid_foyer_ms: %.2f\n", layer.grid_ms);
    std::printf("combined_grid_full_foyer_ms: %.1f\n", layer.full_grid_ms);
    std::printf("replan_foyer_ms: %.1f\n", layer.replan_ms);
    std::printf("plan_new_goal_foyer_ms: %.1f\n", layer.new_goal_ms);
  }
  return 0;
}
