#include "dln/navstack/dwa.hpp"

#include "dln/planning/global_path.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace dln::navstack {

namespace {

constexpr uint32_t kUnreached = std::numeric_limits<uint32_t>::max();
constexpr uint32_t kOrtho = 5, kDiag = 7;  // wavefront step weights (cells * 5)
constexpr double kMaxExtra = 5.0;          // cap of a cell's extra weight factor: 7 * 6 = 42 < kBuckets
constexpr uint32_t kBlockedFactor = 6;     // cells near obstacles: 5 * 6 = 30 per step

bool positiveFinite(double v) { return std::isfinite(v) && v > 0.0; }
bool nonNegativeFinite(double v) { return std::isfinite(v) && v >= 0.0; }

double wrapAngle(double a) {
  a = std::fmod(a + M_PI, 2.0 * M_PI);
  if (a < 0.0) a += 2.0 * M_PI;
  return a - M_PI;
}

}  // namespace

void DwaConfig::validate() const {
  if (!positiveFinite(max_v) || !positiveFinite(max_w)) throw ConfigError("dwa: max_v and max_w must be > 0");
  if (!std::isfinite(min_v) || min_v > max_v || min_v < -max_v)
    throw ConfigError("dwa: min_v must be in [-max_v, max_v]");
  if (!positiveFinite(acc_v) || !positiveFinite(acc_w) || !positiveFinite(control_period))
    throw ConfigError("dwa: acc_v, acc_w and control_period must be > 0");
  if (v_samples < 1 || w_samples < 1 || v_samples * w_samples > 10000)
    throw ConfigError("dwa: v_samples and w_samples must be >= 1 (and their product <= 10000)");
  if (!positiveFinite(sim_step) || !positiveFinite(sim_time) || sim_time < sim_step || sim_time / sim_step > 1000.0)
    throw ConfigError("dwa: need 0 < sim_step <= sim_time and at most 1000 steps");
  if (!positiveFinite(footprint.length) || !positiveFinite(footprint.width) || !nonNegativeFinite(footprint.padding))
    throw ConfigError("dwa: footprint length and width must be > 0, padding >= 0");
  if (!positiveFinite(circumscribed_radius)) throw ConfigError("dwa: circumscribed_radius must be > 0");
  if (!nonNegativeFinite(path_weight) || !nonNegativeFinite(goal_weight) || !nonNegativeFinite(obstacle_weight) ||
      !nonNegativeFinite(social_weight) || !nonNegativeFinite(speed_weight))
    throw ConfigError("dwa: the scoring weights must be >= 0");
  if (!positiveFinite(lookahead) || !nonNegativeFinite(forward_point_distance) || !positiveFinite(goal_tolerance))
    throw ConfigError("dwa: lookahead and goal_tolerance must be > 0, forward_point_distance >= 0");
  if (grid_downsample < 1 || grid_downsample > 16) throw ConfigError("dwa: grid_downsample must be in 1..16");
  if (!nonNegativeFinite(goal_field_social_factor) || !nonNegativeFinite(goal_field_obstacle_factor) ||
      !nonNegativeFinite(goal_field_max_person_speed))
    throw ConfigError("dwa: goal_field_social_factor, goal_field_obstacle_factor, goal_field_max_person_speed must be >= 0");
  if (!nonNegativeFinite(grid_block_radius) || !nonNegativeFinite(unreachable_penalty))
    throw ConfigError("dwa: grid_block_radius and unreachable_penalty must be >= 0");
  if (!nonNegativeFinite(person_radius) || !nonNegativeFinite(person_margin) || !nonNegativeFinite(person_reject_time))
    throw ConfigError("dwa: person_radius, person_margin and person_reject_time must be >= 0");
  if (!nonNegativeFinite(brake_speed) || !positiveFinite(recovery_w) || !positiveFinite(recovery_rotate_angle) ||
      !positiveFinite(backup_speed) || !positiveFinite(backup_distance))
    throw ConfigError("dwa: brake_speed >= 0; recovery_w, recovery_rotate_angle, backup_speed, backup_distance > 0");
  if (!nonNegativeFinite(stuck_timeout) || !nonNegativeFinite(stuck_distance) || !nonNegativeFinite(stuck_angle))
    throw ConfigError("dwa: stuck_timeout, stuck_distance and stuck_angle must be >= 0");
  if (!nonNegativeFinite(progress_timeout) || !nonNegativeFinite(progress_distance))
    throw ConfigError("dwa: progress_timeout and progress_distance must be >= 0");
  if (!nonNegativeFinite(social_patience) || !std::isfinite(social_relief) || social_relief < 0.0 || social_relief > 1.0)
    throw ConfigError("dwa: social_patience must be >= 0 and social_relief in [0, 1]");
  if (!nonNegativeFinite(twirling_weight) || !positiveFinite(max_rollout_rotation))
    throw ConfigError("dwa: twirling_weight must be >= 0, max_rollout_rotation > 0");
  if (!nonNegativeFinite(replan_interval) || !positiveFinite(replan_robot_radius))
    throw ConfigError("dwa: replan_interval must be >= 0, replan_robot_radius > 0");
  if (!nonNegativeFinite(path_search_back) || !nonNegativeFinite(path_search_ahead))
    throw ConfigError("dwa: path_search_back and path_search_ahead must be >= 0");
}

