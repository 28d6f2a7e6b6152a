find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(hetsim_tests
  test_support.cpp test_scene.cpp test_kernels.cpp test_pipeline.cpp test_physics.cpp test_run_errors.cpp
  test_cli.cpp test_modes.cpp test_zorder.cpp test_profile.cpp test_bodies.cpp)
target_link_libraries(hetsim_tests PRIVATE hetsim_apps hetsim_scheduler hetsim_options nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(hetsim_tests PRIVATE
  HETSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" HETSIM_CLI="$<TARGET_FILE:hetsim_cli>")
add_dependencies(hetsim_tests hetsim_cli)

# PoCL aborts when its cache directory cannot be created: give every test a
# writable one inside the build tree.
set(HETSIM_TEST_ENV "POCL_CACHE_DIR=${PROJECT_BINARY_DIR}/pocl-cache")
gtest_discover_tests(hetsim_tests PROPERTIES ENVIRONMENT "${HETSIM_TEST_ENV}" DISCOVERY_TIMEOUT 60)

# No OpenCL platform at all: the CLI must say what to install.
add_test(NAME cli.no_opencl_platform COMMAND hetsim_cli devices)
set_tests_properties(cli.no_opencl_platform PROPERTIES
  ENVIRONMENT "OCL_ICD_VENDORS=${PROJECT_BINARY_DIR}/no-icd-here;${HETSIM_TEST_ENV}"
  PASS_REGULAR_EXPRESSION "no OpenCL platform found.*pocl-opencl-icd")

if(TARGET wavemachine)
  find_package(SDL2 REQUIRED)
  find_package(SDL2_image REQUIRED)
  find_package(GIF REQUIRED)
  # The demo, headless (its own executable: it needs SDL2_image and giflib to read frames).
  add_executable(demo_tests test_demo.cpp)
  target_link_libraries(demo_tests PRIVATE SDL2::SDL2 SDL2_image::SDL2_image GIF::GIF GTest::gtest_main)
  target_compile_definitions(demo_tests PRIVATE
    HETSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" HETSIM_WAVEMACHINE="$<TARGET_FILE:wavemachine>")
  add_dependencies(demo_tests wavemachine)
  gtest_discover_tests(demo_tests PROPERTIES ENVIRONMENT "${HETSIM_TEST_ENV}" DISCOVERY_TIMEOUT 60)
endif()

# The floors: no file includes one from a floor above it (scripts/check_layers.py).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME layers COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/scripts/check_layers.py ${PROJECT_SOURCE_DIR})
