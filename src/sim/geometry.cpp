#include "dln/sim/geometry.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace dln::sim {

double rayCircle(const Vec2& origin, const Vec2& dir, const Circle& circle) {
  const double ox = origin.x - circle.center.x;
  const double oy = origin.y - circle.center.y;
  const double c = ox * ox + oy * oy - circle.radius * circle.radius;
  if (c <= 0.0) return 0.0;
  const double b = ox * dir.x + oy * dir.y;
  if (b >= 0.0) return kInf;  // outside and pointing away
  const double disc = b * b - c;
  if (disc < 0.0) return kInf;
  return -b - std::sqrt(disc);
}

double rayBox(const Vec2& origin, const Vec2& dir, const OrientedBox& box) {
  // Slab test in the box frame.
  const double cs = std::cos(box.yaw), sn = std::sin(box.yaw);
  const double rx = origin.x - box.center.x, ry = origin.y - box.center.y;
  const double px = cs * rx + sn * ry, py = -sn * rx + cs * ry;
  const double dx = cs * dir.x + sn * dir.y, dy = -sn * dir.x + cs * dir.y;
  double t_enter = -kInf, t_exit = kInf;
  const double p[2] = {px, py}, d[2] = {dx, dy}, h[2] = {box.hx, box.hy};
  for (int axis = 0; axis < 2; ++axis) {
    if (std::abs(d[axis]) < 1e-15) {
      if (std::abs(p[axis]) > h[axis]) return kInf;
      continue;
    }
    double t0 = (-h[axis] - p[axis]) / d[axis];
    double t1 = (h[axis] - p[axis]) / d[axis];
    if (t0 > t1) std::swap(t0, t1);
    t_enter = std::max(t_enter, t0);
    t_exit = std::min(t_exit, t1);
    if (t_enter > t_exit) return kInf;
  }
  if (t_exit < 0.0) return kInf;
  return std::max(t_enter, 0.0);
}

Vec2 closestPointOnBox(const OrientedBox& box, const Vec2& p) {
  const double cs = std::cos(box.yaw), sn = std::sin(box.yaw);
  const double rx = p.x - box.center.x, ry = p.y - box.center.y;
  const double lx = std::clamp(cs * rx + sn * ry, -box.hx, box.hx);
  const double ly = std::clamp(-sn * rx + cs * ry, -box.hy, box.hy);
  return {box.center.x + cs * lx - sn * ly, box.center.y + sn * lx + cs * ly};
}

Vec2 closestPointOnCircle(const Circle& circle, const Vec2& p) {
  const double dx = p.x - circle.center.x, dy = p.y - circle.center.y;
  const double d = std::hypot(dx, dy);
  if (d <= circle.radius) return p;
  return {circle.center.x + dx / d * circle.radius, circle.center.y + dy / d * circle.radius};
}

StaticGrid::StaticGrid(const scenario::OccupancyMap& map)
    : resolution_(map.resolution),
      origin_x_(map.origin_x),
      origin_y_(map.origin_y),
      width_(map.width),
      height_(map.height),
      blocked_(static_cast<size_t>(map.width) * map.height, 0) {
  cv::Mat free_mask(height_, width_, CV_8UC1);
  for (int r = 0; r < height_; ++r) {
    for (int c = 0; c < width_; ++c) {
      const bool blocked = map.at(c, r) != scenario::OccupancyMap::kFree;
      blocked_[static_cast<size_t>(r) * width_ + c] = blocked ? 1 : 0;
      free_mask.at<uint8_t>(r, c) = blocked ? 0 : 255;
    }
  }
  cv::Mat dist, labels;
  cv::distanceTransform(free_mask, dist, labels, cv::DIST_L2, cv::DIST_MASK_5, cv::DIST_LABEL_PIXEL);
  // Labels number the zero (blocked) pixels in scan order; map them back to cells.
  std::vector<int32_t> label_to_index(1, -1);
  for (int r = 0; r < height_; ++r)
    for (int c = 0; c < width_; ++c)
      if (free_mask.at<uint8_t>(r, c) == 0) label_to_index.push_back(r * width_ + c);
  clearance_.resize(blocked_.size());
  nearest_index_.resize(blocked_.size());
  const bool any_blocked = label_to_index.size() > 1;
  for (int r = 0; r < height_; ++r) {
    for (int c = 0; c < width_; ++c) {
      const size_t i = static_cast<size_t>(r) * width_ + c;
      // DIST_MASK_5 is approximate (error < 2%); subtract a margin so the step stays safe.
      clearance_[i] = any_blocked ? dist.at<float>(r, c) * 0.97f : 1e9f;
      const int label = labels.at<int32_t>(r, c);
      nearest_index_[i] = (any_blocked && label > 0 && label < static_cast<int>(label_to_index.size()))
                              ? label_to_index[label] : -1;
    }
  }
  rects_ = blockedRectangles();
}

