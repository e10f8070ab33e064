// 2D geometry of the simulated world: the static grid (walls from the occupancy map)
// with an exact ray caster, and ray/closest-point tests against boxes and circles.
#pragma once

#include <limits>
#include <vector>

#include "dln/scenario/scenario.hpp"

namespace dln::sim {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct Vec2 {
  double x = 0.0;
  double y = 0.0;
};

struct Circle {
  Vec2 center;
  double radius = 0.0;
};

// Rectangle of half sizes (hx, hy) rotated by yaw about its centre.
struct OrientedBox {
  Vec2 center;
  double yaw = 0.0;
  double hx = 0.0;
  double hy = 0.0;
};

// Axis-aligned rectangle in world coordinates.
struct Rect {
  double x0 = 0.0, y0 = 0.0, x1 = 0.0, y1 = 0.0;
};

// Smallest t >= 0 with origin + t*dir on the shape's boundary (dir is a unit vector),
// or kInf. A ray starting inside returns 0.
double rayCircle(const Vec2& origin, const Vec2& dir, const Circle& circle);
double rayBox(const Vec2& origin, const Vec2& dir, const OrientedBox& box);

Vec2 closestPointOnBox(const OrientedBox& box, const Vec2& p);
Vec2 closestPointOnCircle(const Circle& circle, const Vec2& p);

// Walls of the occupancy map. Occupied and unknown cells block, and so does everything
// outside the grid. Rays are cast exactly against the cells' squares: sphere tracing
// over a distance field in open space, cell-by-cell traversal (Amanatides & Woo) near
// walls, so a range is exact up to floating point and costs few steps in a wide hall.
class StaticGrid {
 public:
  explicit StaticGrid(const scenario::OccupancyMap& map);

  bool blockedCell(int col, int row) const;
  bool blockedWorld(double x, double y) const;
  // Distance along the unit direction to the first blocked square, or kInf past max_range.
  double castRay(const Vec2& origin, const Vec2& dir, double max_range) const;
  // A whole fan of rays at once: beam i leaves `origin` at angle first_angle + i*increment
  // (world frame); ranges[i] becomes the distance to the first blocked square, or kInf.
  // Exact like castRay, but tests each merged wall rectangle only against the beams inside
  // its angular extent, which is several times faster for a full lidar scan.
  void castFan(const Vec2& origin, double first_angle, double increment, const std::vector<Vec2>& dirs,
               double max_range, std::vector<double>& ranges) const;
  // Closest point of the nearest blocked cell within max_dist of p; false when none.
  bool nearestBlocked(const Vec2& p, double max_dist, Vec2* closest) const;
  // Blocked cells merged into few axis-aligned rectangles (for the physics engine).
  std::vector<Rect> blockedRectangles() const;

  double resolution() const { return resolution_; }
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  double resolution_;
  double origin_x_, origin_y_;
  int width_, height_;
  std::vector<uint8_t> blocked_;        // 1 = blocked
  std::vector<float> clearance_;        // cells, centre of a free cell to the nearest blocked centre
  std::vector<int32_t> nearest_index_;  // index of the nearest blocked cell (row*width+col), -1 if none
  std::vector<Rect> rects_;             // blocked cells merged into rectangles
};

}  // namespace dln::sim
