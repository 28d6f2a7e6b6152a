# Kernels: cl/*.cl embedded at build time, with their cl/ headers inlined.
# The list travels as one argument, ','-separated (a ';' would split it).
string(REPLACE ";" "," HETSIM_KERNEL_SOURCE_ARG "${HETSIM_KERNEL_SOURCES}")
set(HETSIM_EMBEDDED_CPP ${CMAKE_CURRENT_BINARY_DIR}/generated/embedded_kernels.cpp)
add_custom_command(
  OUTPUT ${HETSIM_EMBEDDED_CPP}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${HETSIM_EMBEDDED_CPP} -DROOT=${PROJECT_SOURCE_DIR}
          "-DSOURCES=${HETSIM_KERNEL_SOURCE_ARG}" -P ${PROJECT_SOURCE_DIR}/cmake/embed_kernels.cmake
  DEPENDS ${HETSIM_KERNEL_SOURCES} ${HETSIM_CL_HEADERS} ${PROJECT_SOURCE_DIR}/cmake/embed_kernels.cmake
  COMMENT "Embedding OpenCL kernels"
  VERBATIM)

add_library(hetsim_host STATIC
  bounded_file.cpp scene.cpp scene_json.cpp scene_fills.cpp physics.cpp reference.cpp fluid_reference.cpp fluid_sph.cpp rigid_bodies.cpp fixed_point.cpp step_types.cpp trace.cpp
  cl_runtime.cpp cl_prefix_sum.cpp cl_small_pipeline.cpp cl_large_pipeline.cpp cl_fluid_pipeline.cpp
  ${HETSIM_EMBEDDED_CPP})
target_link_libraries(hetsim_host PUBLIC hetsim_cl OpenCL::OpenCL Threads::Threads
                                  PRIVATE hetsim_options nlohmann_json::nlohmann_json box2d::box2d)
# Whoever includes host/cl_runtime.h sees OpenCL C++ with these settings.
target_compile_definitions(hetsim_host PUBLIC
  CL_HPP_TARGET_OPENCL_VERSION=300 CL_HPP_MINIMUM_OPENCL_VERSION=200 CL_HPP_ENABLE_EXCEPTIONS)
