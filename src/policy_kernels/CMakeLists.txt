# ROS- and torch-free inference kernels for the exported policies (batch 1, one thread),
# and the TorchScript operator library over them (torch.ops.dln.*, dln/learning/deploy.py).
add_library(policy_kernels STATIC kernels.cpp networks.cpp)
target_include_directories(policy_kernels PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_options(policy_kernels PRIVATE ${DLN_WARNINGS})
set_target_properties(policy_kernels PROPERTIES POSITION_INDEPENDENT_CODE ON)
if(DLN_PORTABLE_KERNELS)
  target_compile_definitions(policy_kernels PRIVATE DLN_PORTABLE_KERNELS)
endif()

add_executable(bench_policy_kernels tools/bench_policy_kernels.cpp)
target_compile_options(bench_policy_kernels PRIVATE ${DLN_WARNINGS})
target_link_libraries(bench_policy_kernels PRIVATE policy_kernels)

# The rest needs libtorch-dev (DLN_WITH_TORCH).
if(NOT DLN_WITH_TORCH)
  return()
endif()

# libtorch-dev's headers and libraries, found directly: its CMake package config pulls in
# Caffe2's (protobuf, gflags, CUDA probes) for nothing we use.
find_path(TORCH_INCLUDE_DIR torch/library.h PATHS /usr/include NO_DEFAULT_PATH)
find_library(TORCH_CPU_LIBRARY torch_cpu)
find_library(C10_LIBRARY c10)
if(NOT TORCH_INCLUDE_DIR OR NOT TORCH_CPU_LIBRARY OR NOT C10_LIBRARY)
  message(FATAL_ERROR "libtorch-dev not found (torch/library.h, libtorch_cpu, libc10): run scripts/setup, "
                      "or configure with -DDLN_WITH_TORCH=OFF")
endif()
add_library(dln_torch_ops MODULE torch_ops.cpp)
# torch's own headers are not -Wextra clean: include them as system headers
target_include_directories(dln_torch_ops SYSTEM PRIVATE ${TORCH_INCLUDE_DIR} ${TORCH_INCLUDE_DIR}/torch/csrc/api/include)
target_compile_options(dln_torch_ops PRIVATE ${DLN_WARNINGS})
target_link_libraries(dln_torch_ops PRIVATE policy_kernels ${TORCH_CPU_LIBRARY} ${C10_LIBRARY})
set_target_properties(dln_torch_ops PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib PREFIX "lib")
