// ROS parameters of navstack_node -> the core's config structs (private ~names; the
// defaults are the structs' own, see src/navstack).
#pragma once

#include <nav_msgs/OccupancyGrid.h>
#include <ros/ros.h>

#include <string>

#include "dln/navstack/costmap.hpp"
#include "dln/navstack/dwa.hpp"
#include "dln/params/param_table.hpp"
#include "ros_params.hpp"

namespace dln::nodes {

struct NavstackParams {
  std::string mode = "baseline";   // baseline (Nav. Stack) or expert (privileged)
  bool exact_sync = true;          // lockstep: wait for every input of a tick's stamp
  double tf_wait = 0.5;            // wall s to wait for map->odom at a stamp
  int costmap_publish_every = 10;  // ticks between navstack/costmap messages (0: never)
  bool publish_stamped = false;    // also publish cmd_vel/stamped (the tick's stamp), for dagger_mux_node
  std::string map_frame = "map";
  navstack::CostmapConfig costmap;
  navstack::DwaConfig baseline;
  navstack::DwaConfig expert = navstack::DwaConfig::expert();

  const navstack::DwaConfig& dwaFor(const std::string& m) const { return m == "expert" ? expert : baseline; }
};

// The DWA parameters a parameter file or ROS parameter may set, under `prefix` ("baseline/",
// "expert/").
inline void addDwaParams(params::ParamTable& t, const std::string& prefix, navstack::DwaConfig* c) {
  constexpr double inf = params::ParamTable::kInf;
  auto n = [&](const char* name) { return prefix + name; };
  t.add(n("sim_time"), &c->sim_time, "s, roll-out horizon", 1e-6, inf);
  t.add(n("v_samples"), &c->v_samples, "linear velocity samples", 1);
  t.add(n("w_samples"), &c->w_samples, "angular velocity samples", 1);
  t.add(n("path_weight"), &c->path_weight, "1/m, distance to the path", 0.0, inf);
  t.add(n("goal_weight"), &c->goal_weight, "1/m, cost-to-go to the local goal", 0.0, inf);
  t.add(n("obstacle_weight"), &c->obstacle_weight, "x inflation cost / 252", 0.0, inf);
  t.add(n("social_weight"), &c->social_weight, "1/s, proxemic cost", 0.0, inf);
  t.add(n("speed_weight"), &c->speed_weight, "x (max_v - v) / max_v", 0.0, inf);
  t.add(n("lookahead"), &c->lookahead, "m along the path: the local goal", 1e-6, inf);
  t.add(n("goal_stop_distance"), &c->goal_stop_distance, "m: (0, 0) this close to the path's end", 1e-6, inf);
  t.add(n("max_linear_speed"), &c->max_v, "m/s, sampled |v| limit (default: config/robot.yaml's)", 0.0, inf);
  t.add(n("max_angular_speed"), &c->max_w, "rad/s, sampled |w| limit (default: config/robot.yaml's)", 0.0, inf);
  t.add(n("person_reject_time"), &c->person_reject_time, "s, predicting mode: hard clearance horizon", 0.0, inf);
  t.add(n("person_radius"), &c->person_radius, "m, predicting mode", 0.0, inf);
  t.add(n("person_margin"), &c->person_margin, "m, predicting mode", 0.0, inf);
  t.add(n("predict_people"), &c->predict_people, "constant-velocity prediction of people");
  t.add(n("progress_timeout"), &c->progress_timeout, "s without progress -> re-plan + recovery (0: never)", 0.0, inf);
  t.add(n("social_patience"), &c->social_patience, "s without progress before the social relief (0: never)", 0.0, inf);
  t.add(n("social_relief"), &c->social_relief, "social weight factor once patience runs out", 0.0, 1.0);
  t.add(n("recovery_sequence"), &c->recovery_sequence,
        "no-progress recovery behaviours, one a trigger: comma-separated of escape, replan, clear, backup, spin, wait");
  t.add(n("recovery_wait"), &c->recovery_wait, "s standing still in the wait behaviour", 0.0, inf);
  t.add(n("replan"), &c->replan, "re-plan on the costmap when the local goal is cut off or no progress (false: "
        "follow the global planner's path only)");
  t.add(n("replan_on_cut_off"), &c->replan_on_cut_off,
        "with replan: also re-plan when the local goal is cut off within the window (false: only when stuck)");
  t.add(n("replan_interval"), &c->replan_interval, "s at least between two of the DWA's own re-plans", 0.0, inf);
}

inline params::ParamTable navstackParamTable(NavstackParams& p) {
  params::ParamTable t;
  constexpr double inf = params::ParamTable::kInf;
  t.add("mode", &p.mode, "baseline (Nav. Stack) or expert (privileged)", {"baseline", "expert"});
  t.add("exact_sync", &p.exact_sync, "wait for every input of a tick's stamp (default: /use_sim_time)");
  t.add("tf_wait", &p.tf_wait, "wall s to wait for map->odom at a stamp", 0.0, inf);
  t.add("costmap_publish_every", &p.costmap_publish_every, "ticks between navstack/costmap messages (0: never)", 0);
  t.add("publish_stamped", &p.publish_stamped, "also publish each answer on cmd_vel/stamped with the tick's stamp");
  t.add("map_frame", &p.map_frame, "the global frame");
  auto& c = p.costmap;
  t.addDoubleSetter("costmap/window_size", [&c](double v) { c.window_width = c.window_height = v; }, c.window_width,
                    "m, side of the rolling window", 1e-6, inf);
  t.add("costmap/obstacle_range", &c.obstacle_range, "m, lidar hits beyond this are not marked", 0.0, inf);
  t.add("costmap/raytrace_range", &c.raytrace_range, "m, free space is cleared up to this", 0.0, inf);
  t.add("costmap/lethal_radius", &c.lethal_radius, "m, lethal around an obstacle", 0.0, inf);
  t.add("costmap/inflation_radius", &c.inflation_radius, "m, inflated around an obstacle", 0.0, inf);
  t.add("costmap/cost_scaling", &c.cost_scaling, "1/m, decay of the inflation cost", 0.0, inf);
  t.add("social/amplitude", &c.social.amplitude, "peak proxemic cost", 0.0, inf);
  t.add("social/sigma_side", &c.social.sigma_side, "m", 1e-6, inf);
  t.add("social/sigma_rear", &c.social.sigma_rear, "m", 1e-6, inf);
  t.add("social/sigma_front", &c.social.sigma_front, "m", 1e-6, inf);
  t.add("social/velocity_factor", &c.social.velocity_factor, "s, front stretch per m/s", 0.0, inf);
  addDwaParams(t, "baseline/", &p.baseline);
  addDwaParams(t, "expert/", &p.expert);
  return t;
}

// config/navstack.yaml (node, costmap, social layer), navstack_baseline.yaml and
// navstack_expert.yaml (the two DWA settings), then the private ROS parameters.
inline NavstackParams readNavstackParams(ros::NodeHandle& pnh) {
  NavstackParams p;
  bool sim_time = false;
  ros::param::param("/use_sim_time", sim_time, false);
  p.exact_sync = sim_time;
  params::ParamTable table = navstackParamTable(p);
  loadNodeParams(pnh, table, {ParamFile{"params_file", "navstack.yaml", ""},
                              ParamFile{"baseline_file", "navstack_baseline.yaml", "baseline/"},
                              ParamFile{"expert_file", "navstack_expert.yaml", "expert/"}});
  p.costmap.validate();
  p.baseline.validate();
  p.expert.validate();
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