DwaConfig DwaConfig::expert() {
  DwaConfig c;
  // Session 10: on E4 train 0-299 the predicting expert (social weight 6, 0.8 m clearance for
  // 2 s) had 227 PS events against the baseline's 167: it stopped to let people pass just
  // ahead and they walked into its personal space. The snapshot with weight 9 has 122 and
  // reaches 295 of 300; without the patience (weight 9 for ever) it reached 289.
  c.predict_people = false;
  c.social_weight = 9.0;
  c.social_patience = 8.0;
  c.social_relief = 0.2;
  c.sim_time = 3.0;
  c.progress_timeout = 15.0;
  c.recovery_backup_first = true;
  return c;
}

DwaPlanner::DwaPlanner(const DwaConfig& config) : config_(config) {
  config_.validate();
  for (auto& b : buckets_) b.reserve(256);
}

void DwaPlanner::reset() {
  input_.clear();
  path_.clear();
  arc_.clear();
  hint_ = SIZE_MAX;
  calls_ = 0;
  last_replan_ = -1000000;
  anchor_set_ = false;
  anchor_ticks_ = 0;
  progress_.ticks = -1;
  patience_.ticks = -1;
  running_ = Command::Mode::Normal;
  running_left_ = 0;
}

void DwaPlanner::updatePath(const std::vector<planning::Point>& path) {
  bool same = path.size() == input_.size();
  for (size_t i = 0; same && i < path.size(); ++i) same = path[i].x == input_[i].x && path[i].y == input_[i].y;
  if (same) return;
  input_ = path;
  progress_.ticks = -1;  // a new goal (a re-plan keeps it: its remaining distance is comparable)
  patience_.ticks = -1;
  setActivePath(path);
}

void DwaPlanner::setActivePath(const std::vector<planning::Point>& path) {
  path_ = path;
  arc_.resize(path_.size());
  if (!arc_.empty()) arc_[0] = 0.0;
  for (size_t i = 1; i < path_.size(); ++i)
    arc_[i] = arc_[i - 1] + std::hypot(path_[i].x - path_[i - 1].x, path_[i].y - path_[i - 1].y);
  hint_ = SIZE_MAX;
}

size_t DwaPlanner::closestIndex(const planning::Point& robot) {
  size_t lo = 0, hi = path_.size() - 1;
  if (hint_ < path_.size()) {
    lo = hint_;
    while (lo > 0 && arc_[hint_] - arc_[lo - 1] <= config_.path_search_back) --lo;
    hi = hint_;
    while (hi + 1 < path_.size() && arc_[hi + 1] - arc_[hint_] <= config_.path_search_ahead) ++hi;
  }
  size_t best = lo;
  double best_d = std::numeric_limits<double>::infinity();
  for (size_t i = lo; i <= hi; ++i) {
    const double dx = path_[i].x - robot.x, dy = path_[i].y - robot.y;
    const double d = dx * dx + dy * dy;
    if (d < best_d) {
      best_d = d;
      best = i;
    }
  }
  hint_ = best;
  return best;
}

