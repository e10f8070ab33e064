// navstack_node: the classical "Nav. Stack" baseline (layered costmap with a social
// layer + DWA), and, with ~mode:=expert, the privileged expert that stands in for the
// paper's tele-operator (true people from sim/state, a longer horizon, a higher social
// weight with patience; DwaConfig::expert()).
//
// One command per control tick: when G (global_plan/sampled), odom and scan of the same
// stamp are in (and, with ~exact_sync, tracked_persons or sim/state of it too), it
// updates the costmap, runs DWA toward G and publishes cmd_vel. While the planner has
// no path (IDLE/FAILED) it answers each scan with a zero command so lockstep goes on.
// ~mode is read again at every new goal, so one node serves expert and baseline episodes.
// With ~publish_stamped each answer also goes to cmd_vel/stamped with the tick's stamp, so
// that dagger_mux_node can pair it with a learner's answer to the same tick.
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/Twist.h>
#include <geometry_msgs/TwistStamped.h>
#include <nav_msgs/OccupancyGrid.h>
#include <nav_msgs/Odometry.h>
#include <nav_msgs/Path.h>
#include <ros/ros.h>
#include <sensor_msgs/LaserScan.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include <cmath>
#include <map>
#include <memory>

#include "deep_local_nav/NavstackRecovery.h"
#include "deep_local_nav/PlannerStatus.h"
#include "deep_local_nav/SimState.h"
#include "deep_local_nav/TrackedPersons.h"
#include "navstack_params.hpp"
#include "ros_conversions.hpp"

namespace {

namespace ns = dln::navstack;
using deep_local_nav::PlannerStatus;

using dln::nodes::yawOf;

ns::Pose2 compose(const ns::Pose2& a, const ns::Pose2& b) {
  const double c = std::cos(a.yaw), s = std::sin(a.yaw);
  return {a.x + c * b.x - s * b.y, a.y + s * b.x + c * b.y, std::remainder(a.yaw + b.yaw, 2.0 * M_PI)};
}

struct Tick {
  sensor_msgs::LaserScan::ConstPtr scan;
  nav_msgs::Odometry::ConstPtr odom;
  nav_msgs::Path::ConstPtr plan;
  deep_local_nav::TrackedPersons::ConstPtr tracked;
  deep_local_nav::SimState::ConstPtr state;
  bool answered = false;
};

class NavstackNode {
 public:
  NavstackNode(ros::NodeHandle& nh, ros::NodeHandle& pnh) : nh_(nh), pnh_(pnh), tf_listener_(tf_buffer_) {
    params_ = dln::nodes::readNavstackParams(pnh_);
    dwa_ = std::make_unique<ns::DwaPlanner>(params_.dwaFor(params_.mode));
    cmd_pub_ = nh.advertise<geometry_msgs::Twist>("cmd_vel", 10);
    if (params_.publish_stamped) stamped_pub_ = nh.advertise<geometry_msgs::TwistStamped>("cmd_vel/stamped", 10);
    traj_pub_ = nh.advertise<nav_msgs::Path>("navstack/trajectory", 10);
    costmap_pub_ = nh.advertise<nav_msgs::OccupancyGrid>("navstack/costmap", 1);
    recovery_pub_ = nh.advertise<deep_local_nav::NavstackRecovery>("navstack/recovery", 10);
    map_sub_ = nh.subscribe("map", 1, &NavstackNode::onMap, this);
    goal_sub_ = nh.subscribe("move_base_simple/goal", 1, &NavstackNode::onGoal, this);
    status_sub_ = nh.subscribe("global_plan/status", 10, &NavstackNode::onStatus, this, ros::TransportHints().tcpNoDelay());
    const auto hints = ros::TransportHints().tcpNoDelay();
    scan_sub_ = nh.subscribe("scan", 10, &NavstackNode::onScan, this, hints);
    odom_sub_ = nh.subscribe("odom", 10, &NavstackNode::onOdom, this, hints);
    plan_sub_ = nh.subscribe("global_plan/sampled", 10, &NavstackNode::onPlan, this, hints);
    path_sub_ = nh.subscribe("global_plan", 1, &NavstackNode::onPath, this, hints);
    tracked_sub_ = nh.subscribe("tracked_persons", 10, &NavstackNode::onTracked, this, hints);
    state_sub_ = nh.subscribe("sim/state", 10, &NavstackNode::onState, this, hints);
    ROS_INFO("navstack: mode %s", params_.mode.c_str());
  }

