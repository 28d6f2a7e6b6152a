find_package(SDL2 REQUIRED)
find_package(SDL2_image REQUIRED)
find_package(SDL2_ttf REQUIRED)

add_executable(wavemachine wavemachine.cpp)
target_link_libraries(wavemachine PRIVATE hetsim_apps hetsim_options SDL2::SDL2 SDL2_image::SDL2_image SDL2_ttf::SDL2_ttf)
target_compile_definitions(wavemachine PRIVATE HETSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(wavemachine PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
