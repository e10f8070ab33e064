#include "dln/navstack/costmap.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace dln::navstack {

namespace {

bool positiveFinite(double v) { return std::isfinite(v) && v > 0.0; }

int floorToInt(double v) { return static_cast<int>(std::floor(v)); }

}  // namespace

void CostmapConfig::validate() const {
  if (!positiveFinite(window_width) || !positiveFinite(window_height))
    throw ConfigError("costmap: window_width and window_height must be > 0");
  if (occupied_threshold < 0 || occupied_threshold > 100)
    throw ConfigError("costmap: occupied_threshold must be in 0..100, got " + std::to_string(occupied_threshold));
  if (!positiveFinite(obstacle_range) || !positiveFinite(raytrace_range))
    throw ConfigError("costmap: obstacle_range and raytrace_range must be > 0");
  if (!positiveFinite(footprint.length) || !positiveFinite(footprint.width) ||
      !(std::isfinite(footprint.padding) && footprint.padding >= 0.0))
    throw ConfigError("costmap: footprint length and width must be > 0, padding >= 0");
  if (!(std::isfinite(lethal_radius) && lethal_radius >= 0.0))
    throw ConfigError("costmap: lethal_radius must be >= 0");
  if (!(std::isfinite(inflation_radius) && inflation_radius >= lethal_radius))
    throw ConfigError("costmap: inflation_radius must be >= lethal_radius");
  if (!(std::isfinite(cost_scaling) && cost_scaling >= 0.0)) throw ConfigError("costmap: cost_scaling must be >= 0");
  social.validate();
}

LayeredCostmap::LayeredCostmap(const CostmapConfig& config, const planning::OccupancyGrid& map)
    : config_(config), proxemic_((config.validate(), config.social)) {
  if (map.width <= 0 || map.height <= 0) throw InputError("costmap: the static map needs width, height > 0");
  if (!positiveFinite(map.resolution)) throw InputError("costmap: the static map's resolution must be > 0");
  if (!std::isfinite(map.origin_x) || !std::isfinite(map.origin_y))
    throw InputError("costmap: the static map's origin must be finite");
  if (map.data.size() != static_cast<size_t>(map.width) * map.height)
    throw InputError("costmap: static map data size " + std::to_string(map.data.size()) + " != width*height");
  mw_ = map.width;
  mh_ = map.height;
  res_ = map.resolution;
  inv_res_ = 1.0 / res_;
  mox_ = map.origin_x;
  moy_ = map.origin_y;
  static_obstacle_.resize(map.data.size());
  for (size_t i = 0; i < map.data.size(); ++i) {
    const int8_t v = map.data[i];
    static_obstacle_[i] = (v < 0) ? (config_.unknown_is_obstacle ? 1 : 0) : (v >= config_.occupied_threshold ? 1 : 0);
  }
  marks_.assign(static_obstacle_.size(), 0);
  ww_ = static_cast<int>(std::lround(config_.window_width / res_));
  wh_ = static_cast<int>(std::lround(config_.window_height / res_));
  if (ww_ < 4 || wh_ < 4) throw ConfigError("costmap: the window must span at least 4 cells each way");
  if (static_cast<double>(ww_) * wh_ > 16e6) throw ConfigError("costmap: the window is too large (> 16M cells)");
  const size_t n = static_cast<size_t>(ww_) * wh_;
  dist2_.assign(n, kFar);
  inflation_.assign(n, 0);
  social_.assign(n, 0);
  const int m = std::max(ww_, wh_) + 1;
  edt_f_.resize(static_cast<size_t>(m));
  edt_z_.resize(static_cast<size_t>(m) + 1);
  edt_v_.resize(static_cast<size_t>(m));
  edt_col_.resize(static_cast<size_t>(m));
  hits_.reserve(2048);
  // Inflation by squared distance in cells (the transform's distances are exact integers^2).
  const double r_cells = config_.inflation_radius * inv_res_;
  const size_t lut_n = static_cast<size_t>(std::floor(r_cells * r_cells)) + 1;
  inflation_lut_.resize(lut_n);
  for (size_t k = 0; k < lut_n; ++k) {
    const double d = std::sqrt(static_cast<double>(k)) * res_;
    uint8_t c = 0;
    if (k == 0) c = kObstacle;
    else if (d < config_.lethal_radius) c = kLethal;
    else if (d <= config_.inflation_radius)
      c = static_cast<uint8_t>(std::lround(kMaxBandCost * std::exp(-config_.cost_scaling * (d - config_.lethal_radius))));
    inflation_lut_[k] = c;
  }
  // Until the first update the window is centred on the map, static layer only.
  wcx_ = mw_ / 2 - ww_ / 2;
  wcy_ = mh_ / 2 - wh_ / 2;
  wox_ = mox_ + wcx_ * res_;
  woy_ = moy_ + wcy_ * res_;
  computeWindow();
}

