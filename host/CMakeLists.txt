# The custom command lives in the directory of the target that uses it.
# The list travels as one argument, ','-separated (a ';' would split it).
string(REPLACE ";" "," HETSIM_KERNEL_SOURCE_ARG "${HETSIM_KERNEL_SOURCES}")
set(HETSIM_EMBEDDED_CPP ${CMAKE_BINARY_DIR}/generated/embedded_kernels.cpp)
add_custom_command(
  OUTPUT ${HETSIM_EMBEDDED_CPP}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${HETSIM_EMBEDDED_CPP} -DSHARED_DIR=${CMAKE_SOURCE_DIR}/cl
          "-DSOURCES=${HETSIM_KERNEL_SOURCE_ARG}" -P ${CMAKE_SOURCE_DIR}/cmake/embed_kernels.cmake
  DEPENDS ${HETSIM_KERNEL_SOURCES} ${HETSIM_SHARED_HEADER} ${CMAKE_SOURCE_DIR}/cmake/embed_kernels.cmake
  COMMENT "Embedding OpenCL kernels"
  VERBATIM)

add_library(hetsim STATIC
  physics.cpp reference.cpp rigid_bodies.cpp cl_runtime.cpp cl_small_pipeline.cpp cl_large_pipeline.cpp simulation.cpp output.cpp profile.cpp
  ${CMAKE_SOURCE_DIR}/scheduler/step_common.cpp
  ${CMAKE_SOURCE_DIR}/scheduler/reference_step.cpp
  ${CMAKE_SOURCE_DIR}/scheduler/gpu_step.cpp
  ${CMAKE_SOURCE_DIR}/scheduler/cpu_step.cpp
  ${CMAKE_SOURCE_DIR}/scheduler/hetero_step.cpp
  ${CMAKE_SOURCE_DIR}/scheduler/small_parallel.cpp
  ${CMAKE_SOURCE_DIR}/scheduler/large_parallel.cpp
  ${CMAKE_SOURCE_DIR}/scheduler/large_broadphase.cpp
  ${CMAKE_SOURCE_DIR}/scheduler/zorder_sort.cpp
  ${CMAKE_SOURCE_DIR}/scheduler/trace.cpp
  ${HETSIM_EMBEDDED_CPP})
add_library(hetsim::hetsim ALIAS hetsim)
target_include_directories(hetsim PUBLIC ${CMAKE_SOURCE_DIR}/host ${CMAKE_SOURCE_DIR}/cl
                                         ${CMAKE_SOURCE_DIR}/scheduler)
target_link_libraries(hetsim PUBLIC hetsim_scene hetsim_options OpenCL::OpenCL TBB::tbb Threads::Threads
                             PRIVATE nlohmann_json::nlohmann_json box2d::box2d)

add_executable(hetsim_cli cli.cpp)
set_target_properties(hetsim_cli PROPERTIES OUTPUT_NAME hetsim RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
target_link_libraries(hetsim_cli PRIVATE hetsim nlohmann_json::nlohmann_json)