void DwaPlanner::wavefront(std::vector<uint32_t>& field, bool weighted) {
  // Dial's algorithm: integer weights < kBuckets, so a bucket never receives while it is
  // being drained. blocked_: 0 free, 1 near an obstacle, 2 the grid's border (never
  // entered, so neighbours need no bounds checks). Free cells spread to free cells (weighted:
  // entering cell n costs w_ortho_[n] / w_diag_[n] instead of 5 / 7; no corner cutting);
  // cells near obstacles are entered at kBlockedFactor times the cost and spread only among
  // themselves, so the wave never passes a gap that is too narrow but a robot already close
  // to an obstacle still sees which way is better. Stops once every target cell (around the
  // robot, where rollouts are scored) is settled; cells near obstacles next to them have
  // been relaxed by then (deeper ones may stay unreached).
  size_t pending = 0;
  for (const auto& b : buckets_) pending += b.size();
  int remaining = targets_;
  const int gw = gw_;
  const uint8_t* blocked = blocked_.data();
  const uint8_t* target = target_.data();
  const uint8_t* wo = w_ortho_.data();
  const uint8_t* wd = w_diag_.data();
  uint32_t* f = field.data();
  uint32_t cur = 0;
  auto relax = [&](int32_t n, uint32_t w) {
    const uint32_t nd = cur + w;
    if (nd < f[n]) {
      f[n] = nd;
      buckets_[nd & (kBuckets - 1)].push_back(n);
      ++pending;
    }
  };
  constexpr uint32_t kSoftOrtho = kOrtho * kBlockedFactor;
  const int32_t ortho[4] = {-1, 1, -gw, gw};
  while (pending > 0 && remaining > 0) {
    auto& bucket = buckets_[cur & (kBuckets - 1)];
    for (size_t bi = 0; bi < bucket.size(); ++bi) {
      const int32_t idx = bucket[bi];
      if (f[idx] != cur) continue;
      remaining -= target[idx];
      if (blocked[idx]) {  // near an obstacle: only into cells near obstacles
        for (const int32_t o : ortho)
          if (blocked[idx + o] == 1) relax(idx + o, kSoftOrtho);
        continue;
      }
      const uint8_t bl = blocked[idx - 1], br = blocked[idx + 1], bd = blocked[idx - gw], bu = blocked[idx + gw];
      auto step = [&](int32_t n, uint8_t b, bool diagonal) {
        if (b == 0) relax(n, weighted ? (diagonal ? wd[n] : wo[n]) : (diagonal ? kDiag : kOrtho));
        else if (b == 1 && !diagonal) relax(n, kSoftOrtho);
      };
      step(idx - 1, bl, false);
      step(idx + 1, br, false);
      step(idx - gw, bd, false);
      step(idx + gw, bu, false);
      // diagonals only between two free orthogonal neighbours (no corner cutting)
      if (!bl && !bd) step(idx - gw - 1, blocked[idx - gw - 1], true);
      if (!br && !bd) step(idx - gw + 1, blocked[idx - gw + 1], true);
      if (!bl && !bu) step(idx + gw - 1, blocked[idx + gw - 1], true);
      if (!br && !bu) step(idx + gw + 1, blocked[idx + gw + 1], true);
    }
    pending -= bucket.size();
    bucket.clear();
    ++cur;
  }
  for (auto& b : buckets_) b.clear();
  last_targets_reached_ = targets_ - remaining;
}

