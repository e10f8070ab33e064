# ROS-free "Nav. Stack" baseline: layered costmap (static, obstacle, inflation, proxemic
# layers) and the DWA local controller.
add_library(navstack STATIC social.cpp costmap.cpp wavefront.cpp rollout.cpp critics.cpp recovery.cpp
            recovery_sequence.cpp progress_watch.cpp dwa.cpp)
target_include_directories(navstack PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_features(navstack PUBLIC cxx_std_17)
target_compile_options(navstack PRIVATE ${DLN_WARNINGS})
target_link_libraries(navstack PUBLIC planning)
set_target_properties(navstack PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_executable(bench_navstack tools/bench_navstack.cpp)
target_compile_options(bench_navstack PRIVATE ${DLN_WARNINGS})
target_link_libraries(bench_navstack PRIVATE navstack scenario)
