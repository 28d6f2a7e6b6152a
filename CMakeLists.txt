cmake_minimum_required(VERSION 3.25)
project(hetsim VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(OpenCL REQUIRED)
find_package(TBB REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(GTest REQUIRED)
find_package(Threads REQUIRED)
find_package(box2d 2.4 REQUIRED)  # the rigid bodies
find_package(SDL2 REQUIRED)  # the demo and its tests
find_package(SDL2_image REQUIRED)
find_package(SDL2_ttf REQUIRED)

# The race-check build runs the CPU phases on std::thread, which
# ThreadSanitizer sees (scheduler/parallel.h).
option(HETSIM_PARALLEL_STD_THREADS "Run CPU phases on std::thread instead of oneTBB" OFF)

# Warnings on for our own code. -ffp-contract=off: the host reference and the
# OpenCL kernels (which say FP_CONTRACT OFF) must round identically, so no
# fused multiply-adds may be formed behind our back.
add_library(hetsim_options INTERFACE)
target_compile_options(hetsim_options INTERFACE -Wall -Wextra -Wpedantic -Wshadow -ffp-contract=off)
target_compile_definitions(hetsim_options INTERFACE
  CL_HPP_TARGET_OPENCL_VERSION=300 CL_HPP_MINIMUM_OPENCL_VERSION=200 CL_HPP_ENABLE_EXCEPTIONS
  $<$<BOOL:${HETSIM_PARALLEL_STD_THREADS}>:HETSIM_PARALLEL_STD_THREADS>)

# Kernels: cl/*.cl embedded at build time, with the shared header inlined, so
# the library never looks for kernel files at run time.
set(HETSIM_KERNEL_SOURCES ${CMAKE_SOURCE_DIR}/cl/small_pipeline.cl ${CMAKE_SOURCE_DIR}/cl/large_pipeline.cl)
set(HETSIM_SHARED_HEADER ${CMAKE_SOURCE_DIR}/cl/hetsim_shared.h)


# Scene loading has no OpenCL dependency.
add_library(hetsim_scene STATIC host/scene.cpp)
target_include_directories(hetsim_scene PUBLIC ${CMAKE_SOURCE_DIR}/host)
target_link_libraries(hetsim_scene PUBLIC hetsim_options PRIVATE nlohmann_json::nlohmann_json)

enable_testing()
add_subdirectory(host)
add_subdirectory(tests)
add_subdirectory(bench)
add_subdirectory(demos)