void DwaPlanner::buildFields(const LayeredCostmap& cm, const Pose2& robot, double reach, size_t closest,
                             size_t goal_index) {
  const int ds = config_.grid_downsample;
  const int iw = std::max(1, cm.windowWidth() / ds), ih = std::max(1, cm.windowHeight() / ds);
  gw_ = iw + 2;  // + a blocked border
  gh_ = ih + 2;
  gres_ = cm.resolution() * ds;
  gox_ = cm.windowOriginX() - gres_;
  goy_ = cm.windowOriginY() - gres_;
  const size_t n = static_cast<size_t>(gw_) * gh_;
  blocked_.assign(n, 2);
  target_.assign(n, 0);
  path_field_.resize(n);
  goal_field_.resize(n);
  extra_.assign(n, 0.0f);
  w_ortho_.resize(n);
  w_diag_.resize(n);
  const double rb = config_.grid_block_radius / cm.resolution();
  const float block2 = static_cast<float>(rb * rb);
  const int fw = cm.windowWidth();
  const float k_obstacle = static_cast<float>(config_.goal_field_obstacle_factor / 252.0);
  for (int j = 0; j < ih; ++j) {
    for (int i = 0; i < iw; ++i) {
      float m = LayeredCostmap::kFar;
      int m_idx = j * ds * fw + i * ds;
      for (int b = 0; b < ds; ++b)
        for (int a = 0; a < ds; ++a) {
          const int fi = (j * ds + b) * fw + i * ds + a;
          const float d2 = cm.distance2Cells(fi);
          if (d2 < m) {
            m = d2;
            m_idx = fi;
          }
        }
      const size_t c = static_cast<size_t>(j + 1) * gw_ + i + 1;
      blocked_[c] = m < block2 ? 1 : 0;
      if (k_obstacle > 0.0f) extra_[c] = k_obstacle * cm.inflationAt(m_idx);
    }
  }
  goal_weighted_ = config_.goal_field_obstacle_factor > 0.0;
  // the goal field's social weights: the people of the costmap's snapshot, analytic
  if (config_.goal_field_social_factor > 0.0) {
    const ProxemicModel& model = cm.proxemic();
    const double k_social = config_.goal_field_social_factor / model.config().amplitude;
    const double max_speed2 = config_.goal_field_max_person_speed * config_.goal_field_max_person_speed;
    for (const Person& person : cm.people()) {
      if (person.vx * person.vx + person.vy * person.vy > max_speed2) continue;  // walking: left to the rollouts
      const ProxemicModel::Prepared p = model.prepare(person);
      const int j_lo = std::max(1, static_cast<int>(std::floor((p.y - p.radius - goy_) / gres_)));
      const int j_hi = std::min(gh_ - 2, static_cast<int>(std::floor((p.y + p.radius - goy_) / gres_)));
      for (int j = j_lo; j <= j_hi; ++j) {
        const double y = goy_ + (j + 0.5) * gres_;
        double x_lo, x_hi;
        if (!model.rowSpan(p, y, &x_lo, &x_hi)) continue;
        const int i_lo = std::max(1, static_cast<int>(std::floor((x_lo - gox_) / gres_ - 0.5)));
        const int i_hi = std::min(gw_ - 2, static_cast<int>(std::floor((x_hi - gox_) / gres_ + 0.5)));
        for (int i = i_lo; i <= i_hi; ++i) {
          const double sc = model.eval(p, gox_ + (i + 0.5) * gres_, y);
          if (sc > 0.0) {
            extra_[static_cast<size_t>(j) * gw_ + i] += static_cast<float>(k_social * sc);
            goal_weighted_ = true;
          }
        }
      }
    }
  }
  if (goal_weighted_) {
    for (size_t c = 0; c < n; ++c) {
      const float m = 1.0f + std::min(static_cast<float>(kMaxExtra), extra_[c]);
      w_ortho_[c] = static_cast<uint8_t>(kOrtho * m + 0.5f);
      w_diag_[c] = static_cast<uint8_t>(kDiag * m + 0.5f);
    }
  }
  // targets: the square around the robot that endpoints, forward points and their
  // interpolation corners can reach
  targets_ = 0;
  {
    const double h = reach + 2.0 * gres_;
    const int i_lo = std::max(1, static_cast<int>(std::floor((robot.x - h - gox_) / gres_)));
    const int i_hi = std::min(gw_ - 2, static_cast<int>(std::floor((robot.x + h - gox_) / gres_)));
    const int j_lo = std::max(1, static_cast<int>(std::floor((robot.y - h - goy_) / gres_)));
    const int j_hi = std::min(gh_ - 2, static_cast<int>(std::floor((robot.y + h - goy_) / gres_)));
    for (int j = j_lo; j <= j_hi; ++j)
      for (int i = i_lo; i <= i_hi; ++i) {
        const size_t c = static_cast<size_t>(j) * gw_ + i;
        if (!blocked_[c]) {
          target_[c] = 1;
          ++targets_;
        }
      }
  }
  auto cellOf = [&](const planning::Point& p) -> int {
    const double fx = (p.x - gox_) / gres_, fy = (p.y - goy_) / gres_;
    if (!(fx >= 1.0 && fy >= 1.0 && fx < gw_ - 1 && fy < gh_ - 1)) return -1;
    return static_cast<int>(fy) * gw_ + static_cast<int>(fx);
  };
  // path field: seeds on the path between the closest point and the local goal
  std::fill(path_field_.begin(), path_field_.end(), kUnreached);
  for (auto& b : buckets_) b.clear();
  path_field_ok_ = false;
  for (size_t j = closest; j <= goal_index && j < path_.size(); ++j) {
    const int c = cellOf(path_[j]);
    if (c < 0 || blocked_[static_cast<size_t>(c)] || path_field_[static_cast<size_t>(c)] == 0) continue;
    path_field_[static_cast<size_t>(c)] = 0;
    buckets_[0].push_back(c);
    path_field_ok_ = true;
  }
  if (path_field_ok_) wavefront(path_field_, false);
  // goal field: the local goal, or the next free path point after it (at most 2 m further),
  // or the last free one before it
  std::fill(goal_field_.begin(), goal_field_.end(), kUnreached);
  for (auto& b : buckets_) b.clear();
  goal_field_ok_ = false;
  goal_targets_reached_ = 0;
  goal_seed_ = path_[goal_index];
  int seed = -1;
  for (size_t j = goal_index; j < path_.size() && arc_[j] - arc_[goal_index] <= 2.0; ++j) {
    const int c = cellOf(path_[j]);
    if (c >= 0 && !blocked_[static_cast<size_t>(c)]) {
      seed = c;
      goal_seed_ = path_[j];
      break;
    }
  }
  for (size_t j = goal_index; seed < 0 && j > closest; --j) {
    const int c = cellOf(path_[j - 1]);
    if (c >= 0 && !blocked_[static_cast<size_t>(c)]) {
      seed = c;
      goal_seed_ = path_[j - 1];
    }
  }
  if (seed >= 0) {
    goal_field_[static_cast<size_t>(seed)] = 0;
    buckets_[0].push_back(seed);
    goal_field_ok_ = true;
    wavefront(goal_field_, goal_weighted_);
    goal_targets_reached_ = last_targets_reached_;
  }
}

