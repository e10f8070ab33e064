#include "dln/planning/cost_grid.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <opencv2/imgproc.hpp>

namespace dln::planning {

CostGrid::CostGrid(const OccupancyGrid& grid, const CostGridConfig& config)
    : width_(grid.width),
      height_(grid.height),
      resolution_(grid.resolution),
      origin_x_(grid.origin_x),
      origin_y_(grid.origin_y),
      config_(config) {
  if (grid.width <= 0 || grid.height <= 0 || !(grid.resolution > 0.0))
    throw ConfigError("cost grid: the map needs width, height > 0 and resolution > 0");
  if (grid.data.size() != static_cast<size_t>(grid.width) * grid.height)
    throw ConfigError("cost grid: map data size " + std::to_string(grid.data.size()) + " != width*height");
  if (!(config.robot_radius >= 0.0) || !(config.inflation_band >= 0.0) || !(config.cost_scaling >= 0.0))
    throw ConfigError("cost grid: robot_radius, inflation_band and cost_scaling must be >= 0");
  std::vector<uint8_t> obstacle(static_cast<size_t>(width_) * height_);
  for (size_t i = 0; i < obstacle.size(); ++i) {
    const int8_t v = grid.data[i];
    obstacle[i] = ((v < 0) ? config.unknown_is_obstacle : (v >= config.occupied_threshold)) ? 1 : 0;
  }
  build(obstacle);
}

uint8_t CostGrid::costAtDistance(double d) const {
  if (d < config_.robot_radius) return kLethal;
  if (d > config_.robot_radius + config_.inflation_band) return 0;
  return static_cast<uint8_t>(std::lround(kMaxBandCost * std::exp(-config_.cost_scaling * (d - config_.robot_radius))));
}

void CostGrid::build(const std::vector<uint8_t>& obstacle) {
  // Obstacles are the zero pixels of the distance transform's input.
  cv::Mat free_mask(height_, width_, CV_8UC1);
  for (int r = 0; r < height_; ++r) {
    uint8_t* row = free_mask.ptr<uint8_t>(r);
    for (int c = 0; c < width_; ++c) row[c] = obstacle[static_cast<size_t>(r) * width_ + c] ? 0 : 255;
  }
  cv::Mat dist;
  cv::distanceTransform(free_mask, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);  // exact Euclidean
  cost_.resize(static_cast<size_t>(width_) * height_);
  cell_distance_.resize(cost_.size());
  for (int r = 0; r < height_; ++r) {
    const float* drow = dist.ptr<float>(r);
    for (int c = 0; c < width_; ++c) {
      const size_t i = static_cast<size_t>(r) * width_ + c;
      cell_distance_[i] = drow[c];
      cost_[i] = obstacle[i] ? kObstacle : costAtDistance(drow[c] * resolution_);
    }
  }
}

CostGrid CostGrid::withObstacles(const std::vector<uint8_t>& extra) const {
  if (extra.size() != cost_.size())
    throw ConfigError("cost grid: the extra obstacle mask must hold width*height values");
  std::vector<uint8_t> obstacle(cost_.size());
  for (size_t i = 0; i < obstacle.size(); ++i) obstacle[i] = (cost_[i] == kObstacle || extra[i]) ? 1 : 0;
  CostGrid g;
  g.width_ = width_;
  g.height_ = height_;
  g.resolution_ = resolution_;
  g.origin_x_ = origin_x_;
  g.origin_y_ = origin_y_;
  g.config_ = config_;
  g.build(obstacle);
  return g;
}

CostGrid CostGrid::withObstacleCells(const std::vector<int32_t>& cells) const {
  const size_t n = cost_.size();
  for (int32_t i : cells)
    if (i < 0 || static_cast<size_t>(i) >= n)
      throw ConfigError("cost grid: obstacle cell index " + std::to_string(i) + " is outside the grid");
  CostGrid g = *this;
  if (cells.empty()) return g;
  // OpenCV's precise transform is the exact one (Felzenszwalb and Huttenlocher's): a cell
  // gets sqrtf(k), k the squared offset in cells to its nearest obstacle cell (tested). A
  // new obstacle lowers that to sqrtf(k) of its own offset where smaller; a cell farther
  // than robot_radius + inflation_band costs 0 whatever its distance, so only the cells
  // within that reach of the new obstacle are visited. The tables by k repeat build()'s
  // arithmetic: the costs come out the same to the bit.
  const double reach = config_.robot_radius + config_.inflation_band;
  const int64_t k_cap = static_cast<int64_t>(width_ - 1) * (width_ - 1) + static_cast<int64_t>(height_ - 1) * (height_ - 1);
  std::vector<float> root;       // by k: the distance in cells
  std::vector<uint8_t> cost_of;  // by k: the cost at that distance
  for (int64_t k = 0; k <= k_cap; ++k) {
    const float r = std::sqrt(static_cast<float>(k));
    if (r * resolution_ > reach) break;
    root.push_back(r);
    cost_of.push_back(costAtDistance(r * resolution_));
  }
  const int64_t k_max = static_cast<int64_t>(root.size()) - 1;
  const int radius = static_cast<int>(std::sqrt(static_cast<double>(k_max)));
  // The window's rows, by |dy|: the offsets dx with dx^2 + dy^2 <= k_max and their
  // distances and costs, laid out along the row.
  std::vector<int> half(static_cast<size_t>(radius) + 1);
  std::vector<size_t> centre(static_cast<size_t>(radius) + 1);  // index of dx = 0
  std::vector<float> row_root;
  std::vector<uint8_t> row_cost;
  for (int dy = 0; dy <= radius; ++dy) {
    int dx = radius;
    while (static_cast<int64_t>(dx) * dx + static_cast<int64_t>(dy) * dy > k_max) --dx;
    half[static_cast<size_t>(dy)] = dx;
    centre[static_cast<size_t>(dy)] = row_root.size() + static_cast<size_t>(dx);
    for (int x = -dx; x <= dx; ++x) {
      const size_t k = static_cast<size_t>(x * x + dy * dy);
      row_root.push_back(root[k]);
      row_cost.push_back(cost_of[k]);
    }
  }
  float* distance = g.cell_distance_.data();
  uint8_t* cost = g.cost_.data();
  for (int32_t m : cells) {
    if (cost[m] == kObstacle) continue;  // a static obstacle or a repeated cell
    cost[m] = kObstacle;
    distance[m] = 0.0f;
    const int mx = m % width_, my = m / width_;
    for (int dy = -radius; dy <= radius; ++dy) {
      const int y = my + dy;
      if (y < 0 || y >= height_) continue;
      const size_t ady = static_cast<size_t>(std::abs(dy));
      const int h = half[ady];
      const int x0 = std::max(0, mx - h), x1 = std::min(width_ - 1, mx + h);
      const float* r = row_root.data() + centre[ady];  // r[dx], dx in [-h, h]
      const uint8_t* c = row_cost.data() + centre[ady];
      float* d = distance + static_cast<size_t>(y) * width_ + mx;  // d[dx]: the cell at mx + dx
      uint8_t* o = cost + static_cast<size_t>(y) * width_ + mx;
      for (int dx = x0 - mx; dx <= x1 - mx; ++dx) {
        if (r[dx] < d[dx]) {
          d[dx] = r[dx];
          o[dx] = c[dx];
        }
      }
    }
  }
  return g;
}

CostGrid CostGrid::fromCosts(int width, int height, double resolution, std::vector<uint8_t> costs) {
  if (width <= 0 || height <= 0 || costs.size() != static_cast<size_t>(width) * height)
    throw ConfigError("cost grid: costs must hold width*height values");
  CostGrid g;
  g.width_ = width;
  g.height_ = height;
  g.resolution_ = resolution;
  g.cost_ = std::move(costs);
  g.cell_distance_.assign(g.cost_.size(), 0.0f);
  return g;
}

bool CostGrid::worldToCell(const Point& p, Cell* c) const {
  if (!std::isfinite(p.x) || !std::isfinite(p.y)) return false;
  const double fx = (p.x - origin_x_) / resolution_, fy = (p.y - origin_y_) / resolution_;
  if (fx < 0.0 || fy < 0.0 || fx >= width_ || fy >= height_) return false;
  c->x = static_cast<int>(fx);
  c->y = static_cast<int>(fy);
  return true;
}

Point CostGrid::cellCenter(const Cell& c) const {
  return {origin_x_ + (c.x + 0.5) * resolution_, origin_y_ + (c.y + 0.5) * resolution_};
}

}  // namespace dln::planning
