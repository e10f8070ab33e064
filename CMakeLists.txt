# deep_local_nav: plain CMake, no catkin. ROS and ODE come from pkg-config.
cmake_minimum_required(VERSION 3.16)
project(deep_local_nav VERSION 0.13.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(DLN_WARNINGS -Wall -Wextra -Werror)

# Build options. Without libtorch (DLN_WITH_TORCH=OFF) the simulator, planner, Nav. Stack,
# recorder and their tests build as usual; the deep node then runs the stock policy files.
option(DLN_WITH_POLICY_KERNELS "the C++ policy kernels (src/policy_kernels) and their tests" ON)
option(DLN_WITH_TORCH "the TorchScript operator library over the kernels (needs libtorch-dev)" ON)
option(DLN_PORTABLE_KERNELS "the kernels' portable scalar paths only, also on x86 (as on ARM)" OFF)
if(DLN_WITH_TORCH AND NOT DLN_WITH_POLICY_KERNELS)
  message(FATAL_ERROR "DLN_WITH_TORCH needs DLN_WITH_POLICY_KERNELS (the operators run the kernels)")
endif()
message(STATUS "deep_local_nav: policy kernels ${DLN_WITH_POLICY_KERNELS}, torch operators ${DLN_WITH_TORCH}, "
               "portable kernels ${DLN_PORTABLE_KERNELS}, processor ${CMAKE_SYSTEM_PROCESSOR}")
set(PYTHON_EXE /usr/bin/python3)

find_package(PkgConfig REQUIRED)
pkg_check_modules(ROS REQUIRED IMPORTED_TARGET roscpp rosconsole roscpp_serialization rostime tf2_ros tf2_geometry_msgs)
# rosbag_storage.pc requires a pluginlib.pc that Debian's (ROS 2) pluginlib-dev lacks: link
# the libraries by hand, with pluginlib's headers where librosbag-storage-dev put them.
find_library(ROSBAG_STORAGE_LIB rosbag_storage REQUIRED)
find_library(TOPIC_TOOLS_LIB topic_tools REQUIRED)
find_library(CONSOLE_BRIDGE_LIB console_bridge REQUIRED)
add_library(dln_rosbag INTERFACE)
target_include_directories(dln_rosbag SYSTEM INTERFACE /usr/include/pluginlib /usr/include/class_loader
                           /usr/include/ament_index_cpp /usr/include/rcpputils /usr/include/rcutils)
target_link_libraries(dln_rosbag INTERFACE ${ROSBAG_STORAGE_LIB} ${TOPIC_TOOLS_LIB} ${CONSOLE_BRIDGE_LIB})
pkg_check_modules(ODE REQUIRED IMPORTED_TARGET ode)
pkg_check_modules(YAMLCPP REQUIRED IMPORTED_TARGET yaml-cpp)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(GTest REQUIRED)
find_package(Threads REQUIRED)

# Executables land in build/bin (inside the package folder, where rostest finds them).
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# ---- custom messages: gencpp headers + genpy modules -------------------------------
set(DLN_MSG_INCLUDE_DIR ${CMAKE_BINARY_DIR}/gen/include)
set(DLN_PY_DIR ${CMAKE_BINARY_DIR}/gen/python)
set(MSG_SEARCH
  -Ideep_local_nav:${CMAKE_SOURCE_DIR}/msg
  -Istd_msgs:/usr/share/std_msgs/msg
  -Igeometry_msgs:/usr/share/geometry_msgs/msg)
file(GLOB DLN_MSGS RELATIVE ${CMAKE_SOURCE_DIR}/msg ${CMAKE_SOURCE_DIR}/msg/*.msg)
file(GLOB DLN_SRVS RELATIVE ${CMAKE_SOURCE_DIR}/srv ${CMAKE_SOURCE_DIR}/srv/*.srv)
set(gen_outputs)
set(py_msg_outputs)
foreach(m ${DLN_MSGS})
  get_filename_component(name ${m} NAME_WE)
  set(hdr ${DLN_MSG_INCLUDE_DIR}/deep_local_nav/${name}.h)
  set(py ${DLN_PY_DIR}/deep_local_nav/msg/_${name}.py)
  add_custom_command(OUTPUT ${hdr}
    COMMAND ${PYTHON_EXE} /usr/lib/gencpp/gen_cpp.py ${CMAKE_SOURCE_DIR}/msg/${m}
            -p deep_local_nav -o ${DLN_MSG_INCLUDE_DIR}/deep_local_nav -e /usr/share/gencpp ${MSG_SEARCH}
    DEPENDS ${CMAKE_SOURCE_DIR}/msg/${m} ${DLN_MSGS_ABS} COMMENT "gencpp ${m}" VERBATIM)
  add_custom_command(OUTPUT ${py}
    COMMAND ${PYTHON_EXE} /usr/lib/genpy/genmsg_py.py ${CMAKE_SOURCE_DIR}/msg/${m}
            -p deep_local_nav -o ${DLN_PY_DIR}/deep_local_nav/msg ${MSG_SEARCH}
    DEPENDS ${CMAKE_SOURCE_DIR}/msg/${m} COMMENT "genpy ${m}" VERBATIM)
  list(APPEND gen_outputs ${hdr})
  list(APPEND py_msg_outputs ${py})
endforeach()
set(py_srv_outputs)
foreach(s ${DLN_SRVS})
  get_filename_component(name ${s} NAME_WE)
  set(hdr ${DLN_MSG_INCLUDE_DIR}/deep_local_nav/${name}.h)
  set(py ${DLN_PY_DIR}/deep_local_nav/srv/_${name}.py)
  add_custom_command(OUTPUT ${hdr}
    COMMAND ${PYTHON_EXE} /usr/lib/gencpp/gen_cpp.py ${CMAKE_SOURCE_DIR}/srv/${s}
            -p deep_local_nav -o ${DLN_MSG_INCLUDE_DIR}/deep_local_nav -e /usr/share/gencpp ${MSG_SEARCH}
    DEPENDS ${CMAKE_SOURCE_DIR}/srv/${s} COMMENT "gencpp ${s}" VERBATIM)
  add_custom_command(OUTPUT ${py}
    COMMAND ${PYTHON_EXE} /usr/lib/genpy/gensrv_py.py ${CMAKE_SOURCE_DIR}/srv/${s}
            -p deep_local_nav -o ${DLN_PY_DIR}/deep_local_nav/srv ${MSG_SEARCH}
    DEPENDS ${CMAKE_SOURCE_DIR}/srv/${s} COMMENT "genpy ${s}" VERBATIM)
  list(APPEND gen_outputs ${hdr})
  list(APPEND py_srv_outputs ${py})
endforeach()
set(py_init ${DLN_PY_DIR}/deep_local_nav/msg/__init__.py ${DLN_PY_DIR}/deep_local_nav/srv/__init__.py
            ${DLN_PY_DIR}/deep_local_nav/__init__.py)
add_custom_command(OUTPUT ${py_init}
  COMMAND ${PYTHON_EXE} /usr/lib/genpy/genmsg_py.py --initpy -p deep_local_nav -o ${DLN_PY_DIR}/deep_local_nav/msg
  COMMAND ${PYTHON_EXE} /usr/lib/genpy/gensrv_py.py --initpy -p deep_local_nav -o ${DLN_PY_DIR}/deep_local_nav/srv
  COMMAND ${CMAKE_COMMAND} -E touch ${DLN_PY_DIR}/deep_local_nav/__init__.py
  DEPENDS ${py_msg_outputs} ${py_srv_outputs} COMMENT "genpy __init__" VERBATIM)
add_custom_target(dln_messages ALL DEPENDS ${gen_outputs} ${py_init})
add_library(dln_msgs INTERFACE)
add_dependencies(dln_msgs dln_messages)
target_include_directories(dln_msgs INTERFACE ${DLN_MSG_INCLUDE_DIR})

# ---- the robot description: config/robot.yaml compiled into a header ---------------
# One source of truth for the footprint, radii, limits and goal tolerance: dln.robot
# validates the file (unknown or missing keys stop the build with one line) and writes
# dln/robot_description.hpp, which the cores' config defaults use.
set(DLN_ROBOT_HEADER ${DLN_MSG_INCLUDE_DIR}/dln/robot_description.hpp)
add_custom_command(OUTPUT ${DLN_ROBOT_HEADER}
  COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${CMAKE_SOURCE_DIR} DLN_CONFIG_DIR=${CMAKE_SOURCE_DIR}/config
          ${PYTHON_EXE} -m dln.robot --cpp-header ${DLN_ROBOT_HEADER}
  DEPENDS ${CMAKE_SOURCE_DIR}/config/robot.yaml ${CMAKE_SOURCE_DIR}/dln/robot.py ${CMAKE_SOURCE_DIR}/dln/params.py
  COMMENT "robot description from config/robot.yaml" VERBATIM)
add_custom_target(dln_robot_header ALL DEPENDS ${DLN_ROBOT_HEADER})
add_library(dln_robot INTERFACE)
add_dependencies(dln_robot dln_robot_header)
target_include_directories(dln_robot INTERFACE ${DLN_MSG_INCLUDE_DIR})

# ---- ROS-free cores ----------------------------------------------------------------
add_subdirectory(src/params)
add_subdirectory(src/scenario)
add_subdirectory(src/social_force)
add_subdirectory(src/sim)
add_subdirectory(src/planning)
add_subdirectory(src/navstack)
if(DLN_WITH_POLICY_KERNELS)
  add_subdirectory(src/policy_kernels)
endif()
add_subdirectory(src/recording)

# ---- ROS nodes and tools -----------------------------------------------------------
add_subdirectory(nodes)

# ---- tests -------------------------------------------------------------------------
enable_testing()
add_subdirectory(test/gtest)
