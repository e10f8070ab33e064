# Social force pedestrian model (Helbing & Molnar 1995), ROS-free.
add_library(social_force STATIC social_force.cpp)
target_include_directories(social_force PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_options(social_force PRIVATE ${DLN_WARNINGS})
target_link_libraries(social_force PUBLIC dln_robot)
set_target_properties(social_force PROPERTIES POSITION_INDEPENDENT_CODE ON)
