// sim_node: runs the ROS-free simulator (src/sim) and speaks the topics of docs/architecture.md.
//
// Lockstep (default): each tick publishes clock, tf, scan, odom, tracked_persons and
// sim/state for time t, waits for the first cmd_vel that follows (up to
// ~lockstep_timeout wall seconds, else keeps the last command and counts a missed
// deadline), then integrates to t + control_period. Free-running: ticks are paced by
// the wall clock times ~rate_factor and the latest command is used.
// Services: sim/load_scenario (a new episode), sim/reset (the scenario again) and
// sim/end_episode (ends the running episode now, outcome "aborted").
#include <ros/ros.h>
#include <ros/callback_queue.h>
#include <rosgraph_msgs/Clock.h>
#include <geometry_msgs/Twist.h>
#include <geometry_msgs/TransformStamped.h>
#include <nav_msgs/Odometry.h>
#include <sensor_msgs/LaserScan.h>
#include <std_srvs/Empty.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <tf2_msgs/TFMessage.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "deep_local_nav/EndEpisode.h"
#include "deep_local_nav/EpisodeEvent.h"
#include "deep_local_nav/LoadScenario.h"
#include "deep_local_nav/SimState.h"
#include "deep_local_nav/TrackedPersons.h"
#include "dln/scenario/scenario.hpp"
#include "dln/sim/world.hpp"
#include "sim_params.hpp"

namespace {

using dln::sim::Pose2;

geometry_msgs::Quaternion yawQuaternion(double yaw) {
  geometry_msgs::Quaternion q;
  q.z = std::sin(0.5 * yaw);
  q.w = std::cos(0.5 * yaw);
  return q;
}

geometry_msgs::TransformStamped transform(const ros::Time& stamp, const std::string& parent,
                                          const std::string& child, double x, double y, double z,
                                          const geometry_msgs::Quaternion& q) {
  geometry_msgs::TransformStamped t;
  t.header.stamp = stamp;
  t.header.frame_id = parent;
  t.child_frame_id = child;
  t.transform.translation.x = x;
  t.transform.translation.y = y;
  t.transform.translation.z = z;
  t.transform.rotation = q;
  return t;
}

class SimNode {
 public:
  SimNode(ros::NodeHandle& nh, ros::NodeHandle& pnh, dln::nodes::SimNodeParams params)
      : nh_(nh), params_(std::move(params)) {
    clock_pub_ = nh_.advertise<rosgraph_msgs::Clock>("clock", 10);
    scan_pub_ = nh_.advertise<sensor_msgs::LaserScan>("scan", 10);
    odom_pub_ = nh_.advertise<nav_msgs::Odometry>("odom", 10);
    tf_pub_ = nh_.advertise<tf2_msgs::TFMessage>("tf", 100);
    persons_pub_ = nh_.advertise<deep_local_nav::TrackedPersons>("tracked_persons", 10);
    state_pub_ = nh_.advertise<deep_local_nav::SimState>("sim/state", 10);
    episode_pub_ = nh_.advertise<deep_local_nav::EpisodeEvent>("sim/episode", 10, true);
    cmd_sub_ = nh_.subscribe("cmd_vel", 10, &SimNode::onCommand, this, ros::TransportHints().tcpNoDelay());
    load_srv_ = nh_.advertiseService("sim/load_scenario", &SimNode::onLoadScenario, this);
    reset_srv_ = nh_.advertiseService("sim/reset", &SimNode::onReset, this);
    end_srv_ = nh_.advertiseService("sim/end_episode", &SimNode::onEndEpisode, this);
    (void)pnh;
    startEpisode(params_.scenario_path);
    const auto& rc = params_.sim.robot;
    static_tf_.sendTransform(transform(clockTime(), params_.base_frame, params_.laser_frame, rc.laser_x, 0.0,
                                       rc.laser_z, yawQuaternion(0.0)));
  }

