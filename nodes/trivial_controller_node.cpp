// trivial_controller_node: the smallest lockstep partner of sim_node. For every scan it
// publishes one cmd_vel: ~v forward and ~w turning, or turning in place while the
// closest range ahead (+-30 deg) is under ~stop_distance. Used by tests and benchmarks.
#include <geometry_msgs/Twist.h>
#include <ros/ros.h>
#include <sensor_msgs/LaserScan.h>

#include <cmath>

int main(int argc, char** argv) {
  ros::init(argc, argv, "trivial_controller");
  ros::NodeHandle nh, pnh("~");
  double v = 0.3, w = 0.0, stop_distance = 0.8;
  pnh.param("v", v, v);
  pnh.param("w", w, w);
  pnh.param("stop_distance", stop_distance, stop_distance);
  ros::Publisher pub = nh.advertise<geometry_msgs::Twist>("cmd_vel", 10);
  ros::Subscriber sub = nh.subscribe<sensor_msgs::LaserScan>(
      "scan", 10,
      [&](const sensor_msgs::LaserScan::ConstPtr& scan) {
        double front = INFINITY;
        for (size_t i = 0; i < scan->ranges.size(); ++i) {
          const double a = scan->angle_min + i * scan->angle_increment;
          const float r = scan->ranges[i];
          if (std::abs(a) < 0.52 && std::isfinite(r) && r >= scan->range_min) front = std::min<double>(front, r);
        }
        geometry_msgs::Twist cmd;
        if (front < stop_distance) {
          cmd.angular.z = 0.8;
        } else {
          cmd.linear.x = v;
          cmd.angular.z = w;
        }
        pub.publish(cmd);
      },
      ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay());
  ros::spin();
  return 0;
}