 private:
  bool expert() const { return params_.mode == "expert"; }

  void onMap(const nav_msgs::OccupancyGrid::ConstPtr& msg) {
    const dln::planning::OccupancyGrid grid = dln::nodes::toPlanningGrid(*msg);
    try {
      costmap_ = std::make_unique<ns::LayeredCostmap>(params_.costmap, grid);
    } catch (const std::exception& e) {
      ROS_ERROR("navstack: bad map: %s", e.what());
    }
  }

  void onGoal(const geometry_msgs::PoseStamped::ConstPtr&) {
    // A new goal is a new episode: re-read the mode and forget what the last one saw.
    std::string mode = params_.mode;
    pnh_.getParam("mode", mode);
    if (mode != "expert" && mode != "baseline") {
      ROS_ERROR("navstack: ~mode must be expert or baseline, not '%s'; keeping %s", mode.c_str(), params_.mode.c_str());
    } else if (mode != params_.mode) {
      params_.mode = mode;
      ROS_INFO("navstack: mode %s", mode.c_str());
    }
    dwa_ = std::make_unique<ns::DwaPlanner>(params_.dwaFor(params_.mode));
    recoveries_ = 0;
    if (costmap_) costmap_->reset();
    ticks_.clear();
  }

  void onStatus(const PlannerStatus::ConstPtr& msg) {
    planner_state_ = msg->state;
    if (!plannerIdle()) return;
    for (const auto& entry : ticks_) tryAnswer(entry.first);  // ticks that waited for a G that will not come
  }

  // No path and none coming: the planner has no goal or failed on it.
  bool plannerIdle() const { return planner_state_ == PlannerStatus::IDLE || planner_state_ == PlannerStatus::FAILED; }
  // DWA follows the full global plan. G(t)'s poses carry the stamp of the plan the planner
  // used at t; with ~exact_sync the tick waits until that very plan is in (after a replan
  // the two topics race, and the old plan often holds G's first point too), so every run
  // sees the same plan at the same tick. Without a pose stamp (another planner), or free
  // running, a plan holding G's first point will do.
  void onPath(const nav_msgs::Path::ConstPtr& m) {
    path_stamp_ = m->header.stamp;
    path_.clear();
    for (const auto& pose : m->poses) path_.push_back({pose.pose.position.x, pose.pose.position.y});
    for (const auto& entry : ticks_) tryAnswer(entry.first);
  }

  bool pathHolds(const geometry_msgs::Point& p) const {
    for (const auto& q : path_)
      if (q.x == p.x && q.y == p.y) return true;
    return false;
  }

  bool pathFor(const nav_msgs::Path& g) const {
    if (g.poses.empty()) return false;
    const ros::Time& planned = g.poses.front().header.stamp;
    if (params_.exact_sync && !planned.isZero()) return path_stamp_ == planned;
    return pathHolds(g.poses.front().pose.position);
  }

  void onScan(const sensor_msgs::LaserScan::ConstPtr& m) { tick(m->header.stamp).scan = m; tryAnswer(m->header.stamp); }
  void onOdom(const nav_msgs::Odometry::ConstPtr& m) { tick(m->header.stamp).odom = m; tryAnswer(m->header.stamp); }
  void onPlan(const nav_msgs::Path::ConstPtr& m) { tick(m->header.stamp).plan = m; tryAnswer(m->header.stamp); }
  void onTracked(const deep_local_nav::TrackedPersons::ConstPtr& m) {
    latest_tracked_ = m;
    tick(m->header.stamp).tracked = m;
    tryAnswer(m->header.stamp);
  }
  void onState(const deep_local_nav::SimState::ConstPtr& m) {
    latest_state_ = m;
    tick(m->header.stamp).state = m;
    tryAnswer(m->header.stamp);
  }

