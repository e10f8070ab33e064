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
  // Obstacles are the zero pixels of the distance transform's input.
  cv::Mat free_mask(height_, width_, CV_8UC1);
  for (int r = 0; r < height_; ++r) {
    for (int c = 0; c < width_; ++c) {
      const int8_t v = grid.data[static_cast<size_t>(r) * width_ + c];
      const bool obstacle = (v < 0) ? config.unknown_is_obstacle : (v >= config.occupied_threshold);
      free_mask.at<uint8_t>(r, c) = obstacle ? 0 : 255;
    }
  }
  cv::Mat dist;
  cv::distanceTransform(free_mask, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);  // exact Euclidean
  cost_.resize(static_cast<size_t>(width_) * height_);
  distance_.resize(cost_.size());
  const double band_end = config.robot_radius + config.inflation_band;
  for (int r = 0; r < height_; ++r) {
    for (int c = 0; c < width_; ++c) {
      const size_t i = static_cast<size_t>(r) * width_ + c;
      const double d = dist.at<float>(r, c) * resolution_;
      distance_[i] = static_cast<float>(d);
      uint8_t cost = 0;
      if (free_mask.at<uint8_t>(r, c) == 0) {
        cost = kObstacle;
      } else if (d < config.robot_radius) {
        cost = kLethal;
      } else if (d <= band_end) {
        cost = static_cast<uint8_t>(std::lround(kMaxBandCost * std::exp(-config.cost_scaling * (d - config.robot_radius))));
      }
      cost_[i] = cost;
    }
  }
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
