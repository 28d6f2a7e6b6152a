# What the applications share: run summaries and their writers, the profiler.
add_library(hetsim_apps STATIC output.cpp profile.cpp)
target_link_libraries(hetsim_apps PUBLIC hetsim PRIVATE hetsim_options nlohmann_json::nlohmann_json)

find_package(CLI11 CONFIG REQUIRED)  # the command lines (header-only)
add_executable(hetsim_cli cli.cpp)
set_target_properties(hetsim_cli PROPERTIES OUTPUT_NAME hetsim RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
target_link_libraries(hetsim_cli PRIVATE hetsim_apps hetsim_options nlohmann_json::nlohmann_json CLI11::CLI11)
