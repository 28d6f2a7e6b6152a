#!/usr/bin/env bash
# One clang build (the sanitize preset: AddressSanitizer, UndefinedBehavior-
# Sanitizer with float-cast-overflow, every report fatal, and libFuzzer's
# coverage) serves two checks:
#   1. the unit and command-line tests (ctest -L 'unit|cli'), the CLI's
#      bad-input corpus among them (cli.bad_inputs, on the sanitized CLI, where
#      any sanitizer report fails a case);
#   2. the scene loader's fuzz target, for FUZZ_SECONDS (default 60) from the
#      committed seeds (tests/fuzz/corpus/) and the shipped scenes.
# LeakSanitizer suppresses only third-party process-lifetime caches: PoCL's,
# LLVM's and fontconfig's (tests/sanitize/lsan.supp). Any report fails.
set -euo pipefail
cd "$(dirname "$0")/.."
fuzz_seconds=${FUZZ_SECONDS:-60}
cmake --preset sanitize >/dev/null
cmake --build --preset sanitize -j "$(nproc)" --target hetsim_tests hetsim_cli fuzz_scene fuzz_scene_replay

export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:exitcode=66:strict_string_checks=1:detect_stack_use_after_return=0"
export LSAN_OPTIONS="suppressions=$PWD/tests/sanitize/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:exitcode=67"
# Symbolised stacks in the reports, where LLVM 14 has its symbolizer.
symbolizer=/usr/lib/llvm-14/bin/llvm-symbolizer
if [ -x "$symbolizer" ]; then export ASAN_SYMBOLIZER_PATH="$symbolizer"; fi
mkdir -p build-sanitize/pocl-cache
export POCL_CACHE_DIR="$PWD/build-sanitize/pocl-cache"

started=$SECONDS
ctest --preset sanitize -j "$(nproc)"
echo "sanitize check: the unit and cli tests and the bad-input corpus clean under ASan+UBSan in $((SECONDS - started)) s"

# libFuzzer writes what it finds into the first directory: a scratch copy,
# so the committed seeds stay as they are. An input that breaks the loader
# is kept in build-sanitize/fuzz-work/artifacts/: fix the defect and commit
# the input to tests/fuzz/regressions/, which fuzz.replay runs in every build.
started=$SECONDS
work=build-sanitize/fuzz-work
rm -rf "$work" && mkdir -p "$work/corpus" "$work/artifacts"
./build-sanitize/tests/fuzz/fuzz_scene -max_total_time="$fuzz_seconds" -timeout=20 -rss_limit_mb=2048 \
  -max_len=4096 -dict=tests/fuzz/scene.dict -print_final_stats=1 -artifact_prefix="$work/artifacts/" \
  "$work/corpus" tests/fuzz/corpus scenes 2>"$work/log" || {
  tail -40 "$work/log"
  echo "sanitize check: the fuzzer found an input that breaks the loader: $(ls "$work/artifacts")" >&2
  exit 1
}
grep -E '^stat::number_of_executed_units|^#[0-9]+ +DONE' "$work/log" | tr '\n' ' '
echo
echo "sanitize check: ${fuzz_seconds} s of fuzzing found nothing (in $((SECONDS - started)) s)"
