# The run outputs (the particle CSV, the JSON report, the VTK time series,
# the checkpoint) and their files: what the CLI and the Python module share.
add_library(hetsim_outputs STATIC output.cpp output_file.cpp vtk_output.cpp checkpoint_file.cpp)
target_link_libraries(hetsim_outputs PUBLIC hetsim PRIVATE hetsim_options nlohmann_json::nlohmann_json)

# What the applications share besides: the profiler (the command, its
# statistics, the Chrome trace, the timeline), and SVG to PNG through
# librsvg and cairo.
find_package(PkgConfig REQUIRED)
pkg_check_modules(RSVG REQUIRED IMPORTED_TARGET librsvg-2.0 cairo)
add_library(hetsim_apps STATIC stop_signal.cpp profile.cpp profile_summary.cpp chrome_trace.cpp timeline.cpp svg_to_png.cpp)
target_link_libraries(hetsim_apps PUBLIC hetsim_outputs PRIVATE hetsim_options nlohmann_json::nlohmann_json PkgConfig::RSVG)

find_package(CLI11 CONFIG REQUIRED)  # the command lines (header-only)
add_executable(hetsim_cli cli.cpp)
set_target_properties(hetsim_cli PROPERTIES OUTPUT_NAME hetsim RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
target_link_libraries(hetsim_cli PRIVATE hetsim_apps hetsim_options nlohmann_json::nlohmann_json CLI11::CLI11)