double DwaPlanner::fieldValue(const std::vector<uint32_t>& field, double x, double y,
                              const planning::Point& fallback, bool* reached) const {
  const double fx = (x - gox_) / gres_ - 0.5, fy = (y - goy_) / gres_ - 0.5;
  const int i0 = static_cast<int>(std::floor(fx)), j0 = static_cast<int>(std::floor(fy));
  const double tx = fx - i0, ty = fy - j0;
  double vals[4];
  double wts[4] = {(1 - tx) * (1 - ty), tx * (1 - ty), (1 - tx) * ty, tx * ty};
  int ok = 0;
  double best = std::numeric_limits<double>::infinity();
  int best_k = -1;
  for (int k = 0; k < 4; ++k) {
    const int i = i0 + (k & 1), j = j0 + (k >> 1);
    vals[k] = std::numeric_limits<double>::infinity();
    if (i < 0 || j < 0 || i >= gw_ || j >= gh_) continue;
    const uint32_t v = field[static_cast<size_t>(j) * gw_ + i];
    if (v == kUnreached) continue;
    vals[k] = v * (gres_ / kOrtho);
    ++ok;
    if (wts[k] > (best_k < 0 ? -1.0 : wts[best_k])) {
      best_k = k;
      best = vals[k];
    }
  }
  if (ok == 4) {
    *reached = true;
    return wts[0] * vals[0] + wts[1] * vals[1] + wts[2] * vals[2] + wts[3] * vals[3];
  }
  if (ok > 0) {  // the nearest reachable corner
    *reached = true;
    return best;
  }
  *reached = false;
  return std::hypot(fallback.x - x, fallback.y - y) + config_.unreachable_penalty;
}

bool DwaPlanner::poseCollides(const LayeredCostmap& cm, double x, double y, double c, double s) const {
  const double pad = bare_ ? 0.0 : config_.footprint.padding;
  if (config_.footprint_model == FootprintModel::Circle)
    return cm.circleInCollision(x, y, config_.circumscribed_radius + pad);
  return cm.rectangleInCollision(x, y, c, s, 0.5 * config_.footprint.length + pad, 0.5 * config_.footprint.width + pad);
}

bool DwaPlanner::rotationFree(const LayeredCostmap& cm, const Pose2& robot, double dir, double angle,
                              std::vector<Pose2>* poses) const {
  const int steps = std::max(1, static_cast<int>(std::ceil(angle / 0.1)));
  if (poses) poses->assign(1, robot);
  for (int k = 1; k <= steps; ++k) {
    const double yaw = robot.yaw + dir * angle * k / steps;
    if (poseCollides(cm, robot.x, robot.y, std::cos(yaw), std::sin(yaw))) return false;
    if (poses) poses->push_back({robot.x, robot.y, wrapAngle(yaw)});
  }
  return true;
}

bool DwaPlanner::backupFree(const LayeredCostmap& cm, const Pose2& robot, double distance,
                            std::vector<Pose2>* poses) const {
  const double c = std::cos(robot.yaw), s = std::sin(robot.yaw);
  const int steps = std::max(1, static_cast<int>(std::ceil(distance / 0.05)));
  if (poses) poses->assign(1, robot);
  for (int k = 1; k <= steps; ++k) {
    const double d = distance * k / steps;
    const double x = robot.x - c * d, y = robot.y - s * d;
    if (poseCollides(cm, x, y, c, s)) return false;
    if (poses) poses->push_back({x, y, robot.yaw});
  }
  return true;
}

Command DwaPlanner::recover(const Pose2& robot, double v, const planning::Point& lg, const LayeredCostmap& cm,
                            Command cmd, bool persist) {
  cmd.recovery = true;
  cmd.v = 0.0;
  cmd.w = 0.0;
  cmd.trajectory.assign(1, robot);
  if (std::abs(v) > config_.brake_speed) {
    cmd.mode = Command::Mode::Brake;
    return cmd;
  }
  const double err = wrapAngle(std::atan2(lg.y - robot.y, lg.x - robot.x) - robot.yaw);
  const double first = err >= 0.0 ? 1.0 : -1.0;
  const double w = std::min(config_.recovery_w, config_.max_w);
  auto backUp = [&]() {
    cmd.mode = Command::Mode::BackUp;
    cmd.v = -std::min(config_.backup_speed, config_.max_v);
    if (persist) {
      running_ = Command::Mode::BackUp;
      running_left_ = static_cast<int>(std::ceil(config_.backup_distance / -cmd.v / config_.control_period)) - 1;
    }
    return cmd;
  };
  // with the padded footprint; then, wedged within the padding (e.g. beside a mark the
  // lidar cannot see to clear), with the bare one rather than stopping for good
  for (const bool bare : {false, true}) {
    if (bare && config_.footprint.padding <= 0.0) break;
    bare_ = bare;
    // the local goal behind: backing up goes toward it
    if (std::abs(err) > 2.0 && backupFree(cm, robot, config_.backup_distance, &cmd.trajectory)) {
      bare_ = false;
      return backUp();
    }
    for (const double dir : {first, -first}) {
      // expert: blocked on the local goal's side, backing up makes room to turn that way
      // (turning away only to have the planner turn back again oscillates in place)
      if (dir != first && config_.recovery_backup_first &&
          backupFree(cm, robot, config_.backup_distance, &cmd.trajectory)) {
        bare_ = false;
        return backUp();
      }
      if (rotationFree(cm, robot, dir, config_.recovery_rotate_angle, &cmd.trajectory)) {
        bare_ = false;
        cmd.mode = Command::Mode::Rotate;
        cmd.w = dir * w;
        if (persist) {
          running_ = Command::Mode::Rotate;
          running_dir_ = dir;
          running_left_ = static_cast<int>(std::ceil(config_.recovery_rotate_angle / w / config_.control_period)) - 1;
        }
        return cmd;
      }
    }
    if (backupFree(cm, robot, config_.backup_distance, &cmd.trajectory)) {
      bare_ = false;
      return backUp();
    }
  }
  bare_ = false;
  cmd.trajectory.assign(1, robot);
  cmd.mode = Command::Mode::Stop;
  return cmd;
}

