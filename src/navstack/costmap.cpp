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
  if (!(std::isfinite(people_clearing_radius) && people_clearing_radius >= 0.0 && people_clearing_radius <= 3.0))
    throw ConfigError("costmap: people_clearing_radius must be in [0, 3] m");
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
  cells_.resize(map.data.size());
  for (size_t i = 0; i < map.data.size(); ++i) {
    const int8_t v = map.data[i];
    const bool obstacle = (v < 0) ? config_.unknown_is_obstacle : (v >= config_.occupied_threshold);
    cells_[i] = obstacle ? kStaticBit : 0;
  }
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
  edt_obs_.resize(static_cast<size_t>(m));
  edt_col_.resize(static_cast<size_t>(m));
  hits_.reserve(2048);
  cap_cells_ = static_cast<int>(std::ceil(std::max(config_.inflation_radius, 1.0) * inv_res_)) + 2;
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

void LayeredCostmap::reset() {
  for (uint8_t& c : cells_) c &= static_cast<uint8_t>(~kMarkBit);
  people_.clear();
  prev_people_.clear();
  social_dirty_ = true;
  computeWindow();
}

void LayeredCostmap::update(const Pose2& robot, const Pose2& laser, const LaserScan& scan,
                            const std::vector<Person>& people) {
  if (!std::isfinite(robot.x) || !std::isfinite(robot.y) || !std::isfinite(robot.yaw))
    throw InputError("costmap: the robot pose must be finite");
  prev_people_.swap(people_);
  people_.clear();
  for (const Person& p : people)
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.vx) && std::isfinite(p.vy)) people_.push_back(p);
  hits_.clear();
  raytrace(laser, scan);  // clears along the rays, collects the hits in hits_
  if (config_.people_clearing_radius > 0.0) clearPeopleTrails();
  for (const int32_t idx : hits_) cells_[static_cast<size_t>(idx)] |= kMarkBit;
  if (config_.footprint_clearing) clearFootprint(robot);
  wcx_ = floorToInt((robot.x - mox_) * inv_res_) - ww_ / 2;
  wcy_ = floorToInt((robot.y - moy_) * inv_res_) - wh_ / 2;
  wox_ = mox_ + wcx_ * res_;
  woy_ = moy_ + wcy_ * res_;
  computeWindow();
  social_dirty_ = true;
}

