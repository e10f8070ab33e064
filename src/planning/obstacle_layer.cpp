#include "dln/planning/obstacle_layer.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>

namespace dln::planning {

ObstacleLayer::ObstacleLayer(const CostGrid& grid, ObstacleLayerConfig config)
    : config_(config),
      width_(grid.width()),
      height_(grid.height()),
      resolution_(grid.resolution()),
      origin_x_(grid.originX()),
      origin_y_(grid.originY()) {
  auto positive = [](double v) { return std::isfinite(v) && v >= 0.0; };
  if (!positive(config.mark_range) || !positive(config.clear_range) || !positive(config.static_margin) ||
      !positive(config.person_radius) || !positive(config.persistence) || config.beam_stride < 1)
    throw ConfigError("obstacle layer: ranges, margins, radii and persistence must be >= 0, beam_stride >= 1");
  const size_t n = static_cast<size_t>(width_) * height_;
  static_distance_.resize(n);
  for (int y = 0; y < height_; ++y)
    for (int x = 0; x < width_; ++x) static_distance_[index({x, y})] = static_cast<float>(grid.obstacleDistance({x, y}));
  slot_.assign(n, -1);
  lethal_.assign(n, 0);
  // The lethal disc: cells whose centre is closer than the robot's radius to the mark's
  // centre, as CostGrid counts a cell lethal.
  const double r = grid.config().robot_radius;
  const int k = static_cast<int>(std::ceil(r / resolution_));
  for (int dy = -k; dy <= k; ++dy)
    for (int dx = -k; dx <= k; ++dx)
      if (std::hypot(dx, dy) * resolution_ < r) disc_cells_.push_back({dx, dy});
  for (const Cell& d : disc_cells_) disc_.push_back(d.y * width_ + d.x);
}

void ObstacleLayer::stampLethal(size_t i, int delta) {
  const int cx = static_cast<int>(i % width_), cy = static_cast<int>(i / width_);
  for (size_t k = 0; k < disc_cells_.size(); ++k) {
    const int x = cx + disc_cells_[k].x, y = cy + disc_cells_[k].y;
    if (x < 0 || y < 0 || x >= width_ || y >= height_) continue;
    lethal_[i + disc_[k]] = static_cast<uint16_t>(lethal_[i + disc_[k]] + delta);
  }
}

void ObstacleLayer::mark(size_t i, double stamp) {
  if (slot_[i] >= 0) {
    last_hit_[slot_[i]] = stamp;
    return;
  }
  slot_[i] = static_cast<int32_t>(marked_.size());
  marked_.push_back(static_cast<int32_t>(i));
  last_hit_.push_back(stamp);
  stampLethal(i, +1);
}

void ObstacleLayer::unmark(size_t i) {
  const int32_t s = slot_[i];
  if (s < 0) return;
  stampLethal(i, -1);
  // swap with the last entry and pop
  const int32_t last = marked_.back();
  marked_[s] = last;
  last_hit_[s] = last_hit_.back();
  slot_[last] = s;
  marked_.pop_back();
  last_hit_.pop_back();
  slot_[i] = -1;
}

// Bresenham from `from` to `to`, clearing every cell on the way but `to` itself.
void ObstacleLayer::clearRay(const Cell& from, const Cell& to) {
  int x = from.x, y = from.y;
  const int dx = std::abs(to.x - x), dy = -std::abs(to.y - y);
  const int sx = x < to.x ? 1 : -1, sy = y < to.y ? 1 : -1;
  int err = dx + dy;
  while (x != to.x || y != to.y) {
    if (x >= 0 && y >= 0 && x < width_ && y < height_) {
      const size_t i = index({x, y});
      if (slot_[i] >= 0) unmark(i);
    }
    const int e2 = 2 * err;
    if (e2 >= dy) {
      err += dy;
      x += sx;
    }
    if (e2 <= dx) {
      err += dx;
      y += sy;
    }
  }
}

void ObstacleLayer::addScan(const ScanView& scan, const std::vector<Point>& people) {
  expire(scan.stamp);
  const auto cellOf = [this](double wx, double wy) {
    return Cell{static_cast<int>(std::floor((wx - origin_x_) / resolution_)),
                static_cast<int>(std::floor((wy - origin_y_) / resolution_))};
  };
  const Cell sensor = cellOf(scan.x, scan.y);
  const double person_r2 = config_.person_radius * config_.person_radius;
  for (size_t b = 0; b < scan.count; b += static_cast<size_t>(config_.beam_stride)) {
    const float r = scan.ranges[b];
    bool hit = std::isfinite(r) && r >= scan.range_min && r < scan.range_max;
    double reach;
    if (hit) {
      reach = r;
    } else if (r == INFINITY || (std::isfinite(r) && r >= scan.range_max)) {
      reach = std::min(config_.clear_range, static_cast<double>(scan.range_max));  // nothing within range
    } else {
      continue;  // NaN, -inf or below range_min: no information
    }
    const double a = scan.yaw + scan.angle_min + static_cast<double>(b) * scan.angle_increment;
    const double c = std::cos(a), s = std::sin(a);
    const double clear_to = std::min(reach, config_.clear_range);
    const Cell end = cellOf(scan.x + c * clear_to, scan.y + s * clear_to);
    clearRay(sensor, end);
    if (!hit || r >= config_.mark_range) continue;
    const double hx = scan.x + c * r, hy = scan.y + s * r;
    const Cell h = cellOf(hx, hy);
    if (h.x < 0 || h.y < 0 || h.x >= width_ || h.y >= height_) continue;
    const size_t i = index(h);
    if (static_distance_[i] <= config_.static_margin) continue;  // the static map has it
    bool person = false;
    for (const Point& p : people)
      if ((p.x - hx) * (p.x - hx) + (p.y - hy) * (p.y - hy) < person_r2) {
        person = true;
        break;
      }
    if (!person) mark(i, scan.stamp);
  }
}

void ObstacleLayer::expire(double now) {
  if (config_.persistence <= 0.0) return;
  for (size_t k = marked_.size(); k-- > 0;)
    if (now - last_hit_[k] > config_.persistence) unmark(static_cast<size_t>(marked_[k]));
}

bool ObstacleLayer::blocks(const std::vector<Point>& path, size_t from, Point* where) const {
  for (size_t k = from; k < path.size(); ++k) {
    const double fx = (path[k].x - origin_x_) / resolution_, fy = (path[k].y - origin_y_) / resolution_;
    if (!(fx >= 0.0 && fy >= 0.0 && fx < width_ && fy < height_)) continue;
    if (lethal_[index({static_cast<int>(fx), static_cast<int>(fy)})] > 0) {
      if (where) *where = path[k];
      return true;
    }
  }
  return false;
}

CostGrid ObstacleLayer::combined(const CostGrid& static_grid) const {
  if (static_grid.width() != width_ || static_grid.height() != height_)
    throw ConfigError("obstacle layer: the static grid is " + std::to_string(static_grid.width()) + "x" +
                      std::to_string(static_grid.height()) + ", the layer " + std::to_string(width_) + "x" +
                      std::to_string(height_));
  return static_grid.withObstacleCells(marked_);
}

void ObstacleLayer::clear() {
  while (!marked_.empty()) unmark(static_cast<size_t>(marked_.back()));
}

}  // namespace dln::planning
