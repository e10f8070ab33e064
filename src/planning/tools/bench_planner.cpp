// bench_planner [--foyer MAP_YAML] [--repeats N]
// Times Dijkstra (the search and path extraction, not building the cost grid) on a
// 1000 x 1000 cluttered grid and on the foyer map, corner to corner, and prints the
// medians as "dijkstra_1000x1000_ms: X" and "dijkstra_foyer_ms: Y".
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "dln/planning/cost_grid.hpp"
#include "dln/planning/dijkstra.hpp"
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
  if (!foyer.empty()) {
    try {
      const auto map = dln::scenario::loadMap(foyer);
      OccupancyGrid g{map.width, map.height, map.resolution, map.origin_x, map.origin_y, map.data};
      const CostGrid grid(g, CostGridConfig{});
      foyer_ms = medianMs(grid, repeats, &cells, &expanded);
      std::printf("foyer %dx%d: path of %zu cells, %zu cells expanded\n", map.width, map.height, cells, expanded);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "bench_planner: %s\n", e.what());
      return 1;
    }
  }
  std::printf("dijkstra_1000x1000_ms: %.1f\n", big_ms);
  if (foyer_ms >= 0.0) std::printf("dijkstra_foyer_ms: %.1f\n", foyer_ms);
  return 0;
}
