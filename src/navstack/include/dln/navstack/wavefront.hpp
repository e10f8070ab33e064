// DwaPlanner's distance fields P (to the path) and G (to the local goal) over the costmap's
// window, in the manner of dwa_local_planner's MapGrid (see dwa.hpp for what they hold):
// 8-connected, obstacle-aware wavefronts (Dial's algorithm) at grid_downsample times the
// costmap's cell size, stopped once the cells around the robot are settled.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "dln/navstack/costmap.hpp"
#include "dln/navstack/dwa_config.hpp"
#include "dln/planning/cost_grid.hpp"

namespace dln::navstack {

class WavefrontFields {
 public:
  explicit WavefrontFields(const DwaConfig& config);
  // Both fields for the robot at `robot`, whose rollouts (and forward points) end within
  // `reach`: P seeded on path[closest .. goal_index], G at path[goal_index] (or the next free
  // path point after it, at most 2 m further along `arc`, or the last free one before it).
  void build(const LayeredCostmap& cm, const Pose2& robot, double reach, const std::vector<planning::Point>& path,
             const std::vector<double>& arc, size_t closest, size_t goal_index);

  bool pathReady() const { return path_ok_; }  // P has a seed
  bool goalReady() const { return goal_ok_; }  // G has a seed
  const planning::Point& goalSeed() const { return goal_seed_; }
  int targets() const { return targets_; }                         // free cells around the robot
  int goalTargetsReached() const { return goal_targets_reached_; }  // of them, settled by G
  // Field values at (x, y), m (bilinear; the nearest reachable corner where some corner is
  // unreached; where none is reached, the distance to `fallback` + unreachable_penalty).
  double pathValue(double x, double y, const planning::Point& fallback) const {
    return value(path_field_, x, y, fallback);
  }
  double goalValue(double x, double y, const planning::Point& fallback) const {
    return value(goal_field_, x, y, fallback);
  }

 private:
  static constexpr int kBuckets = 64;
  void layout(const LayeredCostmap& cm);
  void markBlocked(const LayeredCostmap& cm);
  void addSocialWeights(const LayeredCostmap& cm);
  void setStepWeights();
  void markTargets(const Pose2& robot, double reach);
  int cellOf(const planning::Point& p) const;  // grid cell inside the border, else -1
  void seedPath(const std::vector<planning::Point>& path, size_t closest, size_t goal_index);
  void seedGoal(const std::vector<planning::Point>& path, const std::vector<double>& arc, size_t closest,
                size_t goal_index);
  void wavefront(std::vector<uint32_t>& field, bool weighted);
  double value(const std::vector<uint32_t>& field, double x, double y, const planning::Point& fallback) const;

  DwaConfig config_;
  int gw_ = 0, gh_ = 0;
  double gox_ = 0.0, goy_ = 0.0, gres_ = 0.1;
  std::vector<uint8_t> blocked_, target_;
  int targets_ = 0, last_targets_reached_ = 0, goal_targets_reached_ = 0;
  std::vector<uint32_t> path_field_, goal_field_;
  bool goal_ok_ = false, path_ok_ = false;
  planning::Point goal_seed_;
  std::vector<float> extra_;               // goal field: extra weight factor per cell
  std::vector<uint8_t> w_ortho_, w_diag_;  // goal field: step weights into each cell
  bool goal_weighted_ = false;             // some cell has extra weight
  std::vector<int32_t> buckets_[kBuckets];
};

}  // namespace dln::navstack
