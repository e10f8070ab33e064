# ROS-free simulator core: ODE world, robot, lidar, odometry, people.
add_library(sim STATIC geometry.cpp recorded.cpp world.cpp)
target_include_directories(sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_options(sim PRIVATE ${DLN_WARNINGS})
target_link_libraries(sim PUBLIC scenario social_force PkgConfig::ODE PRIVATE opencv_imgproc opencv_core)
set_target_properties(sim PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_executable(bench_sim tools/bench_sim.cpp)
target_compile_options(bench_sim PRIVATE ${DLN_WARNINGS})
target_link_libraries(bench_sim PRIVATE sim)
