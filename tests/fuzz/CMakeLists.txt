# The scene loader and the physics derivation as a fuzz target. With clang
# (HETSIM_BUILD_FUZZ, the sanitize preset) it runs under libFuzzer from the
# committed corpus/ for a bounded time (scripts/sanitize_check.sh). In every
# build, fuzz_scene_replay runs it once over the seeds and over the inputs
# the fuzzer once broke on (regressions/), as an ordinary test.
add_library(fuzz_scene_target OBJECT fuzz_scene.cpp)
target_link_libraries(fuzz_scene_target PUBLIC hetsim_host PRIVATE hetsim_options)

add_executable(fuzz_scene_replay replay_main.cpp)
target_link_libraries(fuzz_scene_replay PRIVATE fuzz_scene_target hetsim_options)
file(GLOB fuzz_inputs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/* ${CMAKE_CURRENT_SOURCE_DIR}/regressions/*)
add_test(NAME fuzz.replay COMMAND fuzz_scene_replay ${fuzz_inputs})
set_tests_properties(fuzz.replay PROPERTIES LABELS unit TIMEOUT 120)

if(HETSIM_BUILD_FUZZ)
  add_executable(fuzz_scene)
  target_link_libraries(fuzz_scene PRIVATE fuzz_scene_target)
  target_link_options(fuzz_scene PRIVATE -fsanitize=fuzzer)
endif()
