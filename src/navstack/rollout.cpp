#include "dln/navstack/rollout.hpp"

#include <algorithm>
#include <cmath>

#include "dln/navstack/angle.hpp"

namespace dln::navstack {

float FootprintCheck::freeDistance2Cells(double res) const {
  // farthest footprint point from the centre, plus half a cell's diagonal (the collision
  // test tests cell centres)
  const double e = 0.70710678118654752 * res;
  const double hx = 0.5 * config_.footprint.length + config_.footprint.padding;
  const double hy = 0.5 * config_.footprint.width + config_.footprint.padding;
  const double free_r = (config_.footprint_model == FootprintModel::Circle
                             ? config_.circumscribed_radius + config_.footprint.padding
                             : std::hypot(hx, hy)) + e;
  return static_cast<float>((free_r / res) * (free_r / res));
}

int RolloutGenerator::horizonSteps() const {
  return std::max(1, static_cast<int>(std::lround(config_.sim_time / config_.sim_step)));
}

int RolloutGenerator::steps(double w) const {
  const int steps = horizonSteps();
  const double turn = std::abs(w) * config_.sim_step;
  if (turn * steps <= config_.max_rollout_rotation) return steps;
  return std::max(1, static_cast<int>(config_.max_rollout_rotation / turn));
}

DynamicWindow RolloutGenerator::window(double v, double w) const {
  const DwaConfig& c = config_;
  const double T = c.control_period;
  const double vc = std::clamp(v, c.min_v, c.max_v), wc = std::clamp(w, -c.max_w, c.max_w);
  DynamicWindow win;
  win.v_lo = std::max(c.min_v, vc - c.acc_v * T);
  win.v_hi = std::min(c.max_v, vc + c.acc_v * T);
  win.w_lo = std::max(-c.max_w, wc - c.acc_w * T);
  win.w_hi = std::min(c.max_w, wc + c.acc_w * T);
  win.nv = c.v_samples;
  win.nw = c.w_samples;
  return win;
}

void RolloutGenerator::prepare(const LayeredCostmap& cm, const Pose2& robot) {
  cm_ = &cm;
  robot_ = robot;
  c0_ = std::cos(robot.yaw);
  s0_ = std::sin(robot.yaw);
  free_d2_ = footprint_.freeDistance2Cells(cm.resolution());
}

RolloutGenerator::Turn RolloutGenerator::turn(double w) const {
  const double dt = config_.sim_step;
  Turn t;
  t.w = w;
  t.cw = std::cos(w * dt);
  t.sw = std::sin(w * dt);
  t.ch = std::cos(robot_.yaw + 0.5 * w * dt);
  t.sh = std::sin(robot_.yaw + 0.5 * w * dt);
  t.steps = steps(w);
  return t;
}

bool RolloutGenerator::roll(const Turn& turn, double v, Rollout* out) const {
  const LayeredCostmap& cm = *cm_;
  const double dt = config_.sim_step;
  const double cw = turn.cw, sw = turn.sw;
  const float free_d2 = free_d2_;
  out->v = v;
  out->w = turn.w;
  out->poses.resize(static_cast<size_t>(turn.steps));
  RolloutPose* pose = out->poses.data();
  double x = robot_.x, y = robot_.y;
  double c = c0_, s = s0_, ch = turn.ch, sh = turn.sh;
  // headings advanced by the rotation matrix of w * dt (the midpoint heading for the step's
  // translation, the end heading for the footprint)
  for (int k = 1; k <= turn.steps; ++k) {
    x += v * dt * ch;
    y += v * dt * sh;
    double t = ch * cw - sh * sw;
    sh = sh * cw + ch * sw;
    ch = t;
    t = c * cw - s * sw;
    s = s * cw + c * sw;
    c = t;
    const int idx = cm.windowIndex(x, y);
    if (idx < 0) return false;
    if (cm.distance2Cells(idx) < free_d2 && footprint_.collides(cm, x, y, c, s)) return false;
    *pose++ = {x, y, c, s, idx};
  }
  return true;
}

void RolloutGenerator::appendTrajectory(double v, double w, std::vector<Pose2>* out) const {
  const double dt = config_.sim_step;
  const int n = steps(w);
  out->reserve(out->size() + static_cast<size_t>(n) + 1);
  out->push_back(robot_);
  double x = robot_.x, y = robot_.y;
  for (int k = 1; k <= n; ++k) {
    const double yaw_mid = robot_.yaw + (k - 0.5) * w * dt;
    x += v * dt * std::cos(yaw_mid);
    y += v * dt * std::sin(yaw_mid);
    out->push_back({x, y, wrapAngle(robot_.yaw + k * w * dt)});
  }
}

}  // namespace dln::navstack
