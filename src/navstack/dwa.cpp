#include "dln/navstack/dwa.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace dln::navstack {

namespace {

constexpr uint32_t kUnreached = std::numeric_limits<uint32_t>::max();
constexpr uint32_t kOrtho = 5, kDiag = 7;  // wavefront step weights (cells * 5)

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
  if (!nonNegativeFinite(grid_block_radius) || !nonNegativeFinite(unreachable_penalty))
    throw ConfigError("dwa: grid_block_radius and unreachable_penalty must be >= 0");
  if (!nonNegativeFinite(person_radius) || !nonNegativeFinite(person_margin))
    throw ConfigError("dwa: person_radius and person_margin must be >= 0");
  if (!nonNegativeFinite(brake_speed) || !positiveFinite(recovery_w) || !positiveFinite(recovery_rotate_angle) ||
      !positiveFinite(backup_speed) || !positiveFinite(backup_distance))
    throw ConfigError("dwa: brake_speed >= 0; recovery_w, recovery_rotate_angle, backup_speed, backup_distance > 0");
  if (!nonNegativeFinite(path_search_back) || !nonNegativeFinite(path_search_ahead))
    throw ConfigError("dwa: path_search_back and path_search_ahead must be >= 0");
}

DwaConfig DwaConfig::expert() {
  DwaConfig c;
  c.predict_people = true;
  c.sim_time = 3.0;
  return c;
}

DwaPlanner::DwaPlanner(const DwaConfig& config) : config_(config) {
  config_.validate();
  for (auto& b : buckets_) b.reserve(1024);
}

void DwaPlanner::reset() {
  path_.clear();
  arc_.clear();
  hint_ = SIZE_MAX;
}

