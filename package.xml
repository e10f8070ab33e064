<?xml version="1.0"?>
<package format="2">
  <name>deep_local_nav</name>
  <version>0.1.0</version>
  <description>Deep local trajectory replanning and control for robot navigation (Pokle et al., ICRA 2019): simulator, planners, learned controllers, evaluation.</description>
  <maintainer email="dev@deep-local-nav.invalid">deep_local_nav developers</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>cmake</buildtool_depend>
  <depend>roscpp</depend>
  <depend>rospy</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>rosgraph_msgs</depend>
  <depend>tf2_ros</depend>
  <depend>std_srvs</depend>
  <test_depend>rostest</test_depend>
</package>
