// Message <-> core-type conversions shared by the nodes.
#pragma once

#include <geometry_msgs/Quaternion.h>
#include <nav_msgs/OccupancyGrid.h>

#include <cmath>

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

}  // namespace dln::nodes
