// Dijkstra on the 8-connected cost grid. Edge weights are integers
// (step length 10 or 14 times neutral_cost + cost_factor * cost of the entered cell), so
// a bucket queue (Dial's algorithm) replaces the binary heap: O(cells) instead of
// O(cells log cells). With goal_heuristic, plan() orders the search as A* instead: by
// cost-to-come plus a lower bound of the cost-to-go that never drops by more than a step's
// weight (a consistent bound), so the path cost stays Dijkstra's. The bound is the octile
// distance to the goal times neutral_cost or, given a grid that costs no more anywhere
// (the static grid under the obstacle layer's combined one), the exact cost-to-go to the
// goal on that grid, computed once per goal and kept for the next plans.
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

#include "dln/planning/cost_grid.hpp"

namespace dln::planning {

struct DijkstraConfig {
  int neutral_cost = 50;   // weight of a free cell relative to the band's 0..252 (navfn/global_planner use 50)
  int cost_factor = 3;     // multiplies the cell cost
  bool goal_heuristic = false;  // plan(): A* towards the goal (the same path cost, fewer cells
                                // settled; the global planner node's default); false: Dijkstra
};

class Dijkstra {
 public:
  static constexpr uint32_t kUnreached = std::numeric_limits<uint32_t>::max();

  explicit Dijkstra(DijkstraConfig config = {});

  // Shortest path (cells, start first, goal last), or an empty vector when the goal cannot
  // be reached. Start and goal must be traversable cells of the grid. Stops as soon as the
  // goal is settled. With goal_heuristic the path has the same cost, but where several
  // paths tie it may be another one of them than plain Dijkstra's. `lower`, if given, must
  // have the grid's size (else ConfigError); if no cell of `grid` costs less than on
  // `lower`, A*'s bound is the cost-to-go on `lower` (kept while the goal and `lower`'s
  // costs stay the same), otherwise the octile bound.
  std::vector<Cell> plan(const CostGrid& grid, const Cell& start, const Cell& goal,
                         const CostGrid* lower = nullptr);

  // Cost-to-come of every cell from `start` (kUnreached where not reachable), exploring
  // the whole grid: for tests.
  std::vector<uint32_t> costToCome(const CostGrid& grid, const Cell& start);

  // Integer weight of moving from a cell to its neighbour `to` (diagonal or not).
  uint32_t edgeWeight(const CostGrid& grid, const Cell& to, bool diagonal) const;

  size_t lastExpanded() const { return expanded_; }
  // How many times plan() has computed a cost-to-go on a lower-bound grid.
  size_t fieldsComputed() const { return fields_computed_; }

 private:
  enum class Bound { kNone, kOctile, kField };
  template <Bound kBound, bool kReverse>
  bool search(const CostGrid& grid, const Cell& start, const Cell* goal);
  // Makes field_ the cost-to-go to `goal` on `lower` if `lower` bounds `grid` from below.
  bool useGoalField(const CostGrid& grid, const CostGrid& lower, const Cell& goal);

  DijkstraConfig config_;
  std::vector<uint32_t> dist_;
  std::vector<int32_t> parent_;
  std::vector<uint8_t> settled_;
  std::vector<std::vector<int32_t>> buckets_;
  std::vector<uint64_t> occupied_;  // bit per bucket: non-empty
  size_t expanded_ = 0;
  // The cost-to-go to field_goal_ on the grid whose costs are field_costs_.
  std::vector<uint32_t> field_;
  std::vector<uint8_t> field_costs_;
  Cell field_goal_;
  int field_width_ = 0;
  size_t fields_computed_ = 0;
};

}  // namespace dln::planning
