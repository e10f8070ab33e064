# Thin ROS wrappers around the cores.
function(dln_node name)
  set(src ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp)
  if(NOT EXISTS ${src})
    return()
  endif()
  add_executable(${name} ${src})
  target_compile_options(${name} PRIVATE ${DLN_WARNINGS})
  target_link_libraries(${name} PRIVATE ${ARGN} dln_msgs PkgConfig::ROS)
endfunction()

dln_node(map_server_node scenario)
dln_node(sim_node sim scenario)
dln_node(trivial_controller_node)
