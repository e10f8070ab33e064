// The global planner's obstacle layer (as costmap_2d's obstacle layer on move_base's global
// costmap): lidar hits mark cells of the static map's grid, the rays clear the cells they
// cross, hits next to a tracked person or on the static map are not marked, and (if
// `persistence` > 0) a mark that no beam has hit for that many seconds expires. The layer tells whether a path runs
// through a mark's lethal zone and gives the cost grid with the marks inflated. ROS-free.
#pragma once

#include <cstdint>
#include <vector>

#include "dln/planning/cost_grid.hpp"

namespace dln::planning {

struct ObstacleLayerConfig {
  double mark_range = 5.0;     // m: a finite hit closer than this to the sensor marks its cell
  double clear_range = 6.0;    // m: a ray clears the cells it crosses up to its hit or this range
  double static_margin = 0.1;  // m: a hit this close to a static obstacle cell belongs to the map
  double person_radius = 0.6;  // m: a hit this close to a tracked person is not marked (people move)
  double persistence = 0.0;    // s: a mark that no beam hit for this long expires; 0: only rays clear
                               // (costmap_2d's rule: a blocked corridor out of sight stays blocked)
  int beam_stride = 2;         // use every n-th beam
};

// One lidar scan with its sensor pose in the grid's frame (REP 117: NaN/inf and
// out-of-range values are no hit; a +inf or max-range reading still clears).
struct ScanView {
  double x = 0.0, y = 0.0, yaw = 0.0;  // m, rad: the sensor in the map frame
  double angle_min = 0.0;              // rad
  double angle_increment = 0.0;        // rad
  double range_min = 0.0, range_max = 0.0;  // m
  const float* ranges = nullptr;
  size_t count = 0;
  double stamp = 0.0;  // s
};

class ObstacleLayer {
 public:
  // `grid` is the static cost grid; the layer keeps its own copy of the geometry it needs.
  ObstacleLayer(const CostGrid& grid, ObstacleLayerConfig config);

  // Integrates one scan; `people` are the tracked people in the map frame at its stamp.
  void addScan(const ScanView& scan, const std::vector<Point>& people);

  // Removes every mark older than `persistence` at `now`, if persistence > 0 (addScan does
  // this too).
  void expire(double now);

  // True if a point of `path` from index `from` on lies within the robot's radius of a mark
  // (the planner's lethal rule); `where` is that point.
  bool blocks(const std::vector<Point>& path, size_t from, Point* where) const;

  // The static grid with the marks as obstacles, inflated by the static grid's rule
  // (CostGrid::withObstacleCells: only the cells near a mark are recomputed).
  CostGrid combined(const CostGrid& static_grid) const;

  void clear();
  size_t marks() const { return marked_.size(); }
  bool marked(const Cell& c) const { return slot_[index(c)] >= 0; }
  const ObstacleLayerConfig& config() const { return config_; }

 private:
  size_t index(const Cell& c) const { return static_cast<size_t>(c.y) * width_ + c.x; }
  void mark(size_t i, double stamp);
  void unmark(size_t i);
  void stampLethal(size_t i, int delta);
  void clearRay(const Cell& from, const Cell& to);

  ObstacleLayerConfig config_;
  int width_ = 0, height_ = 0;
  double resolution_ = 0.05, origin_x_ = 0.0, origin_y_ = 0.0;
  std::vector<float> static_distance_;  // m, to the nearest static obstacle cell (from the grid)
  std::vector<int32_t> slot_;           // per cell: index into marked_, or -1
  std::vector<int32_t> marked_;         // marked cell indices
  std::vector<double> last_hit_;        // per marked_ entry: stamp of its last hit
  std::vector<uint16_t> lethal_;        // per cell: number of marks within the robot's radius
  std::vector<int32_t> disc_;           // cell offsets (dy * width + dx) of the lethal disc
  std::vector<Cell> disc_cells_;        // the same offsets as (dx, dy)
};

}  // namespace dln::planning
