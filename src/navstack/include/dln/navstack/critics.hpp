// DwaPlanner's trajectory critics, in the manner of nav2's DWB critics: each cost term of
// dwa.hpp's score is one critic, prepared once per compute call and then asked to score
// every collision-free rollout. A critic returns its term already weighted, computed as the
// formula in dwa.hpp is written, so the planner's sum (CriticSet::score, in a fixed order) is
// the same double for the same inputs.
#pragma once

#include <array>
#include <cmath>
#include <vector>

#include "dln/navstack/costmap.hpp"
#include "dln/navstack/dwa_config.hpp"
#include "dln/navstack/rollout.hpp"
#include "dln/navstack/social.hpp"
#include "dln/navstack/types.hpp"
#include "dln/navstack/wavefront.hpp"

namespace dln::navstack {

// What the critics see of one compute call.
struct CriticContext {
  const LayeredCostmap* costmap = nullptr;
  const WavefrontFields* fields = nullptr;      // P and G, built for this call
  const std::vector<Person>* people = nullptr;  // the people the social term scores
  Pose2 robot;
  planning::Point local_goal;
  double forward_point = 0.0;  // m: forward_point_distance, faded out near the goal
  double reach = 0.0;          // m: the farthest a rollout's end can be from the robot
  double social_weight = 0.0;  // 1/s: the current one (social patience)
  int steps = 1;               // of the full horizon
  double dt = 0.1;             // s per step
};

class TrajectoryCritic {
 public:
  virtual ~TrajectoryCritic() = default;
  virtual const char* name() const = 0;
  double weight() const { return weight_; }
  // Once per compute call, before any score().
  virtual void prepare(const CriticContext& context) = 0;
  // The weighted cost term of a collision-free rollout (lower is better).
  virtual double score(const Rollout& rollout) const = 0;
  // False rejects the rollout, as a collision does.
  virtual bool admits(const Rollout&) const { return true; }

 protected:
  explicit TrajectoryCritic(double weight) : weight_(weight) {}
  double weight_;
};

// path_weight * P(end): path distance of the rollout's end, m.
class PathCritic final : public TrajectoryCritic {
 public:
  explicit PathCritic(const DwaConfig& config) : TrajectoryCritic(config.path_weight) {}
  const char* name() const override { return "path"; }
  void prepare(const CriticContext& context) override;
  double score(const Rollout& rollout) const override;

 private:
  const WavefrontFields* fields_ = nullptr;
  planning::Point local_goal_;
};

// goal_weight * G(end + f * heading): goal cost-to-go at the forward point, m.
class GoalCritic final : public TrajectoryCritic {
 public:
  explicit GoalCritic(const DwaConfig& config)
      : TrajectoryCritic(config.goal_weight), unreachable_penalty_(config.unreachable_penalty) {}
  const char* name() const override { return "goal"; }
  void prepare(const CriticContext& context) override;
  double score(const Rollout& rollout) const override;

 private:
  double unreachable_penalty_;
  const WavefrontFields* fields_ = nullptr;
  double forward_point_ = 0.0;
};

// obstacle_weight * max_k inflation_k / 252.
class ObstacleCritic final : public TrajectoryCritic {
 public:
  explicit ObstacleCritic(const DwaConfig& config) : TrajectoryCritic(config.obstacle_weight) {}
  const char* name() const override { return "obstacle"; }
  void prepare(const CriticContext& context) override { costmap_ = context.costmap; }
  double score(const Rollout& rollout) const override;

 private:
  const LayeredCostmap* costmap_ = nullptr;
};

// social_weight * sum_k social_k / A * sim_step, scaled to the full horizon for a rollout cut
// at max_rollout_rotation: at each pose the largest proxemic cost over the people near enough
// to matter (snapshot, or predicted with constant velocity in the predicting mode). In the
// predicting mode it also rejects a rollout coming too close to a predicted person (see
// dwa.hpp).
class SocialCritic final : public TrajectoryCritic {
 public:
  explicit SocialCritic(const DwaConfig& config) : TrajectoryCritic(config.social_weight), config_(config) {}
  const char* name() const override { return "social"; }
  void prepare(const CriticContext& context) override;
  double score(const Rollout& rollout) const override;
  bool admits(const Rollout& rollout) const override;

 private:
  DwaConfig config_;
  const ProxemicModel* model_ = nullptr;
  double social_weight_ = 0.0;  // this call's (weight_ x social_relief while relieved)
  double inv_amp_ = 1.0;
  double dt_ = 0.1;
  int steps_ = 1;
  int per_person_ = 1;        // prepared poses per person: steps_ (predicting) or 1
  int reject_steps_ = 0;      // the clearance applies to poses 1 .. reject_steps_
  bool any_clearance_ = false;
  std::vector<double> threshold2_;                // per active person: rejection distance^2
  std::vector<ProxemicModel::Prepared> prepared_;  // active person a at step k: [a * per_person_ + k - 1]
};

// speed_weight * (max_v - v) / max_v.
class SpeedCritic final : public TrajectoryCritic {
 public:
  explicit SpeedCritic(const DwaConfig& config) : TrajectoryCritic(config.speed_weight), max_v_(config.max_v) {}
  const char* name() const override { return "speed"; }
  void prepare(const CriticContext&) override {}
  double score(const Rollout& rollout) const override { return weight_ * (max_v_ - rollout.v) / max_v_; }

 private:
  double max_v_;
};

// twirling_weight * |w| / max_w (dwa_local_planner's twirling cost).
class TwirlingCritic final : public TrajectoryCritic {
 public:
  explicit TwirlingCritic(const DwaConfig& config)
      : TrajectoryCritic(config.twirling_weight), max_w_(config.max_w) {}
  const char* name() const override { return "twirling"; }
  void prepare(const CriticContext&) override {}
  double score(const Rollout& rollout) const override { return weight_ * std::abs(rollout.w) / max_w_; }

 private:
  double max_w_;
};

// The six critics in their summation order: path, goal, obstacle, social, speed, twirling.
class CriticSet {
 public:
  static constexpr size_t kCount = 6;
  explicit CriticSet(const DwaConfig& config)
      : path_(config), goal_(config), obstacle_(config), social_(config), speed_(config), twirling_(config) {}
  std::array<TrajectoryCritic*, kCount> critics() {
    return {&path_, &goal_, &obstacle_, &social_, &speed_, &twirling_};
  }
  std::array<const TrajectoryCritic*, kCount> critics() const {
    return {&path_, &goal_, &obstacle_, &social_, &speed_, &twirling_};
  }
  void prepare(const CriticContext& context) {
    for (TrajectoryCritic* critic : critics()) critic->prepare(context);
  }
  // The per-rollout calls name the members (final classes: direct calls, no virtual dispatch
  // in the planner's inner loop).
  bool admits(const Rollout& r) const {
    return path_.admits(r) && goal_.admits(r) && obstacle_.admits(r) && social_.admits(r) && speed_.admits(r) &&
           twirling_.admits(r);
  }
  // The sum of the terms, left to right in the fixed order.
  double score(const Rollout& r) const {
    double sum = path_.score(r);
    sum += goal_.score(r);
    sum += obstacle_.score(r);
    sum += social_.score(r);
    sum += speed_.score(r);
    sum += twirling_.score(r);
    return sum;
  }

 private:
  PathCritic path_;
  GoalCritic goal_;
  ObstacleCritic obstacle_;
  SocialCritic social_;
  SpeedCritic speed_;
  TwirlingCritic twirling_;
};

}  // namespace dln::navstack
