find_package(SDL2 REQUIRED)
find_package(SDL2_image REQUIRED)
find_package(SDL2_ttf REQUIRED)
find_package(GIF REQUIRED)                # the headless run's animated GIF
find_package(CLI11 CONFIG REQUIRED)       # the command line (header-only)

# The parameter panel: Debian's Dear ImGui (libimgui-dev: libimgui.a, which
# needs libstb's stb_truetype and stb_rect_pack) and its SDL2 and
# SDL_Renderer backends, shipped as sources beside the examples.
find_package(PkgConfig REQUIRED)
pkg_check_modules(IMGUI IMPORTED_TARGET imgui)
find_path(IMGUI_BACKEND_HEADERS imgui_impl_sdlrenderer.h PATHS ${IMGUI_INCLUDE_DIRS} PATH_SUFFIXES backends NO_CACHE)
find_file(IMGUI_IMPL_SDL imgui_impl_sdl.cpp PATHS /usr/share/doc/libimgui-dev/examples/backends
          /usr/local/share/imgui-backends NO_CACHE)
find_file(IMGUI_IMPL_SDLRENDERER imgui_impl_sdlrenderer.cpp PATHS /usr/share/doc/libimgui-dev/examples/backends
          /usr/local/share/imgui-backends NO_CACHE)
if(NOT IMGUI_FOUND OR NOT IMGUI_BACKEND_HEADERS OR NOT IMGUI_IMPL_SDL OR NOT IMGUI_IMPL_SDLRENDERER)
  message(FATAL_ERROR "The wave machine's panel needs Dear ImGui with its SDL2 backends: apt-get install libimgui-dev "
                      "(scripts/setup.sh), or configure with -DHETSIM_BUILD_DEMOS=OFF")
endif()
add_library(imgui_sdl STATIC ${IMGUI_IMPL_SDL} ${IMGUI_IMPL_SDLRENDERER})
target_include_directories(imgui_sdl SYSTEM PUBLIC ${IMGUI_BACKEND_HEADERS})
target_link_libraries(imgui_sdl PUBLIC PkgConfig::IMGUI SDL2::SDL2)

# The water layer: no SDL, so its tests need none (its rows on the
# scheduler's parallel::for_range).
add_library(hetsim_water STATIC water_renderer.cpp)
target_link_libraries(hetsim_water PUBLIC hetsim hetsim_scheduler PRIVATE hetsim_options)

# The panel's changes to a scene, apart from ImGui (the demo's tests call them).
add_library(wavemachine_scene_edits STATIC wavemachine_scene_edits.cpp)
target_link_libraries(wavemachine_scene_edits PUBLIC hetsim_apps PRIVATE hetsim_options)

# The app (main, headless and window loops), its state and controls, its
# drawing, its panel, and the GIF writer.
add_executable(wavemachine wavemachine.cpp wavemachine_controls.cpp wavemachine_renderer.cpp wavemachine_panel.cpp
                           gif_writer.cpp)
target_link_libraries(wavemachine PRIVATE hetsim_apps hetsim_water hetsim_options wavemachine_scene_edits imgui_sdl
                                          SDL2::SDL2 SDL2_image::SDL2_image SDL2_ttf::SDL2_ttf
                                          nlohmann_json::nlohmann_json
                                          GIF::GIF CLI11::CLI11)
target_compile_definitions(wavemachine PRIVATE HETSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(wavemachine PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