  Tick& tick(const ros::Time& stamp) {
    while (ticks_.size() > 32) ticks_.erase(ticks_.begin());  // inputs that never completed
    return ticks_[stamp];
  }

  void tryAnswer(const ros::Time& stamp) {
    Tick& t = ticks_[stamp];
    if (t.answered || !t.scan || !t.odom) return;
    if (!t.plan) {
      if (!plannerIdle()) return;  // G of this stamp is on its way
      t.answered = true;
      publishStop(stamp);
      return;
    }
    if (params_.exact_sync && (expert() ? !t.state : !t.tracked)) return;
    if (!pathFor(*t.plan)) return;
    t.answered = true;
    computeAndPublish(t, stamp);
  }

  void publishRecovery(const ns::Command& cmd, const ros::Time& stamp) {
    deep_local_nav::NavstackRecovery msg;
    msg.header.stamp = stamp;
    msg.header.frame_id = params_.map_frame;
    msg.behaviour = cmd.recovery_behaviour;
    msg.reason = cmd.recovery_reason;
    msg.count = ++recoveries_;
    recovery_pub_.publish(msg);
    ROS_INFO("navstack: recovery %u at %.1f s: %s%s%s", msg.count, stamp.toSec(), msg.behaviour.c_str(),
             msg.reason.empty() ? "" : " (", msg.reason.empty() ? "" : (msg.reason + ")").c_str());
  }

  void publishStop(const ros::Time& stamp) { publishCommand(geometry_msgs::Twist(), stamp); }

  void publishCommand(const geometry_msgs::Twist& twist, const ros::Time& stamp) {
    cmd_pub_.publish(twist);
    if (!params_.publish_stamped) return;
    geometry_msgs::TwistStamped stamped;
    stamped.header.stamp = stamp;
    stamped.header.frame_id = "base_link";
    stamped.twist = twist;
    stamped_pub_.publish(stamped);
  }

  bool mapToOdom(const ros::Time& stamp, const std::string& odom_frame, ns::Pose2* out) {
    geometry_msgs::TransformStamped t;
    if (!dln::nodes::transformAt(tf_buffer_, params_.map_frame, odom_frame, stamp, params_.tf_wait, &t)) return false;
    *out = {t.transform.translation.x, t.transform.translation.y, yawOf(t.transform.rotation)};
    return true;
  }

  bool laserOffset(const std::string& base, const std::string& laser) {
    if (have_laser_offset_) return true;
    if (!tf_buffer_.canTransform(base, laser, ros::Time(0))) return false;
    const auto t = tf_buffer_.lookupTransform(base, laser, ros::Time(0));
    laser_offset_ = {t.transform.translation.x, t.transform.translation.y, yawOf(t.transform.rotation)};
    have_laser_offset_ = true;
    return true;
  }