  void run() {
    if (params_.lockstep && params_.wait_for_controller) waitForController();
    if (params_.start_paused) waitForNextEpisode();
    ros::WallTime next_tick = ros::WallTime::now();
    const double wall_period = params_.sim.control_period / params_.rate_factor;
    bool starting = true;
    while (ros::ok()) {
      if (starting) {
        publishEvent(deep_local_nav::EpisodeEvent::STARTED, "");
        running_episode_ = episode_;
      }
      starting = false;
      const uint64_t commands_before = commands_received_;
      publishTick();
      if (params_.lockstep) {
        waitForCommand(commands_before);
      } else {
        next_tick += ros::WallDuration(wall_period);
        while (ros::ok() && ros::WallTime::now() < next_tick && !reload_requested_ && !end_requested_)
          ros::getGlobalCallbackQueue()->callAvailable(ros::WallDuration(std::min(0.005, wall_period)));
      }
      if (!ros::ok()) break;
      if (reload_requested_) {
        reload_requested_ = false;
        end_requested_ = false;
        starting = true;
        continue;  // new episode: publish its first tick before stepping
      }
      if (end_requested_) {  // sim/end_episode: the tick published last is the episode's final state
        end_requested_ = false;
        if (endEpisode("aborted", end_reason_)) break;
        starting = true;
        next_tick = ros::WallTime::now();
        continue;
      }
      world_->setCommand(last_v_, last_w_);
      world_->step();
      ++total_ticks_;
      if (total_ticks_ == kWarmupTicks) warm_wall_ = ros::WallTime::now();
      const char* outcome = episodeOutcome();
      if (outcome && params_.on_episode_end != "continue") {
        publishTick();  // the final state belongs in the record too
        if (endEpisode(outcome, "")) break;
        starting = true;
        next_tick = ros::WallTime::now();
      }
    }
    reportRealTimeFactor();
  }

 private:
  ros::Time clockTime() const {
    return ros::Time(params_.clock_start + clock_offset_ + (world_ ? world_->time() : 0.0));
  }

  // docs/metrics.md: an episode ends at the goal (robot.yaml's goal_tolerance), on a tip-over, or at the time limit.
  const char* episodeOutcome() const {
    const dln::sim::RobotState r = world_->robotState();
    const auto& goal = world_->scenario().goal;
    if (std::hypot(r.x - goal.x, r.y - goal.y) < params_.goal_tolerance) return "reached";
    if (r.tipped) return "tipped";
    if (world_->time() >= world_->scenario().time_limit - 1e-9) return "timeout";
    return nullptr;
  }

  // Publishes ENDED and then exits (true) or pauses until the next episode (false), per
  // ~on_episode_end.
  bool endEpisode(const std::string& outcome, const std::string& reason) {
    publishEvent(deep_local_nav::EpisodeEvent::ENDED, outcome);
    running_episode_ = 0;
    std::printf("sim_node: episode %u ended: %s after %.1f s%s\n", episode_, outcome.c_str(), world_->time(),
                reason.empty() ? "" : (" (" + reason + ")").c_str());
    std::fflush(stdout);
    if (params_.on_episode_end == "exit") {
      // roscpp sends asynchronously: linger so the last messages leave before exit.
      const ros::WallTime linger = ros::WallTime::now() + ros::WallDuration(0.3);
      while (ros::ok() && ros::WallTime::now() < linger)
        ros::getGlobalCallbackQueue()->callAvailable(ros::WallDuration(0.01));
      return true;
    }
    waitForNextEpisode();
    return false;
  }

  void publishEvent(uint8_t event, const std::string& outcome) {
    deep_local_nav::EpisodeEvent e;
    e.header.stamp = clockTime();
    e.event = event;
    e.episode = episode_;
    e.scenario = scenario_path_;
    e.outcome = outcome;
    e.duration = world_->time();
    e.ticks = world_->tick();
    episode_pub_.publish(e);
  }

  // Paused between episodes: services only, no ticks, until sim/load_scenario succeeds.
  void waitForNextEpisode() {
    while (ros::ok() && !reload_requested_) ros::getGlobalCallbackQueue()->callAvailable(ros::WallDuration(0.01));
    reload_requested_ = false;
  }

