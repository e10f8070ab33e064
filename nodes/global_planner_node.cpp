// global_planner_node: the first level of the paper's hierarchy. Plans once per goal with
// Dijkstra on the static map, keeps the path, and for every odometry message publishes
// the down-sampled plan G (global_plan/sampled) and the Goal Controller's sub-goal
// (global_plan/subgoal), stamped like that odometry message so lockstep stays
// deterministic. Replans when the robot strays from the path, on a new goal or map, and
// on global_plan/replan.
#include <geometry_msgs/PoseStamped.h>
#include <nav_msgs/OccupancyGrid.h>
#include <nav_msgs/Odometry.h>
#include <nav_msgs/Path.h>
#include <ros/ros.h>
#include <std_srvs/Empty.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>
#include <tf2_geometry_msgs/tf2_geometry_msgs.h>

#include <cmath>
#include <memory>
#include <optional>

#include "deep_local_nav/PlannerStatus.h"
#include "dln/params/param_table.hpp"
#include "dln/planning/global_path.hpp"
#include "dln/robot_description.hpp"
#include "ros_conversions.hpp"
#include "ros_params.hpp"

namespace {

namespace pl = dln::planning;
using deep_local_nav::PlannerStatus;

struct Params {
  pl::CostGridConfig cost;
  pl::GlobalPlannerConfig planner;
  pl::SampledPlanConfig sampling;
  double replan_distance = 1.0;    // m from the path before replanning
  double goal_tolerance = dln::robot::kGoalTolerance;  // m (config/robot.yaml)
  double subgoal_lookahead = 2.0;  // m along the path (paper: GC's sub-goal)
  double tf_wait = 0.5;            // wall s to wait for map->odom at an odometry stamp
  std::string map_frame = "map";
};

Params readParams(ros::NodeHandle& pnh) {
  Params p;
  constexpr double inf = dln::params::ParamTable::kInf;
  dln::params::ParamTable t;
  t.add("robot_radius", &p.cost.robot_radius, "m, lethal around obstacles (the circumscribed radius)", 0.0, inf);
  t.add("inflation_band", &p.cost.inflation_band, "m beyond the radius over which the cost decays", 0.0, inf);
  t.add("cost_scaling", &p.cost.cost_scaling, "1/m, decay of the inflation cost", 0.0, inf);
  t.add("occupied_threshold", &p.cost.occupied_threshold, "map value (0-100) counted as an obstacle", 0, 100);
  t.add("unknown_is_obstacle", &p.cost.unknown_is_obstacle, "unknown cells (-1) are obstacles");
  t.add("neutral_cost", &p.planner.dijkstra.neutral_cost, "Dijkstra cost of a free step", 0);
  t.add("cost_factor", &p.planner.dijkstra.cost_factor, "Dijkstra weight of the inflation cost", 0);
  t.add("start_escape_radius", &p.planner.start_escape_radius, "m searched for a free start cell", 0.0, inf);
  t.add("num_waypoints", &p.sampling.num_points, "points of the down-sampled plan G", 1);
  t.add("waypoint_spacing", &p.sampling.min_spacing, "m, G's minimum spacing", 1e-6, inf);
  t.add("replan_distance", &p.replan_distance, "m from the path before re-planning", 1e-6, inf);
  t.add("goal_tolerance", &p.goal_tolerance, "m, GOAL_REACHED within this of the goal", 0.0, inf);
  t.add("subgoal_lookahead", &p.subgoal_lookahead, "m along the path: GC's sub-goal", 0.0, inf);
  t.add("tf_wait", &p.tf_wait, "wall s to wait for map->odom at an odometry stamp", 0.0, inf);
  t.add("map_frame", &p.map_frame, "the global frame");
  dln::nodes::loadNodeParams(pnh, t, "planner.yaml");
  return p;
}

geometry_msgs::PoseStamped poseAt(const pl::Point& p, double yaw, const std_msgs::Header& header) {
  geometry_msgs::PoseStamped ps;
  ps.header = header;
  ps.pose.position.x = p.x;
  ps.pose.position.y = p.y;
  ps.pose.orientation.z = std::sin(0.5 * yaw);
  ps.pose.orientation.w = std::cos(0.5 * yaw);
  return ps;
}

// Each pose faces the next one (the last keeps the previous heading).
nav_msgs::Path toPath(const std::vector<pl::Point>& points, const std_msgs::Header& header) {
  nav_msgs::Path path;
  path.header = header;
  double yaw = 0.0;
  for (size_t i = 0; i < points.size(); ++i) {
    if (i + 1 < points.size() && (points[i + 1].x != points[i].x || points[i + 1].y != points[i].y))
      yaw = std::atan2(points[i + 1].y - points[i].y, points[i + 1].x - points[i].x);
    path.poses.push_back(poseAt(points[i], yaw, header));
  }
  return path;
}

class GlobalPlannerNode {
 public:
  GlobalPlannerNode(ros::NodeHandle& nh, Params params)
      : params_(std::move(params)), dijkstra_(params_.planner.dijkstra), tf_listener_(tf_buffer_) {
    plan_pub_ = nh.advertise<nav_msgs::Path>("global_plan", 1, true);
    sampled_pub_ = nh.advertise<nav_msgs::Path>("global_plan/sampled", 10);
    subgoal_pub_ = nh.advertise<geometry_msgs::PoseStamped>("global_plan/subgoal", 10);
    status_pub_ = nh.advertise<PlannerStatus>("global_plan/status", 1, true);
    map_sub_ = nh.subscribe("map", 1, &GlobalPlannerNode::onMap, this);
    goal_sub_ = nh.subscribe("move_base_simple/goal", 1, &GlobalPlannerNode::onGoal, this);
    // a deep queue: with a controller that does not wait for G the sim ticks faster than the
    // planner answers, and a dropped odometry message is a tick without G
    odom_sub_ = nh.subscribe("odom", 200, &GlobalPlannerNode::onOdom, this, ros::TransportHints().tcpNoDelay());
    replan_srv_ = nh.advertiseService("global_plan/replan", &GlobalPlannerNode::onReplan, this);
    setStatus(PlannerStatus::IDLE, "");
  }