void LayeredCostmap::reset() { std::fill(marks_.begin(), marks_.end(), 0); }

void LayeredCostmap::update(const Pose2& robot, const Pose2& laser, const LaserScan& scan,
                            const std::vector<Person>& people) {
  if (!std::isfinite(robot.x) || !std::isfinite(robot.y) || !std::isfinite(robot.yaw))
    throw InputError("costmap: the robot pose must be finite");
  raytrace(laser, scan);
  if (config_.footprint_clearing) clearFootprint(robot);
  wcx_ = floorToInt((robot.x - mox_) * inv_res_) - ww_ / 2;
  wcy_ = floorToInt((robot.y - moy_) * inv_res_) - wh_ / 2;
  wox_ = mox_ + wcx_ * res_;
  woy_ = moy_ + wcy_ * res_;
  computeWindow();
  rasterizeSocial(people);
}

void LayeredCostmap::raytrace(const Pose2& laser, const LaserScan& scan) {
  if (scan.ranges.empty()) return;
  if (!std::isfinite(scan.angle_min) || !std::isfinite(scan.angle_increment))
    throw InputError("costmap: scan angle_min and angle_increment must be finite");
  if (!std::isfinite(laser.x) || !std::isfinite(laser.y) || !std::isfinite(laser.yaw))
    throw InputError("costmap: the laser pose must be finite");
  const double fx0 = (laser.x - mox_) * inv_res_, fy0 = (laser.y - moy_) * inv_res_;
  if (!(fx0 >= 0.0 && fy0 >= 0.0 && fx0 < mw_ && fy0 < mh_)) return;  // laser outside the map
  const int x0 = static_cast<int>(fx0), y0 = static_cast<int>(fy0);
  const double range_max = scan.range_max > 0.0 ? scan.range_max : std::numeric_limits<double>::infinity();
  const double raytrace = config_.raytrace_range, obstacle = config_.obstacle_range;
  hits_.clear();
  // Beam directions by rotating incrementally (two trig calls per scan), re-anchored every
  // 64 beams against drift.
  const double dc = std::cos(scan.angle_increment), ds = std::sin(scan.angle_increment);
  double c = 0.0, s = 0.0;
  for (size_t i = 0; i < scan.ranges.size(); ++i) {
    if (i % 64 == 0) {
      const double a = laser.yaw + scan.angle_min + static_cast<double>(i) * scan.angle_increment;
      c = std::cos(a);
      s = std::sin(a);
    } else {
      const double nc = c * dc - s * ds;
      s = s * dc + c * ds;
      c = nc;
    }
    const double r = scan.ranges[i];
    if (std::isnan(r) || r == -std::numeric_limits<double>::infinity()) continue;
    if (!(r > scan.range_min)) continue;
    const bool hit = std::isfinite(r) && r < range_max;
    const double len = hit ? std::min(r, raytrace) : raytrace;
    const bool keep_end = hit && r <= raytrace;  // the end cell is the hit cell: not cleared
    const int x1 = floorToInt(fx0 + len * c * inv_res_), y1 = floorToInt(fy0 + len * s * inv_res_);
    // Bresenham from (x0, y0) to (x1, y1), stopping where the ray leaves the map.
    int x = x0, y = y0;
    const int dx = std::abs(x1 - x0), dy = -std::abs(y1 - y0);
    const int sx = x0 < x1 ? 1 : -1, sy = y0 < y1 ? 1 : -1;
    int err = dx + dy;
    while (true) {
      const bool at_end = (x == x1 && y == y1);
      if (at_end && keep_end) break;
      marks_[static_cast<size_t>(y) * mw_ + x] = 0;
      if (at_end) break;
      const int e2 = 2 * err;
      if (e2 >= dy) {
        err += dy;
        x += sx;
      }
      if (e2 <= dx) {
        err += dx;
        y += sy;
      }
      if (x < 0 || y < 0 || x >= mw_ || y >= mh_) break;
    }
    if (hit && r < obstacle) {
      const int hx = floorToInt(fx0 + r * c * inv_res_), hy = floorToInt(fy0 + r * s * inv_res_);
      if (hx >= 0 && hy >= 0 && hx < mw_ && hy < mh_) hits_.push_back(hy * mw_ + hx);
    }
  }
  for (const int32_t idx : hits_) marks_[static_cast<size_t>(idx)] = 1;
}

