# ROS-free episode buffer: messages filed by their own stamps, taken out per episode.
add_library(recording STATIC stamp.cpp)
target_include_directories(recording PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_features(recording PUBLIC cxx_std_17)
target_compile_options(recording PRIVATE ${DLN_WARNINGS})
