// Dijkstra on the 8-connected cost grid. Edge weights are integers
// (step length 10 or 14 times neutral_cost + cost_factor * cost of the entered cell), so
// a bucket queue (Dial's algorithm) replaces the binary heap: O(cells) instead of
// O(cells log cells).
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

#include "dln/planning/cost_grid.hpp"

namespace dln::planning {

struct DijkstraConfig {
  int neutral_cost = 50;   // weight of a free cell relative to the band's 0..252 (navfn/global_planner use 50)
  int cost_factor = 3;     // multiplies the cell cost
};

class Dijkstra {
 public:
  static constexpr uint32_t kUnreached = std::numeric_limits<uint32_t>::max();

  explicit Dijkstra(DijkstraConfig config = {});

  // Shortest path (cells, start first, goal last), or an empty vector when the goal cannot
  // be reached. Start and goal must be traversable cells of the grid. Stops as soon as the
  // goal is settled.
  std::vector<Cell> plan(const CostGrid& grid, const Cell& start, const Cell& goal);

  // Cost-to-come of every cell from `start` (kUnreached where not reachable), exploring
  // the whole grid: for tests.
  std::vector<uint32_t> costToCome(const CostGrid& grid, const Cell& start);

  // Integer weight of moving from a cell to its neighbour `to` (diagonal or not).
  uint32_t edgeWeight(const CostGrid& grid, const Cell& to, bool diagonal) const;

  size_t lastExpanded() const { return expanded_; }

 private:
  bool search(const CostGrid& grid, const Cell& start, const Cell* goal);

  DijkstraConfig config_;
  std::vector<uint32_t> dist_;
  std::vector<int32_t> parent_;
  std::vector<uint8_t> settled_;
  std::vector<std::vector<int32_t>> buckets_;
  std::vector<uint64_t> occupied_;  // bit per bucket: non-empty
  size_t expanded_ = 0;
};

}  // namespace dln::planning
