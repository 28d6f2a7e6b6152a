# Headers compiled both as C++ and as OpenCL C (the kernels embed them).
add_library(hetsim_cl INTERFACE)
target_include_directories(hetsim_cl INTERFACE $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                               $<INSTALL_INTERFACE:include/hetsim>)
set(HETSIM_KERNEL_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/small_pipeline.cl ${CMAKE_CURRENT_SOURCE_DIR}/large_pipeline.cl
    ${CMAKE_CURRENT_SOURCE_DIR}/fluid_pipeline.cl
    PARENT_SCOPE)
file(GLOB HETSIM_CL_HEADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.h)
set(HETSIM_CL_HEADERS ${HETSIM_CL_HEADERS} PARENT_SCOPE)
