// Message <-> core-type conversions shared by the nodes.
#pragma once

#include <geometry_msgs/Quaternion.h>
#include <geometry_msgs/TransformStamped.h>
#include <nav_msgs/OccupancyGrid.h>
#include <ros/ros.h>
#include <tf2_ros/buffer.h>

#include <cmath>
#include <string>

#include "dln/planning/cost_grid.hpp"

namespace dln::nodes {

inline planning::OccupancyGrid toPlanningGrid(const nav_msgs::OccupancyGrid& msg) {
  planning::OccupancyGrid grid;
  grid.width = static_cast<int>(msg.info.width);
  grid.height = static_cast<int>(msg.info.height);
  grid.resolution = msg.info.resolution;
  grid.origin_x = msg.info.origin.position.x;
  grid.origin_y = msg.info.origin.position.y;
  grid.data = msg.data;
  return grid;
}

inline double yawOf(const geometry_msgs::Quaternion& q) {
  return std::atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z));
}

// target <- source at exactly `stamp`, waiting up to `wait_s` wall seconds for it: in
// lockstep the sim publishes that tick's tf at the same time as the odometry, and an older
// transform would make runs irreproducible. The wall clock, because in lockstep the ROS
// clock stands still until the controller answers.
inline bool transformAt(const tf2_ros::Buffer& buffer, const std::string& target, const std::string& source,
                        const ros::Time& stamp, double wait_s, geometry_msgs::TransformStamped* out,
                        std::string* error = nullptr) {
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(wait_s);
  while (!buffer.canTransform(target, source, stamp, error)) {
    if (ros::WallTime::now() > deadline || !ros::ok()) return false;
    // 50 us: map -> odom usually lands within that (the tf listener's thread inserts it while
    // this callback runs); a 0.5 ms poll delayed G by >= 0.5 ms on about half the ticks
    ros::WallDuration(0.00005).sleep();
  }
  *out = buffer.lookupTransform(target, source, stamp);
  return true;
}

}  // namespace dln::nodes
