#include "dln/planning/cost_grid.hpp"

#include <cmath>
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
  distance_.resize(cost_.size());
  for (int r = 0; r < height_; ++r) {
    const float* drow = dist.ptr<float>(r);
    for (int c = 0; c < width_; ++c) {
      const size_t i = static_cast<size_t>(r) * width_ + c;
      const double d = drow[c] * resolution_;
      distance_[i] = static_cast<float>(d);
      cost_[i] = obstacle[i] ? kObstacle : costAtDistance(d);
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

CostGrid CostGrid::fromCosts(int width, int height, double resolution, std::vector<uint8_t> costs) {
  if (width <= 0 || height <= 0 || costs.size() != static_cast<size_t>(width) * height)
    throw ConfigError("cost grid: costs must hold width*height values");
  CostGrid g;
  g.width_ = width;
  g.height_ = height;
  g.resolution_ = resolution;
  g.cost_ = std::move(costs);
  g.distance_.assign(g.cost_.size(), 0.0f);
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
