# ROS-free parameter tables: declared once, filled from YAML files and the ROS parameter server.
add_library(params STATIC param_table.cpp)
target_include_directories(params PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_features(params PUBLIC cxx_std_17)
target_compile_options(params PRIVATE ${DLN_WARNINGS})
target_link_libraries(params PRIVATE PkgConfig::YAMLCPP)
set_target_properties(params PROPERTIES POSITION_INDEPENDENT_CODE ON)
