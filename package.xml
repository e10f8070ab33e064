<?xml version="1.0"?>
<package format="2">
  <name>deep_local_nav</name>
  <version>0.13.0</version>
  <description>Deep local trajectory replanning and control for robot navigation (Pokle et al., ICRA 2019): simulator, planners, learned controllers, evaluation.</description>
  <maintainer email="dev@deep-local-nav.invalid">deep_local_nav developers</maintainer>
  <license>BSD-3-Clause</license>

  <!-- Built with plain CMake (no catkin) by scripts/setup, which installs the Debian
       packages listed in its packages=(...) array; the keys below are their ROS package
       names or rosdep keys. -->
  <buildtool_depend>cmake</buildtool_depend>
  <build_depend>pkg-config</build_depend>

  <!-- message generation (gencpp/genpy called from CMake) -->
  <build_depend>genmsg</build_depend>
  <build_depend>gencpp</build_depend>
  <depend>genpy</depend>

  <!-- ROS client libraries, tf, bags -->
  <depend>roscpp</depend>
  <depend>rospy</depend>
  <depend>tf2_ros</depend>
  <depend>tf2_msgs</depend>
  <depend>rosbag</depend>
  <depend>topic_tools</depend>

  <!-- messages and services -->
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>rosgraph_msgs</depend>
  <depend>std_srvs</depend>

  <!-- ROS runtime tools: the scripts start rosmaster and the nodes themselves -->
  <exec_depend>rosmaster</exec_depend>
  <exec_depend>rosout</exec_depend>
  <exec_depend>roslaunch</exec_depend>
  <exec_depend>rostopic</exec_depend>
  <exec_depend>rosnode</exec_depend>
  <exec_depend>rosservice</exec_depend>
  <exec_depend>rosparam</exec_depend>
  <exec_depend>rosbash</exec_depend>
  <exec_depend>rviz</exec_depend>

  <!-- system libraries (rosdep keys) -->
  <depend>libode-dev</depend>
  <depend>libopencv-dev</depend>
  <depend>yaml-cpp</depend>
  <depend>libtorch-dev</depend>

  <!-- Python side: learning, data, plots -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-torch</exec_depend>
  <exec_depend>python3-h5py</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-opencv</exec_depend>

  <!-- viewing: rviz under a virtual X server, screenshots (headless scripts/inspect) -->
  <exec_depend>xvfb</exec_depend>
  <exec_depend>imagemagick</exec_depend>
  <exec_depend>libgl1-mesa-dri</exec_depend>

  <!-- version control: training logs record the git commit -->
  <exec_depend>git</exec_depend>

  <!-- tests: gtest (ctest), pytest, rostest -->
  <test_depend>gtest</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>rostest</test_depend>
</package>