  void reportRealTimeFactor() {
    if (total_ticks_ <= kWarmupTicks) return;
    const double wall = (ros::WallTime::now() - warm_wall_).toSec();
    const double simulated = (total_ticks_ - kWarmupTicks) * params_.sim.control_period;
    // rosconsole is shut down with the node by now: plain stdout.
    std::printf("sim_node: %lu ticks; after the first %lu: %.1f s simulated in %.2f s wall, real-time factor %.1f, "
                "missed deadlines %u\n",
                static_cast<unsigned long>(total_ticks_), static_cast<unsigned long>(kWarmupTicks), simulated, wall,
                simulated / std::max(wall, 1e-9), missed_deadlines_);
    std::fflush(stdout);
  }

  void startEpisode(const std::string& path) {
    auto loaded = dln::nodes::loadScenarioAndMap(path, params_.map_dirs, params_.sim.robot.circumscribedRadius());
    const double previous_end = world_ ? clock_offset_ + world_->time() + params_.sim.control_period : 0.0;
    world_ = std::make_unique<dln::sim::World>(params_.sim, loaded.map, loaded.scenario);
    clock_offset_ = previous_end;  // the ROS clock never goes back across episodes
    scenario_path_ = path;
    ++episode_;
    missed_deadlines_ = 0;
    last_v_ = last_w_ = 0.0;
    const auto& people = loaded.scenario.people;
    const size_t recorded = static_cast<size_t>(
        std::count_if(people.begin(), people.end(), [](const dln::scenario::PersonSpec& p) { return p.recorded(); }));
    const bool react = loaded.scenario.recorded_mode == dln::scenario::RecordedMode::React;
    ROS_INFO("sim_node: episode %u: %s (map %s, %zu obstacles, %zu people, %zu of them recorded%s)", episode_,
             path.c_str(), loaded.map.yaml_path.c_str(), loaded.scenario.obstacles.size(), people.size(), recorded,
             recorded ? (react ? ", react" : ", replay") : "");
  }

  void onCommand(const geometry_msgs::Twist::ConstPtr& msg) {
    ++commands_received_;
    if (!std::isfinite(msg->linear.x) || !std::isfinite(msg->angular.z)) {
      ROS_WARN_THROTTLE(1.0, "sim_node: ignoring cmd_vel with a non-finite value (v=%f, w=%f)", msg->linear.x,
                        msg->angular.z);
      return;
    }
    last_v_ = msg->linear.x;
    last_w_ = msg->angular.z;
  }

  bool onLoadScenario(deep_local_nav::LoadScenario::Request& req, deep_local_nav::LoadScenario::Response& res) {
    try {
      startEpisode(req.path);
      reload_requested_ = true;
      running_episode_ = 0;
      res.ok = true;
      res.message = "loaded " + req.path;
    } catch (const std::exception& e) {
      res.ok = false;
      res.message = e.what();
      ROS_ERROR("sim_node: %s", e.what());
    }
    res.episode = episode_;
    return true;
  }

  bool onReset(std_srvs::Empty::Request&, std_srvs::Empty::Response&) {
    startEpisode(scenario_path_);
    reload_requested_ = true;
    running_episode_ = 0;
    return true;
  }

  bool onEndEpisode(deep_local_nav::EndEpisode::Request& req, deep_local_nav::EndEpisode::Response& res) {
    if (params_.on_episode_end == "continue") {
      res.ok = false;
      res.message = "episodes do not end with ~on_episode_end continue";
    } else if (req.episode == 0 || req.episode != running_episode_) {
      res.ok = false;
      res.message = "episode " + std::to_string(req.episode) + " is not running";
    } else {
      end_requested_ = true;
      end_reason_ = req.reason;
      res.ok = true;
      res.message = "ending episode " + std::to_string(req.episode);
    }
    return true;
  }

