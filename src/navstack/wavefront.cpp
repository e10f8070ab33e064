#include "dln/navstack/wavefront.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace dln::navstack {

namespace {

constexpr uint32_t kUnreached = std::numeric_limits<uint32_t>::max();
constexpr uint32_t kOrtho = 5, kDiag = 7;  // wavefront step weights (cells * 5)
constexpr double kMaxExtra = 5.0;          // cap of a cell's extra weight factor: 7 * 6 = 42 < kBuckets
constexpr uint32_t kBlockedFactor = 6;     // cells near obstacles: 5 * 6 = 30 per step

}  // namespace

WavefrontFields::WavefrontFields(const DwaConfig& config) : config_(config) {
  for (auto& b : buckets_) b.reserve(256);
}

void WavefrontFields::build(const LayeredCostmap& cm, const Pose2& robot, double reach,
                            const std::vector<planning::Point>& path, const std::vector<double>& arc, size_t closest,
                            size_t goal_index) {
  layout(cm);
  markBlocked(cm);
  goal_weighted_ = config_.goal_field_obstacle_factor > 0.0;
  if (config_.goal_field_social_factor > 0.0) addSocialWeights(cm);
  if (goal_weighted_) setStepWeights();
  markTargets(robot, reach);
  seedPath(path, closest, goal_index);
  seedGoal(path, arc, closest, goal_index);
}

void WavefrontFields::layout(const LayeredCostmap& cm) {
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
}

// blocked_ per grid cell (its costmap cells' nearest obstacle closer than grid_block_radius),
// and the obstacle part of the goal field's extra step weight
void WavefrontFields::markBlocked(const LayeredCostmap& cm) {
  const int ds = config_.grid_downsample;
  const int iw = gw_ - 2, ih = gh_ - 2;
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
}

// the goal field's social weights: the (nearly) standing people of the costmap's snapshot,
// analytic
void WavefrontFields::addSocialWeights(const LayeredCostmap& cm) {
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

void WavefrontFields::setStepWeights() {
  for (size_t c = 0; c < extra_.size(); ++c) {
    const float m = 1.0f + std::min(static_cast<float>(kMaxExtra), extra_[c]);
    w_ortho_[c] = static_cast<uint8_t>(kOrtho * m + 0.5f);
    w_diag_[c] = static_cast<uint8_t>(kDiag * m + 0.5f);
  }
}

// targets: the square around the robot that endpoints, forward points and their
// interpolation corners can reach
void WavefrontFields::markTargets(const Pose2& robot, double reach) {
  targets_ = 0;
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

int WavefrontFields::cellOf(const planning::Point& p) const {
  const double fx = (p.x - gox_) / gres_, fy = (p.y - goy_) / gres_;
  if (!(fx >= 1.0 && fy >= 1.0 && fx < gw_ - 1 && fy < gh_ - 1)) return -1;
  return static_cast<int>(fy) * gw_ + static_cast<int>(fx);
}

// path field: seeds on the path between the closest point and the local goal
void WavefrontFields::seedPath(const std::vector<planning::Point>& path, size_t closest, size_t goal_index) {
  std::fill(path_field_.begin(), path_field_.end(), kUnreached);
  for (auto& b : buckets_) b.clear();
  path_ok_ = false;
  for (size_t j = closest; j <= goal_index && j < path.size(); ++j) {
    const int c = cellOf(path[j]);
    if (c < 0 || blocked_[static_cast<size_t>(c)] || path_field_[static_cast<size_t>(c)] == 0) continue;
    path_field_[static_cast<size_t>(c)] = 0;
    buckets_[0].push_back(c);
    path_ok_ = true;
  }
  if (path_ok_) wavefront(path_field_, false);
}

// goal field: the local goal, or the next free path point after it (at most 2 m further),
// or the last free one before it
void WavefrontFields::seedGoal(const std::vector<planning::Point>& path, const std::vector<double>& arc,
                               size_t closest, size_t goal_index) {
  std::fill(goal_field_.begin(), goal_field_.end(), kUnreached);
  for (auto& b : buckets_) b.clear();
  goal_ok_ = false;
  goal_targets_reached_ = 0;
  goal_seed_ = path[goal_index];
  int seed = -1;
  for (size_t j = goal_index; j < path.size() && arc[j] - arc[goal_index] <= 2.0; ++j) {
    const int c = cellOf(path[j]);
    if (c >= 0 && !blocked_[static_cast<size_t>(c)]) {
      seed = c;
      goal_seed_ = path[j];
      break;
    }
  }
  for (size_t j = goal_index; seed < 0 && j > closest; --j) {
    const int c = cellOf(path[j - 1]);
    if (c >= 0 && !blocked_[static_cast<size_t>(c)]) {
      seed = c;
      goal_seed_ = path[j - 1];
    }
  }
  if (seed < 0) return;
  goal_field_[static_cast<size_t>(seed)] = 0;
  buckets_[0].push_back(seed);
  goal_ok_ = true;
  wavefront(goal_field_, goal_weighted_);
  goal_targets_reached_ = last_targets_reached_;
}

void WavefrontFields::wavefront(std::vector<uint32_t>& field, bool weighted) {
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

double WavefrontFields::value(const std::vector<uint32_t>& field, double x, double y,
                              const planning::Point& fallback) const {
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
  if (ok == 4) return wts[0] * vals[0] + wts[1] * vals[1] + wts[2] * vals[2] + wts[3] * vals[3];
  if (ok > 0) return best;  // the nearest reachable corner
  return std::hypot(fallback.x - x, fallback.y - y) + config_.unreachable_penalty;
}

}  // namespace dln::navstack