int DwaPlanner::rolloutSteps(double w, int steps, double dt) const {
  const double turn = std::abs(w) * dt;
  if (turn * steps <= config_.max_rollout_rotation) return steps;
  return std::max(1, static_cast<int>(config_.max_rollout_rotation / turn));
}

bool DwaPlanner::replanAllowed() const {
  return config_.replan && (calls_ - last_replan_) * config_.control_period >= config_.replan_interval;
}

bool DwaPlanner::replan(const Pose2& robot, const LayeredCostmap& cm) {
  last_replan_ = calls_;
  planning::CostGridConfig grid_config;
  grid_config.robot_radius = config_.replan_robot_radius;
  grid_config.unknown_is_obstacle = true;
  // all marks first; then only the marks within the window (far ones may be stale: out of
  // the lidar's sight nothing clears them)
  for (const bool window_only : {false, true}) {
    try {
      const planning::CostGrid grid(cm.mapWithObstacles(window_only), grid_config);
      planning::GlobalPath plan = planning::planGlobalPath(grid, {robot.x, robot.y}, input_.back(),
                                                           planning::GlobalPlannerConfig{}, dijkstra_);
      if (plan.points.size() < 2) return false;
      setActivePath(plan.points);
      ++replans_;
      return true;
    } catch (const planning::PlanningError&) {
      // no way around what is known: try with less, else keep the current path
    }
  }
  return false;
}

double DwaPlanner::remainingDistance(const Pose2& robot, size_t closest) const {
  const planning::Point& cp = path_[closest];
  return arc_.back() - arc_[closest] + std::hypot(cp.x - robot.x, cp.y - robot.y);
}

