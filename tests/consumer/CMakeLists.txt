# A project outside the tree that embeds Hetsim, as the README's "Embedding"
# section shows: against an install (find_package) or a source checkout
# (add_subdirectory, with -DHETSIM_SOURCE=path).
cmake_minimum_required(VERSION 3.25)
project(hetsim_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

if(HETSIM_SOURCE)
  add_subdirectory(${HETSIM_SOURCE} hetsim)
else()
  find_package(hetsim 0.1 REQUIRED)
endif()

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE hetsim::hetsim)
