// Layered costmap (a ROS-free stand-in for costmap_2d with social_navigation_layers, Lu et
// al. 2014): a rolling window around the robot, in the map frame, aligned with the static
// map's cells and at its resolution.
//
// Layers:
//  - static: cells of the occupancy map with occupancy >= occupied_threshold (and unknown
//    cells / cells outside the map when unknown_is_obstacle) are obstacles;
//  - obstacle: a persistent map-sized store of lidar marks. Per update, every valid beam
//    (finite, > range_min) clears the cells along its ray up to the hit (at most
//    raytrace_range); a beam that returned nothing (+inf, or >= range_max) clears up to
//    raytrace_range; NaN and -inf are skipped. Then every hit closer than obstacle_range
//    (and < range_max) marks its cell. Marks persist until a ray clears them, reset() drops
//    them all, (footprint_clearing) cells under the robot's footprint are cleared, and
//    (people_clearing_radius > 0) marks within that radius of a tracked person's position at
//    the previous update, but not of anyone's position now, are cleared before this scan's
//    hits are marked: a walking person leaves no trail of stale obstacles behind (in the
//    lidar's shadow rays never clear it), while people stay obstacles where they are;
//  - inflation of static + obstacle cells: with d the distance from a cell's centre to the
//    nearest obstacle cell's centre, cost = 254 on an obstacle, 253 (lethal) for
//    d < lethal_radius, round(252 exp(-cost_scaling (d - lethal_radius))) up to
//    inflation_radius, 0 beyond;
//  - social (proxemic) layer: the Gaussians of social.hpp around the people passed to the
//    last update, at their current positions, rasterised into the window (max over people).
//    The raster is built lazily, on the first query that needs it after an update (cost,
//    socialCostAt, socialAt, windowAsOccupancy), so a controller that evaluates the
//    Gaussians analytically (DwaPlanner does, on people()) does not pay for it.
// The combined cost of a cell is the max of the inflation and social layers.
//
// Typical use, once per control tick: update(robot, laser, scan, people), then queries.
// Not thread-safe (the const queries may build the social raster).
#pragma once

#include <cstdint>
#include <vector>

#include "dln/navstack/social.hpp"
#include "dln/robot_description.hpp"
#include "dln/navstack/types.hpp"
#include "dln/planning/cost_grid.hpp"

namespace dln::navstack {

struct CostmapConfig {
  double window_width = 10.0;   // m, rolling window along x (rounded to cells of the static map)
  double window_height = 10.0;  // m, along y
  // static layer
  int occupied_threshold = 65;      // occupancy (0..100) >= this is an obstacle
  bool unknown_is_obstacle = true;  // -1 cells and cells outside the static map are obstacles
  // obstacle layer
  double obstacle_range = 5.0;   // m: hits closer than this (from the laser) are marked
  double raytrace_range = 6.0;   // m: rays clear at most this far
  bool footprint_clearing = true;
  Footprint footprint;           // for footprint clearing
  double people_clearing_radius = 0.45;  // m: trails of tracked people are cleared (0: off)
  // inflation layer
  double lethal_radius = robot::kCircumscribedRadius;  // m: cells closer than this to an obstacle are lethal
  double inflation_radius = 1.0;   // m: cost decays to here, 0 beyond
  double cost_scaling = 5.0;       // 1/m: 252 exp(-cost_scaling (d - lethal_radius)) in the band
  // social layer
  SocialConfig social;
  bool rasterize_social = true;    // false: the social raster stays 0 (cost() ignores people)
  void validate() const;           // throws ConfigError
};

class LayeredCostmap {
 public:
  static constexpr uint8_t kFree = 0;
  static constexpr uint8_t kMaxBandCost = 252;
  static constexpr uint8_t kLethal = 253;      // within lethal_radius of an obstacle
  static constexpr uint8_t kObstacle = 254;    // an obstacle cell
  static constexpr uint8_t kNoInformation = 255;  // outside the window

  enum class Layer { Combined, Inflation, Social, Obstacles };

  // Throws ConfigError for a bad config, InputError for a malformed map (sizes, resolution).
  LayeredCostmap(const CostmapConfig& config, const planning::OccupancyGrid& static_map);

  // Moves the window to the robot, raytraces the scan (taken from `laser`, the laser's pose
  // in the map frame) into the obstacle layer, re-inflates, and rasterises the social layer
  // for `people`. Throws InputError for a scan with a non-finite angle_min/angle_increment.
  void update(const Pose2& robot, const Pose2& laser, const LaserScan& scan, const std::vector<Person>& people);
  // Forgets every lidar mark (new episode). The window keeps its last position until update.
  void reset();

