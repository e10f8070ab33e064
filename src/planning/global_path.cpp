#include "dln/planning/global_path.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <string>

namespace dln::planning {

namespace {

std::string fmt(const Point& p) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "(%.2f, %.2f)", p.x, p.y);
  return buf;
}

std::vector<double> arcLengths(const std::vector<Point>& path) {
  std::vector<double> s(path.size(), 0.0);
  for (size_t i = 1; i < path.size(); ++i)
    s[i] = s[i - 1] + std::hypot(path[i].x - path[i - 1].x, path[i].y - path[i - 1].y);
  return s;
}

// Nearest traversable cell within radius (breadth first over cells, then by distance).
bool escapeObstacle(const CostGrid& grid, const Cell& start, double radius, Cell* out) {
  const int reach = static_cast<int>(std::ceil(radius / grid.resolution()));
  double best = radius + 1e-9;
  bool found = false;
  for (int dy = -reach; dy <= reach; ++dy) {
    for (int dx = -reach; dx <= reach; ++dx) {
      const Cell c{start.x + dx, start.y + dy};
      const double d = std::hypot(dx, dy) * grid.resolution();
      if (d < best && grid.traversable(c)) {
        best = d;
        *out = c;
        found = true;
      }
    }
  }
  return found;
}

}  // namespace

double GlobalPath::length() const {
  const auto s = arcLengths(points);
  return s.empty() ? 0.0 : s.back();
}

GlobalPath planGlobalPath(const CostGrid& grid, const Point& start, const Point& goal,
                          const GlobalPlannerConfig& config, Dijkstra& dijkstra, const CostGrid* lower) {
  Cell start_cell, goal_cell;
  if (!grid.worldToCell(start, &start_cell)) throw StartOutsideMap("start " + fmt(start) + " is outside the map");
  if (!grid.worldToCell(goal, &goal_cell)) throw GoalOutsideMap("goal " + fmt(goal) + " is outside the map");
  if (!grid.traversable(goal_cell))
    throw GoalUnreachable("goal " + fmt(goal) + " is inside an obstacle or within the robot's radius of one");
  GlobalPath result;
  if (!grid.traversable(start_cell)) {
    Cell escaped;
    if (!escapeObstacle(grid, start_cell, config.start_escape_radius, &escaped))
      throw StartInObstacle("start " + fmt(start) + " is inside an obstacle and no free cell is within " +
                            std::to_string(config.start_escape_radius) + " m");
    start_cell = escaped;
    result.start_moved = true;
  }
  result.start_cell = start_cell;
  const std::vector<Cell> cells = dijkstra.plan(grid, start_cell, goal_cell, lower);
  if (cells.empty()) throw GoalUnreachable("no path from " + fmt(start) + " to goal " + fmt(goal));
  result.points.reserve(cells.size());
  for (const Cell& c : cells) result.points.push_back(grid.cellCenter(c));
  result.points.back() = goal;  // end exactly at the goal, not its cell's centre
  return result;
}

size_t closestPathIndex(const std::vector<Point>& path, const Point& robot, size_t hint,
                        const SampledPlanConfig& config) {
  if (path.empty()) return 0;
  size_t lo = 0, hi = path.size() - 1;
  if (hint < path.size()) {
    const auto s = arcLengths(path);
    while (lo < hint && s[hint] - s[lo] > config.search_back) ++lo;
    hi = hint;
    while (hi + 1 < path.size() && s[hi + 1] - s[hint] <= config.search_ahead) ++hi;
  }
  size_t best = lo;
  double best_d = INFINITY;
  for (size_t i = lo; i <= hi; ++i) {
    const double d = std::hypot(path[i].x - robot.x, path[i].y - robot.y);
    if (d < best_d) {
      best_d = d;
      best = i;
    }
  }
  return best;
}

SampledPlan samplePlan(const std::vector<Point>& path, const Point& robot, size_t hint,
                       const SampledPlanConfig& config) {
  SampledPlan out;
  if (path.empty()) return out;
  out.closest_index = closestPathIndex(path, robot, hint, config);
  const auto s = arcLengths(path);
  size_t last = out.closest_index;
  out.points.push_back(path[last]);
  for (size_t j = last + 1; j < path.size() && static_cast<int>(out.points.size()) < config.num_points; ++j) {
    if (s[j] - s[last] >= config.min_spacing) {
      out.points.push_back(path[j]);
      last = j;
    }
  }
  while (static_cast<int>(out.points.size()) < config.num_points) out.points.push_back(path.back());
  return out;
}

Point subGoal(const std::vector<Point>& path, size_t closest_index, double lookahead) {
  if (path.empty()) return {};
  const auto s = arcLengths(path);
  for (size_t j = std::min(closest_index, path.size() - 1); j < path.size(); ++j)
    if (s[j] - s[std::min(closest_index, path.size() - 1)] >= lookahead) return path[j];
  return path.back();
}

double distanceToPath(const std::vector<Point>& path, const Point& p) {
  if (path.empty()) return INFINITY;
  if (path.size() == 1) return std::hypot(path[0].x - p.x, path[0].y - p.y);
  double best = INFINITY;
  for (size_t i = 1; i < path.size(); ++i) {
    const Point& a = path[i - 1];
    const Point& b = path[i];
    const double dx = b.x - a.x, dy = b.y - a.y;
    const double len2 = dx * dx + dy * dy;
    double t = len2 > 0.0 ? ((p.x - a.x) * dx + (p.y - a.y) * dy) / len2 : 0.0;
    t = std::clamp(t, 0.0, 1.0);
    best = std::min(best, std::hypot(a.x + t * dx - p.x, a.y + t * dy - p.y));
  }
  return best;
}

}  // namespace dln::planning
