# The public library: include/hetsim/ over the floors below, which it links
# privately (their headers are not part of the API).
add_library(hetsim STATIC simulation.cpp checkpoint.cpp)
add_library(hetsim::hetsim ALIAS hetsim)
target_include_directories(hetsim PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                         $<INSTALL_INTERFACE:include>)
target_link_libraries(hetsim PUBLIC hetsim_host PRIVATE hetsim_scheduler hetsim_options)