void StaticGrid::castFan(const Vec2& origin, double first_angle, double increment, const std::vector<Vec2>& dirs,
                         double max_range, std::vector<double>& ranges) const {
  const int beams = static_cast<int>(dirs.size());
  ranges.assign(dirs.size(), kInf);
  // Outside the grid everything blocks.
  if (origin.x <= origin_x_ || origin.y <= origin_y_ || origin.x >= origin_x_ + width_ * resolution_ ||
      origin.y >= origin_y_ + height_ * resolution_) {
    ranges.assign(dirs.size(), 0.0);
    return;
  }
  std::vector<double> inv_x(dirs.size()), inv_y(dirs.size());
  for (int i = 0; i < beams; ++i) {
    inv_x[i] = dirs[i].x != 0.0 ? 1.0 / dirs[i].x : kInf;
    inv_y[i] = dirs[i].y != 0.0 ? 1.0 / dirs[i].y : kInf;
  }
  const double span = increment * (beams - 1);
  auto wrap = [](double a) { return std::remainder(a, 2.0 * M_PI); };
  for (const Rect& r : rects_) {
    const double nx = std::clamp(origin.x, r.x0, r.x1), ny = std::clamp(origin.y, r.y0, r.y1);
    const double near = std::hypot(nx - origin.x, ny - origin.y);
    if (near > max_range) continue;
    int first = 0, last = beams - 1;
    if (near > 0.0 && increment > 0.0) {
      // Angular extent seen from the origin (< pi since the origin is outside).
      const double center = std::atan2(0.5 * (r.y0 + r.y1) - origin.y, 0.5 * (r.x0 + r.x1) - origin.x);
      double lo = kInf, hi = -kInf;
      const double cx[4] = {r.x0, r.x1, r.x1, r.x0}, cy[4] = {r.y0, r.y0, r.y1, r.y1};
      for (int k = 0; k < 4; ++k) {
        const double rel = wrap(std::atan2(cy[k] - origin.y, cx[k] - origin.x) - center);
        lo = std::min(lo, rel);
        hi = std::max(hi, rel);
      }
      const double start = wrap(center + lo - first_angle);  // relative to beam 0, in (-pi, pi]
      double a0 = start < -1e-12 ? start + 2.0 * M_PI : start;
      double a1 = a0 + (hi - lo);
      // The fan covers [0, span]; an extent that wraps past 2*pi may re-enter at 0.
      auto scan_range = [&](double from, double to) {
        if (to < 0.0 || from > span) return;
        const int i0 = std::max(0, static_cast<int>(std::floor(from / increment)));
        const int i1 = std::min(beams - 1, static_cast<int>(std::ceil(to / increment)));
        for (int i = i0; i <= i1; ++i) {
          double t0 = (r.x0 - origin.x) * inv_x[i], t1 = (r.x1 - origin.x) * inv_x[i];
          if (t0 > t1) std::swap(t0, t1);
          double u0 = (r.y0 - origin.y) * inv_y[i], u1 = (r.y1 - origin.y) * inv_y[i];
          if (u0 > u1) std::swap(u0, u1);
          const double enter = std::max(t0, u0), exit = std::min(t1, u1);
          if (enter <= exit && exit >= 0.0 && enter < ranges[i]) ranges[i] = std::max(enter, 0.0);
        }
      };
      scan_range(a0, a1);
      scan_range(a0 - 2.0 * M_PI, a1 - 2.0 * M_PI);
      continue;
    }
    // Origin inside (or on) the rectangle: every beam starts blocked.
    for (int i = first; i <= last; ++i) ranges[i] = 0.0;
  }
  for (double& t : ranges)
    if (t > max_range) t = kInf;
}

bool StaticGrid::blockedCell(int col, int row) const {
  if (col < 0 || row < 0 || col >= width_ || row >= height_) return true;
  return blocked_[static_cast<size_t>(row) * width_ + col] != 0;
}

bool StaticGrid::blockedWorld(double x, double y) const {
  return blockedCell(static_cast<int>(std::floor((x - origin_x_) / resolution_)),
                     static_cast<int>(std::floor((y - origin_y_) / resolution_)));
}

