// map_server_node: loads a map_server-format YAML + image and publishes the latched
// `map` (nav_msgs/OccupancyGrid) and `map_metadata`, and serves `static_map`.
//   map_server_node _map:=worlds/maps/foyer.yaml     (or the YAML path as first argument)
#include <nav_msgs/GetMap.h>
#include <nav_msgs/MapMetaData.h>
#include <nav_msgs/OccupancyGrid.h>
#include <ros/ros.h>

#include "dln/scenario/scenario.hpp"

int main(int argc, char** argv) {
  ros::init(argc, argv, "map_server");
  ros::NodeHandle nh, pnh("~");
  std::string yaml_path, frame_id;
  pnh.param<std::string>("frame_id", frame_id, "map");
  if (!pnh.getParam("map", yaml_path)) {
    if (argc > 1 && argv[1][0] != '_') yaml_path = argv[1];
  }
  if (yaml_path.empty()) {
    ROS_FATAL("map_server: no map given: set ~map (map YAML path) or pass it as the first argument");
    return 1;
  }
  nav_msgs::OccupancyGrid grid;
  try {
    const dln::scenario::OccupancyMap map = dln::scenario::loadMap(yaml_path);
    grid.header.frame_id = frame_id;
    grid.info.resolution = static_cast<float>(map.resolution);
    grid.info.width = static_cast<uint32_t>(map.width);
    grid.info.height = static_cast<uint32_t>(map.height);
    grid.info.origin.position.x = map.origin_x;
    grid.info.origin.position.y = map.origin_y;
    grid.info.origin.orientation.w = 1.0;
    grid.data.assign(map.data.begin(), map.data.end());
  } catch (const std::exception& e) {
    ROS_FATAL("map_server: %s", e.what());
    return 1;
  }
  // Stamp with the current (possibly simulated) time once it is known.
  ros::Time stamp = ros::Time::now();
  grid.header.stamp = stamp;
  grid.info.map_load_time = stamp;
  ros::Publisher map_pub = nh.advertise<nav_msgs::OccupancyGrid>("map", 1, true);
  ros::Publisher meta_pub = nh.advertise<nav_msgs::MapMetaData>("map_metadata", 1, true);
  map_pub.publish(grid);
  meta_pub.publish(grid.info);
  ros::ServiceServer srv = nh.advertiseService<nav_msgs::GetMap::Request, nav_msgs::GetMap::Response>(
      "static_map", [&grid](nav_msgs::GetMap::Request&, nav_msgs::GetMap::Response& res) {
        res.map = grid;
        return true;
      });
  ROS_INFO("map_server: %s: %ux%u cells at %.3f m", yaml_path.c_str(), grid.info.width, grid.info.height,
           grid.info.resolution);
  ros::spin();
  return 0;
}
