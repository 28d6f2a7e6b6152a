add_library(hetsim_scheduler STATIC
  step_common.cpp reference_step.cpp gpu_step.cpp cpu_step.cpp hetero_step.cpp fluid_step.cpp fluid_device_step.cpp
  small_parallel.cpp large_parallel.cpp large_broadphase.cpp zorder_sort.cpp)
target_link_libraries(hetsim_scheduler PUBLIC hetsim_host TBB::tbb PRIVATE hetsim_options)
target_compile_definitions(hetsim_scheduler PUBLIC
  $<$<BOOL:${HETSIM_PARALLEL_STD_THREADS}>:HETSIM_PARALLEL_STD_THREADS>)