  void computeAndPublish(const Tick& t, const ros::Time& stamp) {
    if (!costmap_) {
      ROS_WARN_THROTTLE(5.0, "navstack: no map yet; stopping");
      return publishStop(stamp);
    }
    ns::Pose2 map_odom;
    if (!mapToOdom(stamp, t.odom->header.frame_id, &map_odom) ||
        !laserOffset(t.odom->child_frame_id, t.scan->header.frame_id)) {
      ROS_WARN_THROTTLE(2.0, "navstack: no tf for %s at %.3f; stopping", t.odom->header.frame_id.c_str(), stamp.toSec());
      return publishStop(stamp);
    }
    const auto& op = t.odom->pose.pose;
    const ns::Pose2 robot = compose(map_odom, {op.position.x, op.position.y, yawOf(op.orientation)});
    const ns::Pose2 laser = compose(robot, laser_offset_);
    ns::LaserScan scan;
    scan.angle_min = t.scan->angle_min;
    scan.angle_increment = t.scan->angle_increment;
    scan.range_min = t.scan->range_min;
    scan.range_max = t.scan->range_max;
    scan.ranges = t.scan->ranges;
    std::vector<ns::Person> people;
    if (expert()) {
      const auto state = t.state ? t.state : latest_state_;
      if (state)
        for (const auto& p : state->persons)
          people.push_back({p.pose.position.x, p.pose.position.y, p.twist.linear.x, p.twist.linear.y});
    } else {
      const auto tracked = t.tracked ? t.tracked : latest_tracked_;
      if (tracked) {
        const double c = std::cos(map_odom.yaw), s = std::sin(map_odom.yaw);
        for (const auto& p : tracked->persons) {
          const double x = p.pose.position.x, y = p.pose.position.y;
          const double vx = p.twist.linear.x, vy = p.twist.linear.y;
          people.push_back({map_odom.x + c * x - s * y, map_odom.y + s * x + c * y, c * vx - s * vy, s * vx + c * vy});
        }
      }
    }
    costmap_->update(robot, laser, scan, people);
    const ns::Command cmd = dwa_->compute(robot, t.odom->twist.twist.linear.x, t.odom->twist.twist.angular.z, path_,
                                          *costmap_, people);
    geometry_msgs::Twist twist;
    twist.linear.x = cmd.v;
    twist.angular.z = cmd.w;
    publishCommand(twist, stamp);
    if (cmd.recovery_behaviour) publishRecovery(cmd, stamp);
    if (cmd.clear_marks) costmap_->reset();  // the next scan marks again what is still there
    if (traj_pub_.getNumSubscribers() > 0) {
      nav_msgs::Path path;
      path.header.stamp = stamp;
      path.header.frame_id = params_.map_frame;
      for (const auto& p : cmd.trajectory) {
        geometry_msgs::PoseStamped ps;
        ps.header = path.header;
        ps.pose.position.x = p.x;
        ps.pose.position.y = p.y;
        ps.pose.orientation.z = std::sin(0.5 * p.yaw);
        ps.pose.orientation.w = std::cos(0.5 * p.yaw);
        path.poses.push_back(ps);
      }
      traj_pub_.publish(path);
    }
    if (params_.costmap_publish_every > 0 && ++ticks_since_costmap_ >= params_.costmap_publish_every &&
        costmap_pub_.getNumSubscribers() > 0) {
      ticks_since_costmap_ = 0;
      costmap_pub_.publish(dln::nodes::costmapMessage(*costmap_, stamp, params_.map_frame));
    }
  }

  ros::NodeHandle nh_, pnh_;
  dln::nodes::NavstackParams params_;
  tf2_ros::Buffer tf_buffer_;
  tf2_ros::TransformListener tf_listener_;
  std::unique_ptr<ns::LayeredCostmap> costmap_;
  std::unique_ptr<ns::DwaPlanner> dwa_;
  std::map<ros::Time, Tick> ticks_;
  std::vector<dln::planning::Point> path_;
  ros::Time path_stamp_;
  deep_local_nav::TrackedPersons::ConstPtr latest_tracked_;
  deep_local_nav::SimState::ConstPtr latest_state_;
  uint8_t planner_state_ = PlannerStatus::IDLE;
  ns::Pose2 laser_offset_;
  bool have_laser_offset_ = false;
  int ticks_since_costmap_ = 0;
  uint32_t recoveries_ = 0;  // since the goal
  ros::Publisher cmd_pub_, stamped_pub_, traj_pub_, costmap_pub_, recovery_pub_;
  ros::Subscriber map_sub_, goal_sub_, status_sub_, scan_sub_, odom_sub_, plan_sub_, path_sub_, tracked_sub_,
      state_sub_;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "navstack");
  ros::NodeHandle nh, pnh("~");
  try {
    NavstackNode node(nh, pnh);
    ros::spin();
  } catch (const std::exception& e) {
    ROS_FATAL("navstack: %s", e.what());
    return 1;
  }
  return 0;
}