// Marks within people_clearing_radius of where a person was at the last update, and not
// within it of anyone now, are that person's trail: cleared (this scan's hits re-mark).
void LayeredCostmap::clearPeopleTrails() {
  const double r = config_.people_clearing_radius, r2 = r * r;
  const int reach = static_cast<int>(std::ceil(r * inv_res_));
  for (const Person& old : prev_people_) {
    const int cx = floorToInt((old.x - mox_) * inv_res_), cy = floorToInt((old.y - moy_) * inv_res_);
    for (int y = std::max(0, cy - reach); y <= std::min(mh_ - 1, cy + reach); ++y) {
      for (int x = std::max(0, cx - reach); x <= std::min(mw_ - 1, cx + reach); ++x) {
        const double px = mox_ + (x + 0.5) * res_, py = moy_ + (y + 0.5) * res_;
        if ((px - old.x) * (px - old.x) + (py - old.y) * (py - old.y) > r2) continue;
        bool near_now = false;
        for (const Person& now : people_)
          near_now = near_now || (px - now.x) * (px - now.x) + (py - now.y) * (py - now.y) <= r2;
        if (!near_now) cells_[static_cast<size_t>(y) * mw_ + x] &= static_cast<uint8_t>(~kMarkBit);
      }
    }
  }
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
    double len = (hit ? std::min(r, raytrace) : raytrace) * inv_res_;  // cells
    bool keep_end = hit && r <= raytrace;  // the end cell is the hit cell: not cleared
    // clip to the map (so the walk needs no bounds checks)
    constexpr double kInside = 1e-6;
    if (c > 0.0) len = std::min(len, (mw_ - kInside - fx0) / c);
    else if (c < 0.0) len = std::min(len, (fx0 - kInside) / -c);
    if (s > 0.0) len = std::min(len, (mh_ - kInside - fy0) / s);
    else if (s < 0.0) len = std::min(len, (fy0 - kInside) / -s);
    const int x1 = std::clamp(floorToInt(fx0 + len * c), 0, mw_ - 1);
    const int y1 = std::clamp(floorToInt(fy0 + len * s), 0, mh_ - 1);
    if (keep_end && (x1 != floorToInt(fx0 + r * inv_res_ * c) || y1 != floorToInt(fy0 + r * inv_res_ * s)))
      keep_end = false;  // clipped: the hit lies outside the map
    // Bresenham from (x0, y0) to (x1, y1), one step along the major axis per iteration
    const int adx = std::abs(x1 - x0), ady = std::abs(y1 - y0);
    const int sx = x0 < x1 ? 1 : -1, sy = y0 < y1 ? mw_ : -mw_;
    int idx = y0 * mw_ + x0;
    uint8_t* cells = cells_.data();
    constexpr uint8_t keep = static_cast<uint8_t>(~kMarkBit);
    if (adx >= ady) {
      int err = adx / 2;
      for (int n = adx; n > 0; --n) {
        cells[idx] &= keep;
        idx += sx;
        err -= ady;
        const int wrap = err >> 31;  // -1 when err < 0
        idx += wrap & sy;
        err += wrap & adx;
      }
    } else {
      int err = ady / 2;
      for (int n = ady; n > 0; --n) {
        cells[idx] &= keep;
        idx += sy;
        err -= adx;
        const int wrap = err >> 31;
        idx += wrap & sx;
        err += wrap & ady;
      }
    }
    if (!keep_end) cells[idx] &= static_cast<uint8_t>(~kMarkBit);
    if (hit && r < obstacle) {
      const int hx = floorToInt(fx0 + r * inv_res_ * c), hy = floorToInt(fy0 + r * inv_res_ * s);
      if (hx >= 0 && hy >= 0 && hx < mw_ && hy < mh_) hits_.push_back(hy * mw_ + hx);
    }
  }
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
      if (std::abs(a) <= hx && std::abs(b) <= hy) cells_[static_cast<size_t>(y) * mw_ + x] &= static_cast<uint8_t>(~kMarkBit);
    }
  }
}

void LayeredCostmap::computeWindow() {
  // Pass 1, along each window row: squared distance to the nearest obstacle in the row
  // (kFar beyond the cap), branch-free sweeps on integers.
  const float far = kFar;
  const uint8_t outside = config_.unknown_is_obstacle ? 1 : 0;
  const int big = 1 << 20;
  const int cap = cap_cells_;
  int* g = edt_v_.data();  // scratch (re-used as the envelope's index array in pass 2)
  uint8_t* obs = edt_obs_.data();
  for (int j = 0; j < wh_; ++j) {
    const int my = wcy_ + j;
    float* row = &dist2_[static_cast<size_t>(j) * ww_];
    if (my < 0 || my >= mh_) {
      std::fill(obs, obs + ww_, outside);
    } else {
      const uint8_t* src = &cells_[static_cast<size_t>(my) * mw_];
      const int lo = std::clamp(-wcx_, 0, ww_), hi = std::clamp(mw_ - wcx_, 0, ww_);
      std::fill(obs, obs + lo, outside);
      for (int i = lo; i < hi; ++i) obs[i] = src[wcx_ + i] != 0;
      std::fill(obs + hi, obs + ww_, outside);
    }
    int d = big;
    for (int i = 0; i < ww_; ++i) {
      d = obs[i] ? 0 : d + 1;
      g[i] = d;
    }
    d = big;
    for (int i = ww_ - 1; i >= 0; --i) {
      d = obs[i] ? 0 : d + 1;
      const int m = std::min(g[i], d);
      row[i] = m <= cap ? static_cast<float>(m * m) : far;
    }
  }
  // Pass 2, along each column: lower envelope of parabolas (Felzenszwalb & Huttenlocher),
  // built from the finite entries only.
  const float cap2 = static_cast<float>(cap_cells_) * static_cast<float>(cap_cells_);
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
      const float d2 = d * d + f[v[k]];
      dist2_[static_cast<size_t>(q) * ww_ + i] = d2 <= cap2 ? d2 : far;
    }
  }
  const size_t lut_n = inflation_lut_.size();
  const size_t n = dist2_.size();
  for (size_t i = 0; i < n; ++i) {
    const float d2 = dist2_[i];
    inflation_[i] = d2 < static_cast<float>(lut_n) ? inflation_lut_[static_cast<size_t>(d2)] : 0;
  }
}