void DwaPlanner::updatePath(const std::vector<planning::Point>& path) {
  bool same = path.size() == path_.size();
  for (size_t i = 0; same && i < path.size(); ++i) same = path[i].x == path_[i].x && path[i].y == path_[i].y;
  if (same) return;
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

void DwaPlanner::wavefront(std::vector<uint32_t>& field) {
  // Dial's algorithm: integer weights 5 and 7 < 8 buckets, so a bucket never receives while
  // it is being drained.
  size_t pending = 0;
  for (const auto& b : buckets_) pending += b.size();
  uint32_t cur = 0;
  while (pending > 0) {
    auto& bucket = buckets_[cur & 7u];
    for (size_t bi = 0; bi < bucket.size(); ++bi) {
      const int32_t idx = bucket[bi];
      if (field[static_cast<size_t>(idx)] != cur) continue;
      const int x = idx % gw_, y = idx / gw_;
      const bool l = x > 0, r = x + 1 < gw_, d = y > 0, u = y + 1 < gh_;
      const bool fl = l && !blocked_[static_cast<size_t>(idx - 1)];
      const bool fr = r && !blocked_[static_cast<size_t>(idx + 1)];
      const bool fd = d && !blocked_[static_cast<size_t>(idx - gw_)];
      const bool fu = u && !blocked_[static_cast<size_t>(idx + gw_)];
      auto relax = [&](int32_t n, uint32_t w) {
        const uint32_t nd = cur + w;
        if (nd < field[static_cast<size_t>(n)]) {
          field[static_cast<size_t>(n)] = nd;
          buckets_[nd & 7u].push_back(n);
          ++pending;
        }
      };
      if (fl) relax(idx - 1, kOrtho);
      if (fr) relax(idx + 1, kOrtho);
      if (fd) relax(idx - gw_, kOrtho);
      if (fu) relax(idx + gw_, kOrtho);
      // diagonals only between two free orthogonal neighbours (no corner cutting)
      if (fl && fd && !blocked_[static_cast<size_t>(idx - gw_ - 1)]) relax(idx - gw_ - 1, kDiag);
      if (fr && fd && !blocked_[static_cast<size_t>(idx - gw_ + 1)]) relax(idx - gw_ + 1, kDiag);
      if (fl && fu && !blocked_[static_cast<size_t>(idx + gw_ - 1)]) relax(idx + gw_ - 1, kDiag);
      if (fr && fu && !blocked_[static_cast<size_t>(idx + gw_ + 1)]) relax(idx + gw_ + 1, kDiag);
    }
    pending -= bucket.size();
    bucket.clear();
    ++cur;
  }
}

void DwaPlanner::buildFields(const LayeredCostmap& cm, size_t closest, size_t goal_index) {
  const int ds = config_.grid_downsample;
  gw_ = std::max(1, cm.windowWidth() / ds);
  gh_ = std::max(1, cm.windowHeight() / ds);
  gres_ = cm.resolution() * ds;
  gox_ = cm.windowOriginX();
  goy_ = cm.windowOriginY();
  const size_t n = static_cast<size_t>(gw_) * gh_;
  blocked_.resize(n);
  path_field_.resize(n);
  goal_field_.resize(n);
  const double rb = config_.grid_block_radius / cm.resolution();
  const float block2 = static_cast<float>(rb * rb);
  const int fw = cm.windowWidth(), fh = cm.windowHeight();
  for (int j = 0; j < gh_; ++j) {
    for (int i = 0; i < gw_; ++i) {
      float m = LayeredCostmap::kFar;
      for (int b = 0; b < ds; ++b) {
        const int fy = j * ds + b;
        if (fy >= fh) break;
        for (int a = 0; a < ds; ++a) {
          const int fx = i * ds + a;
          if (fx >= fw) break;
          m = std::min(m, cm.distance2Cells(fy * fw + fx));
        }
      }
      blocked_[static_cast<size_t>(j) * gw_ + i] = m < block2 ? 1 : 0;
    }
  }
  auto cellOf = [&](const planning::Point& p) -> int {
    const double fx = (p.x - gox_) / gres_, fy = (p.y - goy_) / gres_;
    if (!(fx >= 0.0 && fy >= 0.0 && fx < gw_ && fy < gh_)) return -1;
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
  if (path_field_ok_) wavefront(path_field_);
  // goal field: the local goal, or the next free path point after it (at most 2 m further),
  // or the last free one before it
  std::fill(goal_field_.begin(), goal_field_.end(), kUnreached);
  for (auto& b : buckets_) b.clear();
  goal_field_ok_ = false;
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
    wavefront(goal_field_);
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
  if (config_.footprint_model == FootprintModel::Circle)
    return cm.circleInCollision(x, y, config_.circumscribed_radius + config_.footprint.padding);
  return cm.rectangleInCollision(x, y, c, s, 0.5 * config_.footprint.length + config_.footprint.padding,
                                 0.5 * config_.footprint.width + config_.footprint.padding);
}

Command DwaPlanner::recover(const Pose2& robot, double v, const planning::Point& lg, const LayeredCostmap& cm,
                            Command cmd) const {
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
  const int steps = std::max(1, static_cast<int>(std::ceil(config_.recovery_rotate_angle / 0.1)));
  for (const double dir : {first, -first}) {
    bool ok = true;
    std::vector<Pose2> poses(1, robot);
    for (int k = 1; k <= steps && ok; ++k) {
      const double yaw = robot.yaw + dir * config_.recovery_rotate_angle * k / steps;
      ok = !poseCollides(cm, robot.x, robot.y, std::cos(yaw), std::sin(yaw));
      poses.push_back({robot.x, robot.y, yaw});
    }
    if (ok) {
      cmd.mode = Command::Mode::Rotate;
      cmd.w = dir * std::min(config_.recovery_w, config_.max_w);
      cmd.trajectory = std::move(poses);
      return cmd;
    }
  }
  const double c = std::cos(robot.yaw), s = std::sin(robot.yaw);
  const int bsteps = std::max(1, static_cast<int>(std::ceil(config_.backup_distance / 0.05)));
  bool ok = true;
  std::vector<Pose2> poses(1, robot);
  for (int k = 1; k <= bsteps && ok; ++k) {
    const double d = config_.backup_distance * k / bsteps;
    const double x = robot.x - c * d, y = robot.y - s * d;
    ok = !poseCollides(cm, x, y, c, s);
    poses.push_back({x, y, robot.yaw});
  }
  if (ok) {
    cmd.mode = Command::Mode::BackUp;
    cmd.v = -std::min(config_.backup_speed, config_.max_v);
    cmd.trajectory = std::move(poses);
    return cmd;
  }
  cmd.mode = Command::Mode::Stop;
  return cmd;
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
  const planning::Point rp{robot.x, robot.y};
  const planning::Point goal = path_.back();
  const double goal_dist = std::hypot(goal.x - robot.x, goal.y - robot.y);
  const size_t closest = closestIndex(rp);
  cmd.closest_index = closest;
  size_t goal_index = path_.size() - 1;
  for (size_t j = closest; j < path_.size(); ++j)
    if (arc_[j] - arc_[closest] >= config_.lookahead) {
      goal_index = j;
      break;
    }
  cmd.local_goal = path_[goal_index];
  if (goal_dist <= config_.goal_tolerance) {
    cmd.goal_reached = true;
    cmd.mode = Command::Mode::GoalReached;
    cmd.trajectory.assign(1, robot);
    return cmd;
  }
  buildFields(cm, closest, goal_index);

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

  // ---- people (expert): culled, predicted per step ----
  const ProxemicModel& model = cm.proxemic();
  const bool predict = config_.predict_people;
  active_.clear();
  step_prepared_.clear();
  if (predict) {
    const double thr = config_.circumscribed_radius + config_.person_radius + config_.person_margin;
    const double reach = std::max(std::abs(v_lo), std::abs(v_hi)) * horizon;
    for (const Person& p : people) {
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.vx) || !std::isfinite(p.vy)) continue;
      const double speed = std::hypot(p.vx, p.vy);
      const double d0 = std::hypot(p.x - robot.x, p.y - robot.y);
      if (d0 > reach + speed * horizon + std::max(thr, model.supportRadius(speed)) + 0.1) continue;
      Active a;
      a.person = p;
      const double t_eff = std::min(thr, std::max(0.0, d0 - 0.05));
      a.threshold2 = t_eff * t_eff;
      active_.push_back(a);
    }
    step_prepared_.resize(active_.size() * static_cast<size_t>(steps));
    for (size_t a = 0; a < active_.size(); ++a)
      for (int k = 1; k <= steps; ++k)
        step_prepared_[a * steps + (k - 1)] = model.prepare(active_[a].person, k * dt);
  }
  const double inv_amp = 1.0 / model.config().amplitude;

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
    for (int iv = 0; iv < nv; ++iv) {
      const double vi = nv == 1 ? 0.5 * (v_lo + v_hi) : v_lo + (v_hi - v_lo) * iv / (nv - 1);
      ++cmd.sampled;
      double x = robot.x, y = robot.y;
      double c = c0, s = s0, ch = ch0, sh = sh0;
      bool valid = true;
      int max_cost = 0;
      double social = 0.0;
      for (int k = 1; k <= steps; ++k) {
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
        if (predict) {
          double sc = 0.0;
          for (size_t a = 0; a < active_.size(); ++a) {
            const ProxemicModel::Prepared& pp = step_prepared_[a * steps + (k - 1)];
            const double dx = x - pp.x, dy = y - pp.y;
            if (dx * dx + dy * dy < active_[a].threshold2) {
              valid = false;
              break;
            }
            sc = std::max(sc, model.eval(pp, x, y));
          }
          if (!valid) break;
          social += sc;
        } else {
          social += cm.socialAt(idx);
        }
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
                           config_.social_weight * social * inv_amp * dt +
                           config_.speed_weight * (config_.max_v - vi) / config_.max_v;
      if (score < best_score) {
        best_score = score;
        best_v = vi;
        best_w = wi;
      }
    }
  }
  if (cmd.valid == 0) return recover(robot, v, cmd.local_goal, cm, std::move(cmd));
  cmd.v = best_v;
  cmd.w = best_w;
  cmd.score = best_score;
  cmd.trajectory.reserve(static_cast<size_t>(steps) + 1);
  cmd.trajectory.push_back(robot);
  double x = robot.x, y = robot.y;
  for (int k = 1; k <= steps; ++k) {
    const double yaw_mid = robot.yaw + (k - 0.5) * best_w * dt;
    x += best_v * dt * std::cos(yaw_mid);
    y += best_v * dt * std::sin(yaw_mid);
    cmd.trajectory.push_back({x, y, wrapAngle(robot.yaw + k * best_w * dt)});
  }
  return cmd;
}

}  // namespace dln::navstack