  void waitForController() {
    ROS_INFO("sim_node: lockstep: waiting for a cmd_vel publisher");
    rosgraph_msgs::Clock clock;
    clock.clock = clockTime();
    // A recorder that must see every tick asks for it with ~min_state_subscribers.
    while (ros::ok() && (cmd_sub_.getNumPublishers() == 0 ||
                         static_cast<int>(state_pub_.getNumSubscribers()) < params_.min_state_subscribers ||
                         static_cast<int>(scan_pub_.getNumSubscribers()) < params_.min_state_subscribers)) {
      clock_pub_.publish(clock);  // lets use_sim_time nodes start up
      ros::getGlobalCallbackQueue()->callAvailable(ros::WallDuration(0.05));
    }
    // Give the controller's own subscriptions (scan, odom) a moment to connect too.
    const ros::WallTime settle = ros::WallTime::now() + ros::WallDuration(params_.controller_settle_time);
    while (ros::ok() && ros::WallTime::now() < settle)
      ros::getGlobalCallbackQueue()->callAvailable(ros::WallDuration(0.01));
  }

  void waitForCommand(uint64_t commands_before) {
    const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(params_.lockstep_timeout);
    while (ros::ok() && commands_received_ == commands_before && !reload_requested_ && !end_requested_) {
      const double left = (deadline - ros::WallTime::now()).toSec();
      if (left <= 0.0) {
        ++missed_deadlines_;
        ROS_WARN_THROTTLE(5.0, "sim_node: no cmd_vel within %.2f s (missed deadlines: %u); keeping the last command",
                          params_.lockstep_timeout, missed_deadlines_);
        return;
      }
      ros::getGlobalCallbackQueue()->callAvailable(ros::WallDuration(std::min(left, 0.01)));
    }
  }

  void publishTick() {
    const ros::Time stamp = clockTime();
    rosgraph_msgs::Clock clock;
    clock.clock = stamp;
    clock_pub_.publish(clock);

    const dln::sim::RobotState truth = world_->robotState();
    const dln::sim::Odometry odom = world_->odometry();
    const Pose2 map_to_odom = world_->mapToOdom();

    tf2_msgs::TFMessage tf;
    tf.transforms.push_back(transform(stamp, params_.map_frame, params_.odom_frame, map_to_odom.x, map_to_odom.y, 0.0,
                                      yawQuaternion(map_to_odom.yaw)));
    tf.transforms.push_back(transform(stamp, params_.odom_frame, params_.base_frame, odom.pose.x, odom.pose.y, 0.0,
                                      yawQuaternion(odom.pose.yaw)));
    tf_pub_.publish(tf);

    nav_msgs::Odometry od;
    od.header.stamp = stamp;
    od.header.frame_id = params_.odom_frame;
    od.child_frame_id = params_.base_frame;
    od.pose.pose.position.x = odom.pose.x;
    od.pose.pose.position.y = odom.pose.y;
    od.pose.pose.orientation = yawQuaternion(odom.pose.yaw);
    od.twist.twist.linear.x = odom.v;
    od.twist.twist.angular.z = odom.w;
    const double pv = std::max(1e-6, std::pow(params_.sim.odometry.linear_noise_stddev, 2));
    const double pw = std::max(1e-6, std::pow(params_.sim.odometry.angular_noise_stddev, 2));
    od.twist.covariance[0] = pv;
    od.twist.covariance[35] = pw;
    odom_pub_.publish(od);

    const dln::sim::Scan scan = world_->scan();
    sensor_msgs::LaserScan ls;
    ls.header.stamp = stamp;
    ls.header.frame_id = params_.laser_frame;
    ls.angle_min = scan.angle_min;
    ls.angle_increment = scan.angle_increment;
    ls.angle_max = scan.angle_min + scan.angle_increment * (scan.ranges.size() - 1);
    ls.time_increment = 0.0;
    ls.scan_time = params_.sim.control_period;
    ls.range_min = scan.range_min;
    ls.range_max = scan.range_max;
    ls.ranges = scan.ranges;
    scan_pub_.publish(ls);

    const auto people = world_->people();
    deep_local_nav::TrackedPersons tracked;
    tracked.header.stamp = stamp;
    tracked.header.frame_id = params_.odom_frame;
    deep_local_nav::SimState state;
    state.header.stamp = stamp;
    state.header.frame_id = params_.map_frame;
    // map -> odom inverse, to express people in the odom frame as a tracker would.
    const double c = std::cos(map_to_odom.yaw), s = std::sin(map_to_odom.yaw);
    for (const auto& p : people) {
      deep_local_nav::TrackedPerson in_map;
      in_map.id = static_cast<uint32_t>(p.id);
      in_map.is_static = p.is_static;
      in_map.pose.position.x = p.x;
      in_map.pose.position.y = p.y;
      in_map.pose.orientation = yawQuaternion(p.yaw);
      in_map.twist.linear.x = p.vx;
      in_map.twist.linear.y = p.vy;
      state.persons.push_back(in_map);
      if (std::hypot(p.x - truth.x, p.y - truth.y) > params_.tracking_radius) continue;
      deep_local_nav::TrackedPerson in_odom = in_map;
      const double dx = p.x - map_to_odom.x, dy = p.y - map_to_odom.y;
      in_odom.pose.position.x = c * dx + s * dy;
      in_odom.pose.position.y = -s * dx + c * dy;
      in_odom.pose.orientation = yawQuaternion(p.yaw - map_to_odom.yaw);
      in_odom.twist.linear.x = c * p.vx + s * p.vy;
      in_odom.twist.linear.y = -s * p.vx + c * p.vy;
      tracked.persons.push_back(in_odom);
    }
    persons_pub_.publish(tracked);

    state.scenario = scenario_path_;
    state.episode = episode_;
    state.tick = world_->tick();
    state.robot_pose.position.x = truth.x;
    state.robot_pose.position.y = truth.y;
    state.robot_pose.position.z = truth.z;
    state.robot_pose.orientation.x = truth.qx;
    state.robot_pose.orientation.y = truth.qy;
    state.robot_pose.orientation.z = truth.qz;
    state.robot_pose.orientation.w = truth.qw;
    state.robot_twist.linear.x = truth.v;
    state.robot_twist.linear.y = truth.v_lateral;
    state.robot_twist.angular.z = truth.w;
    state.roll = truth.roll;
    state.pitch = truth.pitch;
    state.tipped = truth.tipped;
    state.in_contact = truth.in_contact;
    state.contact_events = truth.contact_events;
    state.missed_deadlines = missed_deadlines_;
    state.goal.x = world_->scenario().goal.x;
    state.goal.y = world_->scenario().goal.y;
    state_pub_.publish(state);
  }