Command DwaPlanner::compute(const Pose2& robot, double v, double w, const std::vector<planning::Point>& global_path,
                            const LayeredCostmap& cm, const std::vector<Person>& people) {
  Command cmd;
  if (!std::isfinite(robot.x) || !std::isfinite(robot.y) || !std::isfinite(robot.yaw))
    throw InputError("dwa: the robot pose must be finite");
  if (!std::isfinite(v)) v = 0.0;
  if (!std::isfinite(w)) w = 0.0;
  if (global_path.empty()) {
    cmd.mode = Command::Mode::NoPath;
    cmd.trajectory.assign(1, robot);
    return cmd;
  }
  updatePath(global_path);
  ++calls_;
  const planning::Point rp{robot.x, robot.y};
  const planning::Point goal = path_.back();
  const double goal_dist = std::hypot(goal.x - robot.x, goal.y - robot.y);
  size_t closest = 0, goal_index = 0;
  auto localGoal = [&]() {
    closest = closestIndex(rp);
    goal_index = path_.size() - 1;
    for (size_t j = closest; j < path_.size(); ++j)
      if (arc_[j] - arc_[closest] >= config_.lookahead) {
        goal_index = j;
        break;
      }
    cmd.closest_index = closest;
    cmd.local_goal = path_[goal_index];
  };
  localGoal();
  if (goal_dist <= config_.goal_tolerance) {
    cmd.goal_reached = true;
    cmd.mode = Command::Mode::GoalReached;
    cmd.trajectory.assign(1, robot);
    return cmd;
  }
  // social patience: counted on every call, a running recovery's too
  if (config_.social_patience > 0.0) {
    cmd.social_relieved = patience_.update(remainingDistance(robot, closest), config_.progress_distance) *
                              config_.control_period >= config_.social_patience;
  }
  // a running recovery goes on while its motion stays collision-free
  if (running_left_ > 0) {
    --running_left_;
    cmd.recovery = true;
    if (running_ == Command::Mode::Rotate &&
        rotationFree(cm, robot, running_dir_, std::min(0.3, config_.recovery_rotate_angle), &cmd.trajectory)) {
      cmd.mode = Command::Mode::Rotate;
      cmd.w = running_dir_ * std::min(config_.recovery_w, config_.max_w);
      return cmd;
    }
    if (running_ == Command::Mode::BackUp &&
        backupFree(cm, robot, std::min(0.1, config_.backup_distance), &cmd.trajectory)) {
      cmd.mode = Command::Mode::BackUp;
      cmd.v = -std::min(config_.backup_speed, config_.max_v);
      return cmd;
    }
    running_left_ = 0;
    cmd.recovery = false;
  }
  running_ = Command::Mode::Normal;
  // progress watch
  if (!anchor_set_ || std::hypot(robot.x - anchor_.x, robot.y - anchor_.y) > config_.stuck_distance ||
      std::abs(wrapAngle(robot.yaw - anchor_.yaw)) > config_.stuck_angle) {
    anchor_ = robot;
    anchor_set_ = true;
    anchor_ticks_ = 0;
  } else {
    ++anchor_ticks_;
  }
  bool no_progress = false;
  if (config_.progress_timeout > 0.0) {
    no_progress = progress_.update(remainingDistance(robot, closest), config_.progress_distance) *
                      config_.control_period >= config_.progress_timeout;
  }
  if (no_progress ||
      (config_.stuck_timeout > 0.0 && anchor_ticks_ * config_.control_period >= config_.stuck_timeout)) {
    anchor_set_ = false;
    progress_.ticks = -1;
    // a new global path around what the lidar has seen (if allowed), and the recovery motions
    if (replanAllowed() && replan(robot, cm)) {
      cmd.replanned = true;
      localGoal();
    }
    return recover(robot, v, cmd.local_goal, cm, std::move(cmd), true);
  }
  // ---- dynamic window ----
  const double T = config_.control_period;
  const double vc = std::clamp(v, config_.min_v, config_.max_v), wc = std::clamp(w, -config_.max_w, config_.max_w);
  const double v_lo = std::max(config_.min_v, vc - config_.acc_v * T), v_hi = std::min(config_.max_v, vc + config_.acc_v * T);
  const double w_lo = std::max(-config_.max_w, wc - config_.acc_w * T), w_hi = std::min(config_.max_w, wc + config_.acc_w * T);
  const int nv = config_.v_samples, nw = config_.w_samples;
  const int steps = std::max(1, static_cast<int>(std::lround(config_.sim_time / config_.sim_step)));
  const double dt = config_.sim_step;
  const double horizon = steps * dt;
  const double fpd = config_.forward_point_distance * std::clamp((goal_dist - config_.goal_tolerance) / 1.0, 0.0, 1.0);
  const double reach = std::max(std::abs(v_lo), std::abs(v_hi)) * horizon;
  buildFields(cm, robot, reach + fpd, closest, goal_index);
  // the local goal cut off from the robot (within the window): plan around the obstacles seen
  if (targets_ > 0 && goal_targets_reached_ == 0 && replanAllowed() && replan(robot, cm)) {
    cmd.replanned = true;
    localGoal();
    buildFields(cm, robot, reach + fpd, closest, goal_index);
  }

  // ---- people: culled; expert: predicted per step, baseline: the costmap's snapshot ----
  const ProxemicModel& model = cm.proxemic();
  const bool predict = config_.predict_people;
  const std::vector<Person>& crowd = predict ? people : cm.people();
  const int per_person = predict ? steps : 1;
  active_.clear();
  step_prepared_.clear();
  const double thr = config_.circumscribed_radius + config_.person_radius + config_.person_margin;
  for (const Person& p : crowd) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.vx) || !std::isfinite(p.vy)) continue;
    const double speed = std::hypot(p.vx, p.vy);
    const double d0 = std::hypot(p.x - robot.x, p.y - robot.y);
    const double travel = predict ? speed * horizon : 0.0;
    if (d0 > reach + travel + std::max(predict ? thr : 0.0, model.supportRadius(speed)) + 0.1) continue;
    Active a;
    a.person = p;
    const double t_eff = predict ? std::min(thr, std::max(0.0, d0 - 0.05)) : 0.0;
    a.threshold2 = t_eff * t_eff;
    active_.push_back(a);
  }
  step_prepared_.resize(active_.size() * static_cast<size_t>(per_person));
  for (size_t a = 0; a < active_.size(); ++a)
    for (int k = 0; k < per_person; ++k)
      step_prepared_[a * per_person + k] = model.prepare(active_[a].person, predict ? (k + 1) * dt : 0.0);
  const double inv_amp = 1.0 / model.config().amplitude;
  const double social_weight = config_.social_weight * (cmd.social_relieved ? config_.social_relief : 1.0);
  const int reject_steps = config_.person_reject_time > 0.0
                               ? static_cast<int>(std::lround(config_.person_reject_time / dt))
                               : steps;

  // ---- rollouts ----
  const double c0 = std::cos(robot.yaw), s0 = std::sin(robot.yaw);
  const double res = cm.resolution();
  const double e = 0.70710678118654752 * res;
  const double hx = 0.5 * config_.footprint.length + config_.footprint.padding;
  const double hy = 0.5 * config_.footprint.width + config_.footprint.padding;
  const double free_r = (config_.footprint_model == FootprintModel::Circle
                             ? config_.circumscribed_radius + config_.footprint.padding
                             : std::hypot(hx, hy)) + e;
  const float free_d2 = static_cast<float>((free_r / res) * (free_r / res));
  double best_score = std::numeric_limits<double>::infinity();
  double best_v = 0.0, best_w = 0.0;
  for (int iw = 0; iw < nw; ++iw) {
    const double wi = nw == 1 ? 0.5 * (w_lo + w_hi) : w_lo + (w_hi - w_lo) * iw / (nw - 1);
    const double cw = std::cos(wi * dt), sw = std::sin(wi * dt);
    const double ch0 = std::cos(robot.yaw + 0.5 * wi * dt), sh0 = std::sin(robot.yaw + 0.5 * wi * dt);
    const int n_steps = rolloutSteps(wi, steps, dt);
    for (int iv = 0; iv < nv; ++iv) {
      const double vi = nv == 1 ? 0.5 * (v_lo + v_hi) : v_lo + (v_hi - v_lo) * iv / (nv - 1);
      ++cmd.sampled;
      double x = robot.x, y = robot.y;
      double c = c0, s = s0, ch = ch0, sh = sh0;
      bool valid = true;
      int max_cost = 0;
      double social = 0.0;
      for (int k = 1; k <= n_steps; ++k) {
        x += vi * dt * ch;
        y += vi * dt * sh;
        double t = ch * cw - sh * sw;
        sh = sh * cw + ch * sw;
        ch = t;
        t = c * cw - s * sw;
        s = s * cw + c * sw;
        c = t;
        const int idx = cm.windowIndex(x, y);
        if (idx < 0) {
          valid = false;
          break;
        }
        if (cm.distance2Cells(idx) < free_d2 && poseCollides(cm, x, y, c, s)) {
          valid = false;
          break;
        }
        max_cost = std::max<int>(max_cost, cm.inflationAt(idx));
        double sc = 0.0;
        const size_t kk = predict ? static_cast<size_t>(k - 1) : 0;
        for (size_t a = 0; a < active_.size(); ++a) {
          const ProxemicModel::Prepared& pp = step_prepared_[a * per_person + kk];
          const double dx = x - pp.x, dy = y - pp.y;
          if (k <= reject_steps && dx * dx + dy * dy < active_[a].threshold2) {
            valid = false;
            break;
          }
          sc = std::max(sc, model.eval(pp, x, y));
        }
        if (!valid) break;
        social += sc;
      }
      if (!valid) continue;
      ++cmd.valid;
      bool reached = false;
      const double pdist = path_field_ok_ ? fieldValue(path_field_, x, y, cmd.local_goal, &reached)
                                          : std::hypot(cmd.local_goal.x - x, cmd.local_goal.y - y);
      const double fx = x + fpd * c, fy = y + fpd * s;
      const double gdist = goal_field_ok_ ? fieldValue(goal_field_, fx, fy, goal_seed_, &reached)
                                          : std::hypot(goal_seed_.x - fx, goal_seed_.y - fy) + config_.unreachable_penalty;
      const double score = config_.path_weight * pdist + config_.goal_weight * gdist +
                           config_.obstacle_weight * max_cost / 252.0 +
                           social_weight * social * inv_amp * dt * steps / n_steps +
                           config_.speed_weight * (config_.max_v - vi) / config_.max_v +
                           config_.twirling_weight * std::abs(wi) / config_.max_w;
      if (score < best_score) {
        best_score = score;
        best_v = vi;
        best_w = wi;
      }
    }
  }
  if (cmd.valid == 0) return recover(robot, v, cmd.local_goal, cm, std::move(cmd), false);
  cmd.v = best_v;
  cmd.w = best_w;
  cmd.score = best_score;
  const int best_steps = rolloutSteps(best_w, steps, dt);
  cmd.trajectory.reserve(static_cast<size_t>(best_steps) + 1);
  cmd.trajectory.push_back(robot);
  double x = robot.x, y = robot.y;
  for (int k = 1; k <= best_steps; ++k) {
    const double yaw_mid = robot.yaw + (k - 0.5) * best_w * dt;
    x += best_v * dt * std::cos(yaw_mid);
    y += best_v * dt * std::sin(yaw_mid);
    cmd.trajectory.push_back({x, y, wrapAngle(robot.yaw + k * best_w * dt)});
  }
  return cmd;
}

}  // namespace dln::navstack
