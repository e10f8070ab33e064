// The global planner of the paper (section III-A): a Dijkstra path on the static map in
// world coordinates, its down-sampling G, and the Goal Controller's sub-goal.
#pragma once

#include <vector>

#include "dln/planning/cost_grid.hpp"
#include "dln/planning/dijkstra.hpp"

namespace dln::planning {

class StartInObstacle : public PlanningError {
 public:
  using PlanningError::PlanningError;
};
class GoalUnreachable : public PlanningError {
 public:
  using PlanningError::PlanningError;
};
class GoalOutsideMap : public PlanningError {
 public:
  using PlanningError::PlanningError;
};
class StartOutsideMap : public PlanningError {
 public:
  using PlanningError::PlanningError;
};

struct GlobalPlannerConfig {
  DijkstraConfig dijkstra;
  double start_escape_radius = 0.5;  // m: a start inside an obstacle (or its inflation) moves to the nearest
                                     // traversable cell within this radius, else StartInObstacle
};

struct GlobalPath {
  std::vector<Point> points;  // world coordinates, start cell first; the last point is the goal itself
  Cell start_cell;            // after escaping an obstacle, if it had to
  bool start_moved = false;
  double length() const;
};

// Plans from start to goal. Throws StartOutsideMap, GoalOutsideMap, StartInObstacle,
// GoalUnreachable (also when the goal lies in an obstacle or its inflation). `lower`: a grid
// that costs no more than `grid` anywhere, for the search's bound (Dijkstra::plan).
GlobalPath planGlobalPath(const CostGrid& grid, const Point& start, const Point& goal,
                          const GlobalPlannerConfig& config, Dijkstra& dijkstra, const CostGrid* lower = nullptr);

struct SampledPlanConfig {
  int num_points = 10;        // G has this many waypoints (paper: 10)
  double min_spacing = 0.5;   // m along the path between consecutive waypoints (paper: 0.5)
  double search_back = 2.0;   // m: the closest point is searched from this far behind the last one...
  double search_ahead = 8.0;  // m: ...to this far ahead, so a path that passes near itself cannot jump
};

struct SampledPlan {
  std::vector<Point> points;  // num_points waypoints; padded with the goal when the path runs out
  size_t closest_index = 0;   // index of the path point closest to the robot
};

// Index of the path point closest to `robot`, searched in a window around `hint`
// (pass SIZE_MAX to search the whole path).
size_t closestPathIndex(const std::vector<Point>& path, const Point& robot, size_t hint,
                        const SampledPlanConfig& config);

// G: the closest path point, then each next path point at least min_spacing (along the path)
// from the previous one, then the goal repeated.
SampledPlan samplePlan(const std::vector<Point>& path, const Point& robot, size_t hint,
                       const SampledPlanConfig& config);

// The Goal Controller's sub-goal: the path point `lookahead` metres along the path ahead of
// the closest point; the goal itself when less than that remains.
Point subGoal(const std::vector<Point>& path, size_t closest_index, double lookahead = 2.0);

// Distance from a point to the polyline.
double distanceToPath(const std::vector<Point>& path, const Point& p);

}  // namespace dln::planning
