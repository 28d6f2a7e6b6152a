find_package(SDL2 REQUIRED)
find_package(SDL2_image REQUIRED)
find_package(SDL2_ttf REQUIRED)
find_package(GIF REQUIRED)                # the headless run's animated GIF
find_package(CLI11 CONFIG REQUIRED)       # the command line (header-only)

# The water layer: no SDL, so its tests need none (its rows on the
# scheduler's parallel::for_range).
add_library(hetsim_water STATIC water_renderer.cpp)
target_link_libraries(hetsim_water PUBLIC hetsim hetsim_scheduler PRIVATE hetsim_options)

# The app (main, headless and window loops), its state and controls, its
# drawing, and the GIF writer.
add_executable(wavemachine wavemachine.cpp wavemachine_controls.cpp wavemachine_renderer.cpp gif_writer.cpp)
target_link_libraries(wavemachine PRIVATE hetsim_apps hetsim_water hetsim_options SDL2::SDL2 SDL2_image::SDL2_image
                                          SDL2_ttf::SDL2_ttf GIF::GIF CLI11::CLI11)
target_compile_definitions(wavemachine PRIVATE HETSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(wavemachine PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