void LayeredCostmap::rasterizeSocial() const {
  social_dirty_ = false;
  std::fill(social_.begin(), social_.end(), 0);
  if (!config_.rasterize_social) return;
  for (const Person& person : people_) {
    const ProxemicModel::Prepared p = proxemic_.prepare(person);
    const int j_lo = std::max(0, floorToInt((p.y - p.radius - woy_) * inv_res_));
    const int j_hi = std::min(wh_ - 1, floorToInt((p.y + p.radius - woy_) * inv_res_));
    for (int j = j_lo; j <= j_hi; ++j) {
      const double y = woy_ + (j + 0.5) * res_;
      double x_lo, x_hi;
      if (!proxemic_.rowSpan(p, y, &x_lo, &x_hi)) continue;
      const int i_lo = std::max(0, floorToInt((x_lo - wox_) * inv_res_ - 0.5));
      const int i_hi = std::min(ww_ - 1, floorToInt((x_hi - wox_) * inv_res_ + 0.5));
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
  if (social_dirty_) rasterizeSocial();
  return std::max(inflation_[static_cast<size_t>(idx)], social_[static_cast<size_t>(idx)]);
}

uint8_t LayeredCostmap::inflationCost(double x, double y) const {
  const int idx = windowIndex(x, y);
  return idx < 0 ? kNoInformation : inflation_[static_cast<size_t>(idx)];
}

uint8_t LayeredCostmap::socialCostAt(double x, double y) const {
  const int idx = windowIndex(x, y);
  if (idx < 0) return 0;
  if (social_dirty_) rasterizeSocial();
  return social_[static_cast<size_t>(idx)];
}

double LayeredCostmap::obstacleDistance(double x, double y) const {
  const int idx = windowIndex(x, y);
  if (idx < 0) return 0.0;
  const float d2 = dist2_[static_cast<size_t>(idx)];
  if (d2 >= kFar) return std::numeric_limits<double>::infinity();
  return std::sqrt(static_cast<double>(d2)) * res_;
}

double LayeredCostmap::socialCost(double x, double y, const std::vector<Person>& people) const {
  return navstack::socialCost(config_.social, people, x, y);
}

bool LayeredCostmap::isMarked(double x, double y) const {
  const double fx = (x - mox_) * inv_res_, fy = (y - moy_) * inv_res_;
  if (!(fx >= 0.0 && fy >= 0.0 && fx < mw_ && fy < mh_)) return false;
  return (cells_[static_cast<size_t>(fy) * mw_ + static_cast<size_t>(fx)] & kMarkBit) != 0;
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
  if (social_dirty_) rasterizeSocial();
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

namespace dln::navstack {

planning::OccupancyGrid LayeredCostmap::mapWithObstacles(bool window_marks_only) const {
  planning::OccupancyGrid g;
  g.width = mw_;
  g.height = mh_;
  g.resolution = res_;
  g.origin_x = mox_;
  g.origin_y = moy_;
  g.data.resize(cells_.size());
  if (!window_marks_only) {
    for (size_t i = 0; i < cells_.size(); ++i) g.data[i] = cells_[i] ? 100 : 0;
    return g;
  }
  for (size_t i = 0; i < cells_.size(); ++i) g.data[i] = (cells_[i] & kStaticBit) ? 100 : 0;
  for (int y = std::max(0, wcy_); y < std::min(mh_, wcy_ + wh_); ++y)
    for (int x = std::max(0, wcx_); x < std::min(mw_, wcx_ + ww_); ++x) {
      const size_t i = static_cast<size_t>(y) * mw_ + x;
      if (cells_[i] & kMarkBit) g.data[i] = 100;
    }
  return g;
}

}  // namespace dln::navstack
