#include "dln/navstack/critics.hpp"

#include <algorithm>
#include <cmath>

namespace dln::navstack {

void PathCritic::prepare(const CriticContext& context) {
  fields_ = context.fields;
  local_goal_ = context.local_goal;
}

double PathCritic::score(const Rollout& rollout) const {
  const RolloutPose& e = rollout.end();
  const double pdist = fields_->pathReady() ? fields_->pathValue(e.x, e.y, local_goal_)
                                            : std::hypot(local_goal_.x - e.x, local_goal_.y - e.y);
  return weight_ * pdist;
}

void GoalCritic::prepare(const CriticContext& context) {
  fields_ = context.fields;
  forward_point_ = context.forward_point;
}

double GoalCritic::score(const Rollout& rollout) const {
  const RolloutPose& e = rollout.end();
  const double fx = e.x + forward_point_ * e.c, fy = e.y + forward_point_ * e.s;
  const planning::Point& seed = fields_->goalSeed();
  const double gdist = fields_->goalReady() ? fields_->goalValue(fx, fy, seed)
                                            : std::hypot(seed.x - fx, seed.y - fy) + unreachable_penalty_;
  return weight_ * gdist;
}

double ObstacleCritic::score(const Rollout& rollout) const {
  int max_cost = 0;
  for (const RolloutPose& p : rollout.poses) max_cost = std::max<int>(max_cost, costmap_->inflationAt(p.cell));
  return weight_ * max_cost / 252.0;
}

// The people near enough to reach a rollout (culled by distance), each prepared once
// (snapshot) or per step (predicting), and the rejection distance of the predicting mode's
// clearance: if a person is already closer than that, closer than now minus 5 cm.
void SocialCritic::prepare(const CriticContext& context) {
  model_ = &context.costmap->proxemic();
  social_weight_ = context.social_weight;
  inv_amp_ = 1.0 / model_->config().amplitude;
  dt_ = context.dt;
  steps_ = context.steps;
  const bool predict = config_.predict_people;
  per_person_ = predict ? steps_ : 1;
  reject_steps_ = config_.person_reject_time > 0.0 ? static_cast<int>(std::lround(config_.person_reject_time / dt_))
                                                   : steps_;
  const double horizon = steps_ * dt_;
  const double thr = config_.circumscribed_radius + config_.person_radius + config_.person_margin;
  const Pose2& robot = context.robot;
  threshold2_.clear();
  prepared_.clear();
  any_clearance_ = false;
  for (const Person& p : *context.people) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.vx) || !std::isfinite(p.vy)) continue;
    const double speed = std::hypot(p.vx, p.vy);
    const double d0 = std::hypot(p.x - robot.x, p.y - robot.y);
    const double travel = predict ? speed * horizon : 0.0;
    if (d0 > context.reach + travel + std::max(predict ? thr : 0.0, model_->supportRadius(speed)) + 0.1) continue;
    const double t_eff = predict ? std::min(thr, std::max(0.0, d0 - 0.05)) : 0.0;
    threshold2_.push_back(t_eff * t_eff);
    any_clearance_ = any_clearance_ || t_eff * t_eff > 0.0;
    for (int k = 0; k < per_person_; ++k) prepared_.push_back(model_->prepare(p, predict ? (k + 1) * dt_ : 0.0));
  }
}

bool SocialCritic::admits(const Rollout& rollout) const {
  if (!any_clearance_) return true;  // no rejection distance > 0: nothing can be closer
  const int n = std::min(rollout.steps(), reject_steps_);
  const bool predict = config_.predict_people;
  for (int k = 1; k <= n; ++k) {
    const RolloutPose& pose = rollout.poses[static_cast<size_t>(k - 1)];
    const size_t kk = predict ? static_cast<size_t>(k - 1) : 0;
    for (size_t a = 0; a < threshold2_.size(); ++a) {
      const ProxemicModel::Prepared& pp = prepared_[a * per_person_ + kk];
      const double dx = pose.x - pp.x, dy = pose.y - pp.y;
      if (dx * dx + dy * dy < threshold2_[a]) return false;
    }
  }
  return true;
}

double SocialCritic::score(const Rollout& rollout) const {
  const bool predict = config_.predict_people;
  const size_t people = threshold2_.size();
  double social = 0.0;
  for (int k = 1; people > 0 && k <= rollout.steps(); ++k) {
    const RolloutPose& pose = rollout.poses[static_cast<size_t>(k - 1)];
    const size_t kk = predict ? static_cast<size_t>(k - 1) : 0;
    double sc = 0.0;
    for (size_t a = 0; a < people; ++a) sc = std::max(sc, model_->eval(prepared_[a * per_person_ + kk], pose.x, pose.y));
    social += sc;
  }
  return social_weight_ * social * inv_amp_ * dt_ * steps_ / rollout.steps();
}

}  // namespace dln::navstack