 private:
  void onMap(const nav_msgs::OccupancyGrid::ConstPtr& msg) {
    const pl::OccupancyGrid grid = dln::nodes::toPlanningGrid(*msg);
    try {
      costs_ = std::make_unique<pl::CostGrid>(grid, params_.cost);
      ROS_INFO("global_planner: map %dx%d at %.3f m", grid.width, grid.height, grid.resolution);
      if (goal_) need_plan_ = true;
    } catch (const std::exception& e) {
      ROS_ERROR("global_planner: bad map: %s", e.what());
    }
  }

  void onGoal(const geometry_msgs::PoseStamped::ConstPtr& msg) {
    geometry_msgs::PoseStamped goal = *msg;
    if (!goal.header.frame_id.empty() && goal.header.frame_id != params_.map_frame) {
      try {
        goal = tf_buffer_.transform(goal, params_.map_frame, ros::Duration(0));
      } catch (const std::exception& e) {
        failGoal(std::string("cannot express the goal in ") + params_.map_frame + ": " + e.what());
        return;
      }
    }
    goal_ = pl::Point{goal.pose.position.x, goal.pose.position.y};
    plans_ = 0;
    need_plan_ = true;
    failed_ = false;
    setStatus(PlannerStatus::PLANNING, "");
  }

  bool onReplan(std_srvs::Empty::Request&, std_srvs::Empty::Response&) {
    if (goal_) need_plan_ = true;
    return true;
  }

  // map -> odom at the odometry's own stamp (dln::nodes::transformAt).
  bool robotInMap(const nav_msgs::Odometry& odom, pl::Point* robot) {
    std::string error;
    geometry_msgs::TransformStamped t;
    if (!dln::nodes::transformAt(tf_buffer_, params_.map_frame, odom.header.frame_id, odom.header.stamp,
                                 params_.tf_wait, &t, &error)) {
      ROS_WARN_THROTTLE(2.0, "global_planner: no %s -> %s transform at %.3f: %s", params_.map_frame.c_str(),
                        odom.header.frame_id.c_str(), odom.header.stamp.toSec(), error.c_str());
      return false;
    }
    const auto& q = t.transform.rotation;
    const double yaw = dln::nodes::yawOf(q);
    const double ox = odom.pose.pose.position.x, oy = odom.pose.pose.position.y;
    robot->x = t.transform.translation.x + std::cos(yaw) * ox - std::sin(yaw) * oy;
    robot->y = t.transform.translation.y + std::sin(yaw) * ox + std::cos(yaw) * oy;
    return true;
  }