  ros::NodeHandle& nh_;
  dln::nodes::SimNodeParams params_;
  std::unique_ptr<dln::sim::World> world_;
  ros::Publisher clock_pub_, scan_pub_, odom_pub_, tf_pub_, persons_pub_, state_pub_, episode_pub_;
  ros::Subscriber cmd_sub_;
  ros::ServiceServer load_srv_, reset_srv_, end_srv_;
  tf2_ros::StaticTransformBroadcaster static_tf_;
  std::string scenario_path_;
  double clock_offset_ = 0.0;
  uint32_t episode_ = 0;
  uint32_t missed_deadlines_ = 0;
  uint64_t commands_received_ = 0;
  double last_v_ = 0.0, last_w_ = 0.0;
  bool reload_requested_ = false;
  bool end_requested_ = false;
  std::string end_reason_;
  uint32_t running_episode_ = 0;  // between its STARTED and ENDED events; 0: none
  static constexpr uint64_t kWarmupTicks = 20;  // excluded from the real-time factor (connections settle)
  uint64_t total_ticks_ = 0;
  ros::WallTime warm_wall_;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "sim_node");
  ros::NodeHandle nh;
  ros::NodeHandle pnh("~");
  dln::nodes::SimNodeParams params;
  try {
    params = dln::nodes::readSimNodeParams(pnh);
    // Validate the scenario and its map before anything starts.
    dln::nodes::loadScenarioAndMap(params.scenario_path, params.map_dirs, params.sim.robot.circumscribedRadius());
  } catch (const std::exception& e) {
    ROS_FATAL("sim_node: %s", e.what());
    return 1;
  }
  try {
    SimNode node(nh, pnh, params);
    node.run();
  } catch (const std::exception& e) {
    ROS_FATAL("sim_node: %s", e.what());
    return 1;
  }
  return 0;
}
