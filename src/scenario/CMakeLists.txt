# ROS-free scenario + occupancy map loading and validation.
add_library(scenario STATIC
  scenario.cpp
  occupancy_map.cpp
  yaml_fields.cpp)
target_include_directories(scenario PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_features(scenario PUBLIC cxx_std_17)
target_compile_options(scenario PRIVATE ${DLN_WARNINGS})
# OpenCV is PUBLIC so that users (and test_scenario, which writes test images with
# cv::imwrite) get its include directories; yaml-cpp stays an implementation detail.
target_link_libraries(scenario PUBLIC ${OpenCV_LIBS} PRIVATE PkgConfig::YAMLCPP)
set_target_properties(scenario PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_executable(scenario_check tools/scenario_check.cpp)
target_compile_options(scenario_check PRIVATE ${DLN_WARNINGS})
target_link_libraries(scenario_check PRIVATE scenario dln_robot)
