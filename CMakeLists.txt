cmake_minimum_required(VERSION 3.25)
project(hetsim VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Built on its own, everything is on; as a subproject (add_subdirectory),
# only the library and the CLI.
string(COMPARE EQUAL "${CMAKE_SOURCE_DIR}" "${PROJECT_SOURCE_DIR}" HETSIM_IS_TOP_LEVEL)
option(HETSIM_BUILD_TESTS "Build the tests (needs GoogleTest)" ${HETSIM_IS_TOP_LEVEL})
option(HETSIM_BUILD_DEMOS "Build the WaveMachine demo (needs SDL2, SDL2_image, SDL2_ttf)" ${HETSIM_IS_TOP_LEVEL})
option(HETSIM_BUILD_BENCH "Build the benchmarks" ${HETSIM_IS_TOP_LEVEL})
option(HETSIM_BUILD_PYTHON "Build the Python module hetsim (needs pybind11)" ${HETSIM_IS_TOP_LEVEL})
# The race-check build runs the CPU phases on std::thread, which
# ThreadSanitizer sees (scheduler/parallel.h).
# The libFuzzer target (tests/fuzz/): clang only, in the sanitize preset.
option(HETSIM_BUILD_FUZZ "Build the scene-loader fuzz target (needs clang's libFuzzer)" OFF)
option(HETSIM_PARALLEL_STD_THREADS "Run CPU phases on std::thread instead of oneTBB" OFF)
# The instruction set our own code is compiled for (-march=...); empty, the
# default, leaves the compiler's (a binary for any x86-64). native compiles
# for the building machine: 9 % fewer instructions a step at x86-64-v3, but
# not a faster step on this project's VM (the 1M bed 1.06-1.09x as long;
# docs/performance.md, "Compiled for the machine").
# The bits are the same either way (-ffp-contract=off below).
set(HETSIM_ARCH "" CACHE STRING "-march= for Hetsim's own code (empty: the compiler's default; native: this machine)")

find_package(OpenCL REQUIRED)
find_package(TBB REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
find_package(box2d 2.4 REQUIRED)  # the rigid bodies

# The Python module is a shared library that takes in the static floors, so
# they are compiled position-independent then.
if(HETSIM_BUILD_PYTHON)
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
endif()

# Warnings on for our own code. -ffp-contract=off: the host reference and the
# OpenCL kernels (which say FP_CONTRACT OFF) must round identically, so no
# fused multiply-adds may be formed behind our back. Linked PRIVATE: a
# consumer's flags are its own.
add_library(hetsim_options INTERFACE)
target_compile_options(hetsim_options INTERFACE -Wall -Wextra -Wpedantic -Wshadow -ffp-contract=off)
if(NOT HETSIM_ARCH STREQUAL "")
  include(CheckCXXCompilerFlag)
  # One cached answer per value: a hash, since an identifier made of the
  # value would map x86-64 and x86_64 (which GCC refuses) to one name.
  string(MD5 hetsim_arch_hash "${HETSIM_ARCH}")
  set(hetsim_arch_check "HETSIM_ARCH_${hetsim_arch_hash}_SUPPORTED")
  check_cxx_compiler_flag("-march=${HETSIM_ARCH}" ${hetsim_arch_check})
  if(NOT ${hetsim_arch_check})
    message(FATAL_ERROR "HETSIM_ARCH=${HETSIM_ARCH}: ${CMAKE_CXX_COMPILER} does not accept -march=${HETSIM_ARCH}. "
                        "Set -DHETSIM_ARCH= (empty) for the compiler's default, or name an architecture it knows.")
  endif()
  target_compile_options(hetsim_options INTERFACE "-march=${HETSIM_ARCH}")
endif()

# The floors, bottom to top; each links only downward (scripts/check_layers.py
# checks the includes).
add_subdirectory(cl)         # hetsim_cl: headers shared by host code and kernels
add_subdirectory(host)       # hetsim_host: scenes, physics, reference, OpenCL runtime and pipelines
add_subdirectory(scheduler)  # hetsim_scheduler: steppers, control thread, pool, sorting
add_subdirectory(api)        # hetsim (hetsim::hetsim): the Simulation facade, include/hetsim/
add_subdirectory(apps)       # hetsim_outputs, hetsim_apps and the hetsim CLI
if(HETSIM_BUILD_PYTHON)
  add_subdirectory(python)   # the Python module hetsim (README.md, "Python")
endif()

if(HETSIM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(HETSIM_BUILD_DEMOS)
  add_subdirectory(demos)
endif()
if(HETSIM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

include(cmake/install.cmake)