double StaticGrid::castRay(const Vec2& origin, const Vec2& dir, double max_range) const {
  // Work in cell units: g = (p - origin) / resolution.
  const double gx0 = (origin.x - origin_x_) / resolution_;
  const double gy0 = (origin.y - origin_y_) / resolution_;
  const double max_t = max_range / resolution_;
  int col = static_cast<int>(std::floor(gx0));
  int row = static_cast<int>(std::floor(gy0));
  if (blockedCell(col, row)) return 0.0;
  const int step_c = dir.x > 0 ? 1 : -1;
  const int step_r = dir.y > 0 ? 1 : -1;
  const double inv_dx = std::abs(dir.x) > 1e-15 ? 1.0 / std::abs(dir.x) : kInf;
  const double inv_dy = std::abs(dir.y) > 1e-15 ? 1.0 / std::abs(dir.y) : kInf;
  constexpr double kSafetyCells = 1.5;   // > sqrt(2): a point anywhere in a cell vs a blocked square
  constexpr double kFarClearance = 3.0;  // cells: leap ahead when the clearance exceeds this
  constexpr int kTraversalCells = 6;     // exact cell steps before trying to leap again
  double t = 0.0;
  while (t <= max_t) {
    const float clearance = clearance_[static_cast<size_t>(row) * width_ + col];
    if (clearance > kFarClearance) {
      t += clearance - kSafetyCells;
      const double gx = gx0 + t * dir.x, gy = gy0 + t * dir.y;
      col = static_cast<int>(std::floor(gx));
      row = static_cast<int>(std::floor(gy));
      if (col < 0 || row < 0 || col >= width_ || row >= height_) break;  // cannot happen with closed borders
      continue;
    }
    // Exact traversal from the point at t, cell by cell.
    const double gx = gx0 + t * dir.x, gy = gy0 + t * dir.y;
    double next_x = step_c > 0 ? (col + 1 - gx) * inv_dx : (gx - col) * inv_dx;
    double next_y = step_r > 0 ? (row + 1 - gy) * inv_dy : (gy - row) * inv_dy;
    for (int k = 0; k < kTraversalCells; ++k) {
      double t_cross;
      if (next_x < next_y) {
        t_cross = t + next_x;
        col += step_c;
        next_y -= next_x;
        next_x = inv_dx;
      } else {
        t_cross = t + next_y;
        row += step_r;
        next_x -= next_y;
        next_y = inv_dy;
      }
      t = t_cross;
      if (t > max_t) return kInf;
      if (blockedCell(col, row)) return t * resolution_;
    }
  }
  return kInf;
}

bool StaticGrid::nearestBlocked(const Vec2& p, double max_dist, Vec2* closest) const {
  const int col = static_cast<int>(std::floor((p.x - origin_x_) / resolution_));
  const int row = static_cast<int>(std::floor((p.y - origin_y_) / resolution_));
  if (col < 0 || row < 0 || col >= width_ || row >= height_) return false;
  const int32_t index = nearest_index_[static_cast<size_t>(row) * width_ + col];
  if (index < 0) return false;
  const int bc = index % width_, br = index / width_;
  const double x0 = origin_x_ + bc * resolution_, y0 = origin_y_ + br * resolution_;
  const Vec2 q{std::clamp(p.x, x0, x0 + resolution_), std::clamp(p.y, y0, y0 + resolution_)};
  if (std::hypot(q.x - p.x, q.y - p.y) > max_dist) return false;
  *closest = q;
  return true;
}

std::vector<Rect> StaticGrid::blockedRectangles() const {
  // Greedy: take horizontal runs of blocked cells, extend each run upwards while the rows
  // above hold the same run. Exact cover, few rectangles for walls and pillars.
  std::vector<uint8_t> used(blocked_.size(), 0);
  std::vector<Rect> rects;
  auto free_to_take = [&](int c, int r) {
    const size_t i = static_cast<size_t>(r) * width_ + c;
    return blocked_[i] && !used[i];
  };
  for (int r = 0; r < height_; ++r) {
    for (int c = 0; c < width_; ++c) {
      if (!free_to_take(c, r)) continue;
      int c_end = c;
      while (c_end + 1 < width_ && free_to_take(c_end + 1, r)) ++c_end;
      int r_end = r;
      while (r_end + 1 < height_) {
        bool full = true;
        for (int k = c; k <= c_end && full; ++k) full = free_to_take(k, r_end + 1);
        if (!full) break;
        ++r_end;
      }
      for (int rr = r; rr <= r_end; ++rr)
        for (int k = c; k <= c_end; ++k) used[static_cast<size_t>(rr) * width_ + k] = 1;
      rects.push_back({origin_x_ + c * resolution_, origin_y_ + r * resolution_,
                       origin_x_ + (c_end + 1) * resolution_, origin_y_ + (r_end + 1) * resolution_});
      c = c_end;
    }
  }
  return rects;
}

}  // namespace dln::sim