  // ---- queries at a world point (map frame) ---------------------------------------------
  uint8_t cost(double x, double y) const;           // combined; kNoInformation outside the window
  uint8_t inflationCost(double x, double y) const;  // static + obstacle, inflated
  uint8_t socialCostAt(double x, double y) const;   // rasterised social layer
  bool isLethal(double x, double y) const { return cost(x, y) >= kLethal; }  // also outside the window
  // Distance from the point's cell centre to the nearest obstacle cell centre in the window,
  // m (0 on an obstacle or outside the window; +inf when none is within maxDistance()).
  double obstacleDistance(double x, double y) const;
  // Analytic (exact) proxemic cost of `people` at (x, y), with this costmap's SocialConfig.
  double socialCost(double x, double y, const std::vector<Person>& people) const;
  // Whether the footprint rectangle (+ padding) at `pose` contains an obstacle cell's centre
  // (conservative by at most half a cell's diagonal); true outside the window.
  bool footprintInCollision(const Pose2& pose, const Footprint& footprint) const;
  // Whether a circle of `radius` at (x, y) contains an obstacle cell's centre (same margin).
  bool circleInCollision(double x, double y, double radius) const;
  // The same test for a rectangle of half sizes (half_length along the heading (cos_yaw,
  // sin_yaw), half_width across) centred at (x, y), padding included by the caller.
  bool rectangleInCollision(double x, double y, double cos_yaw, double sin_yaw, double half_length,
                            double half_width) const {
    return rectCollides(x, y, cos_yaw, sin_yaw, half_length, half_width);
  }
  // Whether the persistent obstacle layer holds a mark at the map cell of (x, y).
  bool isMarked(double x, double y) const;

  // The window as nav_msgs/OccupancyGrid data, costmap_2d's translation: 0 -> 0,
  // 1..252 -> 1..98, 253 -> 99, 254 -> 100. Layer::Obstacles: static + obstacle cells 100,
  // else 0.
  planning::OccupancyGrid windowAsOccupancy(Layer layer = Layer::Combined) const;

  // The whole static map with the obstacle layer's marks: 100 on static obstacles (and
  // unknown cells when unknown_is_obstacle) and marks (all, or only those inside the
  // window), else 0 (for re-planning).
  planning::OccupancyGrid mapWithObstacles(bool window_marks_only = false) const;

  // ---- window geometry and raw access (for the controller's hot loops) ------------------
  const CostmapConfig& config() const { return config_; }
  const ProxemicModel& proxemic() const { return proxemic_; }
  const std::vector<Person>& people() const { return people_; }  // as passed to the last update
  // Distances are exact up to this (max(inflation_radius, 1 m) + 2 cells), m; beyond: +inf.
  double maxDistance() const { return cap_cells_ * res_; }
  double resolution() const { return res_; }
  int windowWidth() const { return ww_; }    // cells
  int windowHeight() const { return wh_; }
  double windowOriginX() const { return wox_; }  // m, lower-left corner of window cell (0, 0)
  double windowOriginY() const { return woy_; }
  // Index of the window cell holding (x, y), -1 outside.
  int windowIndex(double x, double y) const {
    const double fx = (x - wox_) * inv_res_, fy = (y - woy_) * inv_res_;
    if (!(fx >= 0.0 && fy >= 0.0 && fx < ww_ && fy < wh_)) return -1;
    return static_cast<int>(fy) * ww_ + static_cast<int>(fx);
  }
  // Squared distance in cells^2 from a window cell to the nearest obstacle cell (kFar if none
  // within maxDistance()).
  float distance2Cells(int index) const { return dist2_[static_cast<size_t>(index)]; }
  uint8_t inflationAt(int index) const { return inflation_[static_cast<size_t>(index)]; }
  uint8_t socialAt(int index) const {
    if (social_dirty_) rasterizeSocial();
    return social_[static_cast<size_t>(index)];
  }
  static constexpr float kFar = 1e12f;

 private:
  static constexpr uint8_t kStaticBit = 1, kMarkBit = 2;
  void raytrace(const Pose2& laser, const LaserScan& scan);
  void clearFootprint(const Pose2& robot);
  void clearPeopleTrails();
  void computeWindow();
  void rasterizeSocial() const;
  bool rectCollides(double cx, double cy, double c, double s, double hx, double hy) const;

  CostmapConfig config_;
  ProxemicModel proxemic_;
  // static map
  int mw_ = 0, mh_ = 0;
  double res_ = 0.05, inv_res_ = 20.0, mox_ = 0.0, moy_ = 0.0;
  std::vector<uint8_t> cells_;   // map-sized: kStaticBit (static obstacle) | kMarkBit (lidar mark)
  std::vector<int32_t> hits_;    // this scan's hit cells (reused buffer)
  // window
  int ww_ = 0, wh_ = 0;
  int wcx_ = 0, wcy_ = 0;  // map cell index of window cell (0, 0) (may lie outside the map)
  double wox_ = 0.0, woy_ = 0.0;
  int cap_cells_ = 0;               // distance transform's cap, cells
  std::vector<float> dist2_;        // cells^2
  std::vector<uint8_t> inflation_;
  mutable std::vector<uint8_t> social_;
  mutable bool social_dirty_ = false;
  std::vector<Person> people_, prev_people_;
  std::vector<uint8_t> inflation_lut_;  // by squared cell distance
  // distance transform scratch
  std::vector<float> edt_f_, edt_z_;
  std::vector<int> edt_v_;
  std::vector<uint8_t> edt_obs_;
  std::vector<float> edt_col_;
};

}  // namespace dln::navstack