void LayeredCostmap::clearFootprint(const Pose2& robot) {
  const double hx = 0.5 * config_.footprint.length, hy = 0.5 * config_.footprint.width;
  const double c = std::cos(robot.yaw), s = std::sin(robot.yaw);
  const double ex = std::abs(c) * hx + std::abs(s) * hy, ey = std::abs(s) * hx + std::abs(c) * hy;
  const int x_lo = std::max(0, floorToInt((robot.x - ex - mox_) * inv_res_));
  const int x_hi = std::min(mw_ - 1, floorToInt((robot.x + ex - mox_) * inv_res_));
  const int y_lo = std::max(0, floorToInt((robot.y - ey - moy_) * inv_res_));
  const int y_hi = std::min(mh_ - 1, floorToInt((robot.y + ey - moy_) * inv_res_));
  for (int y = y_lo; y <= y_hi; ++y) {
    for (int x = x_lo; x <= x_hi; ++x) {
      const double px = mox_ + (x + 0.5) * res_ - robot.x, py = moy_ + (y + 0.5) * res_ - robot.y;
      const double a = px * c + py * s, b = -px * s + py * c;
      if (std::abs(a) <= hx && std::abs(b) <= hy) marks_[static_cast<size_t>(y) * mw_ + x] = 0;
    }
  }
}

void LayeredCostmap::computeWindow() {
  // Pass 1, along each window row: squared distance to the nearest obstacle in the row.
  const float far = kFar;
  const uint8_t outside = config_.unknown_is_obstacle ? 1 : 0;
  for (int j = 0; j < wh_; ++j) {
    const int my = wcy_ + j;
    float* row = &dist2_[static_cast<size_t>(j) * ww_];
    const bool row_in = my >= 0 && my < mh_;
    // obstacle flags into row[] as 0 (obstacle) / far
    for (int i = 0; i < ww_; ++i) {
      const int mx = wcx_ + i;
      uint8_t obs = outside;
      if (row_in && mx >= 0 && mx < mw_) {
        const size_t mi = static_cast<size_t>(my) * mw_ + mx;
        obs = static_obstacle_[mi] | marks_[mi];
      }
      row[i] = obs ? 0.0f : far;
    }
    // forward and backward sweeps (distance in cells, then squared)
    float last = -1.0f;  // index of the last obstacle, -1 none
    for (int i = 0; i < ww_; ++i) {
      if (row[i] == 0.0f) last = static_cast<float>(i);
      else if (last >= 0.0f) row[i] = static_cast<float>(i) - last;
    }
    last = -1.0f;
    for (int i = ww_ - 1; i >= 0; --i) {
      if (row[i] == 0.0f) last = static_cast<float>(i);
      else if (last >= 0.0f) row[i] = std::min(row[i], last - static_cast<float>(i));
    }
    for (int i = 0; i < ww_; ++i)
      if (row[i] < far) row[i] = row[i] * row[i];
  }
  // Pass 2, along each column: lower envelope of parabolas (Felzenszwalb & Huttenlocher),
  // built from the finite entries only.
  float* f = edt_col_.data();
  float* z = edt_z_.data();
  int* v = edt_v_.data();
  for (int i = 0; i < ww_; ++i) {
    int k = -1;
    for (int q = 0; q < wh_; ++q) {
      const float fq = dist2_[static_cast<size_t>(q) * ww_ + i];
      f[q] = fq;
      if (fq >= far) continue;
      if (k < 0) {
        k = 0;
        v[0] = q;
        z[0] = -std::numeric_limits<float>::infinity();
        z[1] = std::numeric_limits<float>::infinity();
        continue;
      }
      float sp;
      while (true) {
        const int p = v[k];
        sp = ((fq + static_cast<float>(q) * q) - (f[p] + static_cast<float>(p) * p)) / (2.0f * (q - p));
        if (sp <= z[k] && k > 0) --k;
        else break;
      }
      if (sp <= z[k]) {  // k == 0 and z[0] = -inf: cannot happen, kept for safety
        v[0] = q;
        continue;
      }
      ++k;
      v[k] = q;
      z[k] = sp;
      z[k + 1] = std::numeric_limits<float>::infinity();
    }
    if (k < 0) continue;  // no obstacle in this column's row distances: stays far
    k = 0;
    for (int q = 0; q < wh_; ++q) {
      while (z[k + 1] < static_cast<float>(q)) ++k;
      const float d = static_cast<float>(q - v[k]);
      dist2_[static_cast<size_t>(q) * ww_ + i] = d * d + f[v[k]];
    }
  }
  const size_t lut_n = inflation_lut_.size();
  const size_t n = dist2_.size();
  for (size_t i = 0; i < n; ++i) {
    const float d2 = dist2_[i];
    inflation_[i] = d2 < static_cast<float>(lut_n) ? inflation_lut_[static_cast<size_t>(d2)] : 0;
  }
}

