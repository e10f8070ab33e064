// DwaPlanner's trajectory generation (see dwa.hpp): the dynamic window of reachable (v, w),
// constant-velocity rollouts with midpoint unicycle integration, and the footprint check that
// rejects a rollout (and that the recoveries use).
#pragma once

#include <vector>

#include "dln/navstack/costmap.hpp"
#include "dln/navstack/dwa_config.hpp"
#include "dln/navstack/types.hpp"

namespace dln::navstack {

// The footprint model of DwaConfig against the costmap's obstacle cells.
class FootprintCheck {
 public:
  explicit FootprintCheck(const DwaConfig& config) : config_(config) {}
  // Whether the footprint at (x, y) heading (c, s) = (cos, sin) of the yaw contains an
  // obstacle cell; bare: without the footprint's padding.
  bool collides(const LayeredCostmap& cm, double x, double y, double c, double s, bool bare = false) const {
    const double pad = bare ? 0.0 : config_.footprint.padding;
    if (config_.footprint_model == FootprintModel::Circle)
      return cm.circleInCollision(x, y, config_.circumscribed_radius + pad);
    return cm.rectangleInCollision(x, y, c, s, 0.5 * config_.footprint.length + pad,
                                   0.5 * config_.footprint.width + pad);
  }
  // Squared obstacle distance (cells^2) at or beyond which the padded footprint cannot
  // collide: the rollouts' cheap pre-check.
  float freeDistance2Cells(double resolution) const;

 private:
  DwaConfig config_;
};

// The (v, w) lattice over the velocities reachable within one control period.
struct DynamicWindow {
  double v_lo = 0.0, v_hi = 0.0, w_lo = 0.0, w_hi = 0.0;
  int nv = 1, nw = 1;  // samples
  double v(int i) const { return nv == 1 ? 0.5 * (v_lo + v_hi) : v_lo + (v_hi - v_lo) * i / (nv - 1); }
  double w(int i) const { return nw == 1 ? 0.5 * (w_lo + w_hi) : w_lo + (w_hi - w_lo) * i / (nw - 1); }
};

// A pose of a rollout: position, heading (cos, sin) and its costmap window cell.
struct RolloutPose {
  double x = 0.0, y = 0.0, c = 1.0, s = 0.0;
  int cell = 0;
};

// One sampled (v, w) rolled out: the poses after each step, the robot's pose excluded. A
// fast-turning rollout has fewer poses than the full horizon (max_rollout_rotation).
struct Rollout {
  double v = 0.0, w = 0.0;
  std::vector<RolloutPose> poses;
  const RolloutPose& end() const { return poses.back(); }
  int steps() const { return static_cast<int>(poses.size()); }
};

class RolloutGenerator {
 public:
  // The rotation per step and the first half step's heading of one w sample.
  struct Turn {
    double w = 0.0;
    double cw = 1.0, sw = 0.0;  // cos, sin of w * dt
    double ch = 1.0, sh = 0.0;  // heading of the first step's midpoint
    int steps = 1;
  };

  explicit RolloutGenerator(const DwaConfig& config) : config_(config), footprint_(config) {}
  // Steps of the full horizon (sim_time / sim_step, at least 1).
  int horizonSteps() const;
  // Steps of a rollout turning at w: the horizon, cut where it has turned max_rollout_rotation.
  int steps(double w) const;
  // The lattice around the measured (v, w), clamped to the limits.
  DynamicWindow window(double v, double w) const;
  // Per call: the costmap and the robot's pose the rollouts start from.
  void prepare(const LayeredCostmap& cm, const Pose2& robot);
  Turn turn(double w) const;
  // Rolls (v, turn.w) out into *out; false when a pose leaves the window or the footprint
  // collides there (*out's poses are then incomplete).
  bool roll(const Turn& turn, double v, Rollout* out) const;
  // Appends the rollout of (v, w) as map-frame poses (the chosen command's trajectory, the
  // robot's pose first).
  void appendTrajectory(double v, double w, std::vector<Pose2>* out) const;

 private:
  DwaConfig config_;
  FootprintCheck footprint_;
  const LayeredCostmap* cm_ = nullptr;
  Pose2 robot_;
  double c0_ = 1.0, s0_ = 0.0;  // robot heading
  float free_d2_ = 0.0f;
};

}  // namespace dln::navstack