  void onOdom(const nav_msgs::Odometry::ConstPtr& odom) {
    if (!goal_ || failed_) return;
    if (!costs_) {
      ROS_WARN_THROTTLE(5.0, "global_planner: waiting for the map");
      return;
    }
    pl::Point robot;
    if (!robotInMap(*odom, &robot)) return;
    std_msgs::Header header;
    header.stamp = odom->header.stamp;
    header.frame_id = params_.map_frame;
    if (!need_plan_ && pl::distanceToPath(path_.points, robot) > params_.replan_distance) {
      ROS_INFO("global_planner: %.2f m off the path: replanning", pl::distanceToPath(path_.points, robot));
      need_plan_ = true;
    }
    if (need_plan_ && !plan(robot, header)) return;
    const pl::SampledPlan g = pl::samplePlan(path_.points, robot, hint_, params_.sampling);
    hint_ = g.closest_index;
    sampled_pub_.publish(toPath(g.points, header));
    const pl::Point sub = pl::subGoal(path_.points, g.closest_index, params_.subgoal_lookahead);
    subgoal_pub_.publish(poseAt(sub, std::atan2(sub.y - robot.y, sub.x - robot.x), header));
    const bool reached = std::hypot(goal_->x - robot.x, goal_->y - robot.y) < params_.goal_tolerance;
    if (reached && status_.state != PlannerStatus::GOAL_REACHED) setStatus(PlannerStatus::GOAL_REACHED, "");
  }

  bool plan(const pl::Point& robot, const std_msgs::Header& header) {
    need_plan_ = false;
    try {
      path_ = pl::planGlobalPath(*costs_, robot, *goal_, params_.planner, dijkstra_);
    } catch (const pl::PlanningError& e) {
      failGoal(e.what());
      return false;
    }
    ++plans_;
    hint_ = 0;
    if (path_.start_moved) ROS_WARN("global_planner: the robot is inside an obstacle's inflation; planned from the nearest free cell");
    plan_pub_.publish(toPath(path_.points, header));
    setStatus(PlannerStatus::FOLLOWING, "");
    return true;
  }

  void failGoal(const std::string& reason) {
    failed_ = true;
    path_ = {};
    ROS_ERROR("global_planner: goal failed: %s", reason.c_str());
    nav_msgs::Path empty;
    empty.header.frame_id = params_.map_frame;
    empty.header.stamp = ros::Time::now();
    plan_pub_.publish(empty);
    setStatus(PlannerStatus::FAILED, reason);
  }

  void setStatus(uint8_t state, const std::string& reason) {
    status_.header.stamp = ros::Time::now();
    status_.header.frame_id = params_.map_frame;
    status_.state = state;
    status_.reason = reason;
    status_.goal.x = goal_ ? goal_->x : 0.0;
    status_.goal.y = goal_ ? goal_->y : 0.0;
    status_.path_length = path_.points.empty() ? 0.0 : path_.length();
    status_.plans = plans_;
    status_pub_.publish(status_);
  }

  Params params_;
  pl::Dijkstra dijkstra_;
  tf2_ros::Buffer tf_buffer_;
  tf2_ros::TransformListener tf_listener_;
  std::unique_ptr<pl::CostGrid> costs_;
  std::optional<pl::Point> goal_;
  pl::GlobalPath path_;
  size_t hint_ = 0;
  bool need_plan_ = false;
  bool failed_ = false;
  uint32_t plans_ = 0;
  PlannerStatus status_;
  ros::Publisher plan_pub_, sampled_pub_, subgoal_pub_, status_pub_;
  ros::Subscriber map_sub_, goal_sub_, odom_sub_;
  ros::ServiceServer replan_srv_;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "global_planner");
  ros::NodeHandle nh, pnh("~");
  try {
    GlobalPlannerNode node(nh, readParams(pnh));
    ros::spin();
  } catch (const std::exception& e) {
    ROS_FATAL("global_planner: %s", e.what());
    return 1;
  }
  return 0;
}
