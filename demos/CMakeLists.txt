add_executable(wavemachine wavemachine.cpp)
target_link_libraries(wavemachine PRIVATE hetsim SDL2::SDL2 SDL2_image::SDL2_image SDL2_ttf::SDL2_ttf)
target_compile_definitions(wavemachine PRIVATE HETSIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
set_target_properties(wavemachine PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
