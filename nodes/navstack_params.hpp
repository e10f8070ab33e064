// ROS parameters of navstack_node -> the core's config structs (private ~names; the
// defaults are the structs' own, see src/navstack).
#pragma once

#include <nav_msgs/OccupancyGrid.h>
#include <ros/ros.h>

#include <string>

#include "dln/navstack/costmap.hpp"
#include "dln/navstack/dwa.hpp"

namespace dln::nodes {

struct NavstackParams {
  std::string mode = "baseline";   // baseline (Nav. Stack) or expert (privileged)
  bool exact_sync = true;          // lockstep: wait for every input of a tick's stamp
  double tf_wait = 0.5;            // wall s to wait for map->odom at a stamp
  int costmap_publish_every = 10;  // ticks between navstack/costmap messages (0: never)
  std::string map_frame = "map";
  navstack::CostmapConfig costmap;
  navstack::DwaConfig baseline;
  navstack::DwaConfig expert = navstack::DwaConfig::expert();

  const navstack::DwaConfig& dwaFor(const std::string& m) const { return m == "expert" ? expert : baseline; }
};

inline void readDwa(ros::NodeHandle& nh, navstack::DwaConfig* c) {
  nh.param("sim_time", c->sim_time, c->sim_time);
  nh.param("v_samples", c->v_samples, c->v_samples);
  nh.param("w_samples", c->w_samples, c->w_samples);
  nh.param("path_weight", c->path_weight, c->path_weight);
  nh.param("goal_weight", c->goal_weight, c->goal_weight);
  nh.param("obstacle_weight", c->obstacle_weight, c->obstacle_weight);
  nh.param("social_weight", c->social_weight, c->social_weight);
  nh.param("speed_weight", c->speed_weight, c->speed_weight);
  nh.param("lookahead", c->lookahead, c->lookahead);
  nh.param("goal_tolerance", c->goal_tolerance, c->goal_tolerance);
  nh.param("max_v", c->max_v, c->max_v);
  nh.param("max_w", c->max_w, c->max_w);
  nh.param("person_reject_time", c->person_reject_time, c->person_reject_time);
  nh.param("person_radius", c->person_radius, c->person_radius);
  nh.param("person_margin", c->person_margin, c->person_margin);
  nh.param("predict_people", c->predict_people, c->predict_people);
  nh.param("progress_timeout", c->progress_timeout, c->progress_timeout);
  nh.param("social_patience", c->social_patience, c->social_patience);
  nh.param("social_relief", c->social_relief, c->social_relief);
  c->validate();
}

inline NavstackParams readNavstackParams(ros::NodeHandle& pnh) {
  NavstackParams p;
  pnh.param("mode", p.mode, p.mode);
  if (p.mode != "baseline" && p.mode != "expert") throw std::runtime_error("~mode must be baseline or expert");
  bool sim_time = false;
  ros::param::param("/use_sim_time", sim_time, false);
  p.exact_sync = sim_time;
  pnh.param("exact_sync", p.exact_sync, p.exact_sync);
  pnh.param("tf_wait", p.tf_wait, p.tf_wait);
  pnh.param("costmap_publish_every", p.costmap_publish_every, p.costmap_publish_every);
  pnh.param("map_frame", p.map_frame, p.map_frame);
  auto& c = p.costmap;
  pnh.param("costmap/window_size", c.window_width, c.window_width);
  c.window_height = c.window_width;
  pnh.param("costmap/obstacle_range", c.obstacle_range, c.obstacle_range);
  pnh.param("costmap/raytrace_range", c.raytrace_range, c.raytrace_range);
  pnh.param("costmap/lethal_radius", c.lethal_radius, c.lethal_radius);
  pnh.param("costmap/inflation_radius", c.inflation_radius, c.inflation_radius);
  pnh.param("costmap/cost_scaling", c.cost_scaling, c.cost_scaling);
  pnh.param("social/amplitude", c.social.amplitude, c.social.amplitude);
  pnh.param("social/sigma_side", c.social.sigma_side, c.social.sigma_side);
  pnh.param("social/sigma_rear", c.social.sigma_rear, c.social.sigma_rear);
  pnh.param("social/sigma_front", c.social.sigma_front, c.social.sigma_front);
  pnh.param("social/velocity_factor", c.social.velocity_factor, c.social.velocity_factor);
  c.validate();
  ros::NodeHandle base(pnh, "baseline"), exp(pnh, "expert");
  readDwa(base, &p.baseline);
  readDwa(exp, &p.expert);
  return p;
}

inline nav_msgs::OccupancyGrid costmapMessage(const navstack::LayeredCostmap& costmap, const ros::Time& stamp,
                                              const std::string& frame) {
  const planning::OccupancyGrid g = costmap.windowAsOccupancy();
  nav_msgs::OccupancyGrid msg;
  msg.header.stamp = stamp;
  msg.header.frame_id = frame;
  msg.info.resolution = static_cast<float>(g.resolution);
  msg.info.width = static_cast<uint32_t>(g.width);
  msg.info.height = static_cast<uint32_t>(g.height);
  msg.info.origin.position.x = g.origin_x;
  msg.info.origin.position.y = g.origin_y;
  msg.info.origin.orientation.w = 1.0;
  msg.data = g.data;
  return msg;
}

}  // namespace dln::nodes
