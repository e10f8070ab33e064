// bench_planner [--foyer MAP_YAML] [--repeats N]
// Times Dijkstra (the search and path extraction, not building the cost grid) on a
// 1000 x 1000 cluttered grid and on the foyer map, corner to corner, and prints the
// medians as "dijkstra_1000x1000_ms: X" and "dijkstra_foyer_ms: Y". On the foyer it also
// times the obstacle layer: one 1080-beam scan into the layer ("layer_scan_foyer_ms", the
// planner's cost per tick) and a replan ("replan_foyer_ms": the combined cost grid with
// eight sensed obstacles, then the global path corner to corner, as the node replans).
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

double medianMs(const CostGrid& grid, int repeats, size_t* path_cells, size_t* expanded) {
  const Cell start = nearestTraversable(grid, {2, 2});
  const Cell goal = nearestTraversable(grid, {grid.width() - 3, grid.height() - 3});
  Dijkstra dijkstra;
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

struct LayerTimes {
  double scan_ms = 0.0, replan_ms = 0.0;
  size_t marks = 0;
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
  Dijkstra dijkstra;
  std::vector<double> replan_ms;
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    const GlobalPath path = planGlobalPath(layer.combined(grid), start, goal, GlobalPlannerConfig{}, dijkstra);
    replan_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(scan_ms.begin(), scan_ms.end());
  std::sort(replan_ms.begin(), replan_ms.end());
  return {scan_ms[scan_ms.size() / 2], replan_ms[replan_ms.size() / 2], layer.marks()};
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
  const double big_ms = medianMs(big, repeats, &cells, &expanded);
  std::printf("1000x1000 cluttered grid: path of %zu cells, %zu cells expanded\n", cells, expanded);
  double foyer_ms = -1.0;
  LayerTimes layer;
  if (!foyer.empty()) {
    try {
      const auto map = dln::scenario::loadMap(foyer);
      OccupancyGrid g{map.width, map.height, map.resolution, map.origin_x, map.origin_y, map.data};
      const CostGrid grid(g, CostGridConfig{});
      foyer_ms = medianMs(grid, repeats, &cells, &expanded);
      std::printf("foyer %dx%d: path of %zu cells, %zu cells expanded\n", map.width, map.height, cells, expanded);
      layer = timeLayer(grid, repeats);
      std::printf("foyer obstacle layer: %zu marked cells\n", layer.marks);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "bench_planner: %s\n", e.what());
      return 1;
    }
  }
  std::printf("dijkstra_1000x1000_ms: %.1f\n", big_ms);
  if (foyer_ms >= 0.0) {
    std::printf("dijkstra_foyer_ms: %.1f\n", foyer_ms);
    std::printf("layer_scan_foyer_ms: %.2f\n", layer.scan_ms);
    std::printf("replan_foyer_ms: %.1f\n", layer.replan_ms);
  }
  return 0;
}
