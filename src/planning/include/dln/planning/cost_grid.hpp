// Cost grid for global planning: obstacles from an occupancy grid, inflated by the
// robot's radius (lethal) plus a decaying cost band. ROS-free.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <vector>

#include "dln/robot_description.hpp"

namespace dln::planning {

struct Cell {
  int x = 0;  // column
  int y = 0;  // row (row 0 = lowest y, as in nav_msgs/OccupancyGrid)
  bool operator==(const Cell& o) const { return x == o.x && y == o.y; }
  bool operator!=(const Cell& o) const { return !(*this == o); }
};

struct Point {
  double x = 0.0;  // m, map frame
  double y = 0.0;
};

// An occupancy grid in ROS's convention: -1 unknown, 0..100 occupancy probability.
struct OccupancyGrid {
  int width = 0;
  int height = 0;
  double resolution = 0.05;  // m per cell
  double origin_x = 0.0;     // m, lower-left corner of cell (0, 0)
  double origin_y = 0.0;
  std::vector<int8_t> data;  // row-major, width*height
};

struct CostGridConfig {
  double robot_radius = robot::kCircumscribedRadius;  // m: cells closer than this to an obstacle are lethal
  double inflation_band = 1.0;       // m beyond the radius over which the cost decays to 0
  double cost_scaling = 3.0;         // 1/m: cost = 252 * exp(-cost_scaling * (d - robot_radius)) in the band
  int occupied_threshold = 65;       // occupancy >= this is an obstacle (map_server's occupied_thresh)
  bool unknown_is_obstacle = true;   // treat -1 cells as obstacles
};

class PlanningError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};
class ConfigError : public PlanningError {
 public:
  using PlanningError::PlanningError;
};

// Costs: 0 free .. 252 near obstacles, kLethal inside the robot's radius of an obstacle,
// kObstacle on obstacles. Only cells below kLethal can be traversed.
class CostGrid {
 public:
  static constexpr uint8_t kMaxBandCost = 252;
  static constexpr uint8_t kLethal = 253;
  static constexpr uint8_t kObstacle = 254;

  CostGrid() = default;
  CostGrid(const OccupancyGrid& grid, const CostGridConfig& config);

  int width() const { return width_; }
  int height() const { return height_; }
  double resolution() const { return resolution_; }
  double originX() const { return origin_x_; }
  double originY() const { return origin_y_; }
  const CostGridConfig& config() const { return config_; }

  bool inGrid(const Cell& c) const { return c.x >= 0 && c.y >= 0 && c.x < width_ && c.y < height_; }
  uint8_t cost(const Cell& c) const { return cost_[index(c)]; }
  bool traversable(const Cell& c) const { return inGrid(c) && cost_[index(c)] < kLethal; }
  // Distance from the cell's centre to the nearest obstacle cell's centre, m (rounded to
  // float). On a grid from withObstacleCells it is exact up to robot_radius +
  // inflation_band; where the nearest obstacle is farther it may be larger than exact.
  double obstacleDistance(const Cell& c) const {
    return static_cast<float>(cell_distance_[index(c)] * resolution_);
  }
  size_t index(const Cell& c) const { return static_cast<size_t>(c.y) * width_ + c.x; }

  bool worldToCell(const Point& p, Cell* c) const;
  Point cellCenter(const Cell& c) const;
  const std::vector<uint8_t>& costs() const { return cost_; }

  // The cost of a free cell whose centre is d metres from the nearest obstacle cell's centre.
  uint8_t costAtDistance(double d) const;

  // A copy whose obstacles are this grid's plus the cells where `extra` (width*height
  // values) is non-zero, inflated by the same rule: a distance transform of the whole grid
  // (the reference for withObstacleCells).
  CostGrid withObstacles(const std::vector<uint8_t>& extra) const;

  // The same costs as withObstacles with the cells of `cells` (indices) as the extra
  // obstacles (the obstacle layer's combined grid), built incrementally: a copy of this
  // grid in which only the cells within robot_radius + inflation_band of each new obstacle
  // take the smaller distance and its cost. Throws ConfigError for an index outside the grid.
  CostGrid withObstacleCells(const std::vector<int32_t>& cells) const;

  // Sets the cost of every cell (for tests and benchmarks on synthetic grids).
  static CostGrid fromCosts(int width, int height, double resolution, std::vector<uint8_t> costs);

 private:
  void build(const std::vector<uint8_t>& obstacle);

  int width_ = 0, height_ = 0;
  double resolution_ = 0.05, origin_x_ = 0.0, origin_y_ = 0.0;
  CostGridConfig config_;
  std::vector<uint8_t> cost_;
  std::vector<float> cell_distance_;  // cells: the distance transform's output
};

}  // namespace dln::planning
