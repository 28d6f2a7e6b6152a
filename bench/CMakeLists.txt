# The command lines: CLI11, header-only (bench_common.h).
find_package(CLI11 CONFIG REQUIRED)

add_executable(bench_small_pipeline bench_small_pipeline.cpp)
target_link_libraries(bench_small_pipeline PRIVATE hetsim_apps hetsim_scheduler hetsim_options CLI11::CLI11)
target_compile_definitions(bench_small_pipeline PRIVATE HETSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(bench_small_pipeline PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

add_executable(bench_modes bench_modes.cpp)
target_link_libraries(bench_modes PRIVATE hetsim_apps hetsim_scheduler hetsim_options CLI11::CLI11)
target_compile_definitions(bench_modes PRIVATE HETSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(bench_modes PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

add_executable(bench_sort bench_sort.cpp)
target_link_libraries(bench_sort PRIVATE hetsim_apps hetsim_scheduler hetsim_options CLI11::CLI11)
target_compile_definitions(bench_sort PRIVATE HETSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(bench_sort PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

# The suite: scenes x modes x thread counts, with Box2D as the peer.
add_executable(bench_suite bench_suite.cpp)
target_link_libraries(bench_suite PRIVATE hetsim_apps hetsim_scheduler hetsim_options CLI11::CLI11 box2d::box2d nlohmann_json::nlohmann_json)
target_compile_definitions(bench_suite PRIVATE HETSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(bench_suite PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

# Bandwidth, traffic and arithmetic per particle-step against the floors.
add_executable(bench_traffic bench_traffic.cpp)
target_link_libraries(bench_traffic PRIVATE hetsim_apps hetsim_scheduler hetsim_options CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(bench_traffic PRIVATE HETSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(bench_traffic PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

# The cpu mode's small gather against the shared per-particle gather.
add_executable(bench_cpu_gather bench_cpu_gather.cpp)
target_link_libraries(bench_cpu_gather PRIVATE hetsim_apps hetsim_scheduler hetsim_options CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(bench_cpu_gather PRIVATE HETSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(bench_cpu_gather PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

# The cpu step's grid update against its counting sort.
add_executable(bench_grid_update bench_grid_update.cpp)
target_link_libraries(bench_grid_update PRIVATE hetsim_apps hetsim_scheduler hetsim_options CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(bench_grid_update PRIVATE HETSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(bench_grid_update PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

# The round trip of a cache line between two CPUs (the VM's two states).
add_executable(bench_core_latency bench_core_latency.cpp)
target_link_libraries(bench_core_latency PRIVATE hetsim_options CLI11::CLI11 Threads::Threads)
set_target_properties(bench_core_latency PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