void LayeredCostmap::rasterizeSocial(const std::vector<Person>& people) {
  std::fill(social_.begin(), social_.end(), 0);
  if (!config_.rasterize_social) return;
  for (const Person& person : people) {
    if (!std::isfinite(person.x) || !std::isfinite(person.y) || !std::isfinite(person.vx) ||
        !std::isfinite(person.vy))
      continue;
    const ProxemicModel::Prepared p = proxemic_.prepare(person);
    const int i_lo = std::max(0, floorToInt((p.x - p.radius - wox_) * inv_res_));
    const int i_hi = std::min(ww_ - 1, floorToInt((p.x + p.radius - wox_) * inv_res_));
    const int j_lo = std::max(0, floorToInt((p.y - p.radius - woy_) * inv_res_));
    const int j_hi = std::min(wh_ - 1, floorToInt((p.y + p.radius - woy_) * inv_res_));
    for (int j = j_lo; j <= j_hi; ++j) {
      const double y = woy_ + (j + 0.5) * res_;
      uint8_t* row = &social_[static_cast<size_t>(j) * ww_];
      for (int i = i_lo; i <= i_hi; ++i) {
        const double c = proxemic_.eval(p, wox_ + (i + 0.5) * res_, y);
        if (c <= 0.0) continue;
        const auto q = static_cast<uint8_t>(std::min(252.0, c + 0.5));
        if (q > row[i]) row[i] = q;
      }
    }
  }
}

uint8_t LayeredCostmap::cost(double x, double y) const {
  const int idx = windowIndex(x, y);
  if (idx < 0) return kNoInformation;
  return std::max(inflation_[static_cast<size_t>(idx)], social_[static_cast<size_t>(idx)]);
}

uint8_t LayeredCostmap::inflationCost(double x, double y) const {
  const int idx = windowIndex(x, y);
  return idx < 0 ? kNoInformation : inflation_[static_cast<size_t>(idx)];
}

uint8_t LayeredCostmap::socialCostAt(double x, double y) const {
  const int idx = windowIndex(x, y);
  return idx < 0 ? 0 : social_[static_cast<size_t>(idx)];
}

double LayeredCostmap::obstacleDistance(double x, double y) const {
  const int idx = windowIndex(x, y);
  if (idx < 0) return 0.0;
  return std::sqrt(static_cast<double>(dist2_[static_cast<size_t>(idx)])) * res_;
}

double LayeredCostmap::socialCost(double x, double y, const std::vector<Person>& people) const {
  return navstack::socialCost(config_.social, people, x, y);
}

bool LayeredCostmap::isMarked(double x, double y) const {
  const double fx = (x - mox_) * inv_res_, fy = (y - moy_) * inv_res_;
  if (!(fx >= 0.0 && fy >= 0.0 && fx < mw_ && fy < mh_)) return false;
  return marks_[static_cast<size_t>(fy) * mw_ + static_cast<size_t>(fx)] != 0;
}

bool LayeredCostmap::circleInCollision(double x, double y, double radius) const {
  const int idx = windowIndex(x, y);
  if (idx < 0) return true;
  const double e = 0.70710678118654752 * res_;
  return std::sqrt(static_cast<double>(dist2_[static_cast<size_t>(idx)])) * res_ - e < radius;
}

bool LayeredCostmap::footprintInCollision(const Pose2& pose, const Footprint& fp) const {
  return rectCollides(pose.x, pose.y, std::cos(pose.yaw), std::sin(pose.yaw), 0.5 * fp.length + fp.padding,
                      0.5 * fp.width + fp.padding);
}

// Recursive subdivision against the distance field: a (sub-)rectangle is free when the
// nearest obstacle is beyond its circumscribed circle, in collision when an obstacle lies
// within its inscribed circle, else it is halved along its longer side; a piece no larger
// than a cell that is still undecided counts as a collision.
bool LayeredCostmap::rectCollides(double cx, double cy, double c, double s, double hx, double hy) const {
  struct Piece {
    double x, y, hx, hy;
  };
  constexpr int kStack = 64;
  Piece stack[kStack];
  int top = 0;
  stack[top++] = {cx, cy, hx, hy};
  const double e = 0.70710678118654752 * res_;
  const double min_half = 0.5 * res_;
  while (top > 0) {
    const Piece p = stack[--top];
    const int idx = windowIndex(p.x, p.y);
    if (idx < 0) return true;
    const float d2 = dist2_[static_cast<size_t>(idx)];
    if (d2 >= kFar) continue;
    const double d = std::sqrt(static_cast<double>(d2)) * res_;
    const double h2 = p.hx * p.hx + p.hy * p.hy;
    if (d - e >= 0.0 && (d - e) * (d - e) >= h2) continue;
    if (d + e < std::min(p.hx, p.hy)) return true;
    if (std::max(p.hx, p.hy) <= min_half) return true;
    if (top + 2 > kStack) return true;
    if (p.hx >= p.hy) {
      const double h = 0.5 * p.hx;
      stack[top++] = {p.x + c * h, p.y + s * h, h, p.hy};
      stack[top++] = {p.x - c * h, p.y - s * h, h, p.hy};
    } else {
      const double h = 0.5 * p.hy;
      stack[top++] = {p.x - s * h, p.y + c * h, p.hx, h};
      stack[top++] = {p.x + s * h, p.y - c * h, p.hx, h};
    }
  }
  return false;
}

planning::OccupancyGrid LayeredCostmap::windowAsOccupancy(Layer layer) const {
  planning::OccupancyGrid g;
  g.width = ww_;
  g.height = wh_;
  g.resolution = res_;
  g.origin_x = wox_;
  g.origin_y = woy_;
  g.data.resize(static_cast<size_t>(ww_) * wh_);
  for (size_t i = 0; i < g.data.size(); ++i) {
    uint8_t c = 0;
    switch (layer) {
      case Layer::Combined: c = std::max(inflation_[i], social_[i]); break;
      case Layer::Inflation: c = inflation_[i]; break;
      case Layer::Social: c = social_[i]; break;
      case Layer::Obstacles: c = dist2_[i] == 0.0f ? kObstacle : 0; break;
    }
    int8_t o;
    if (c == 0) o = 0;
    else if (c >= kObstacle) o = 100;
    else if (c == kLethal) o = 99;
    else o = static_cast<int8_t>(1 + (97 * (c - 1)) / 251);
    g.data[i] = o;
  }
  return g;
}

}  // namespace dln::navstack
