#!/usr/bin/env bash
# OpenCL checks of the kernels and of the host's API use: the release CLI
# (build/hetsim, scripts/build.sh) runs small scenes (tests/oclgrind/) in the
# gpu and hetero modes under Oclgrind, Debian's `oclgrind`, an OpenCL
# interpreter that it preloads in place of the ICD loader, so its simulator
# is the only device the run sees. --check-api reports invalid API calls,
# --data-races races between work-items (and work-groups), and every read
# or write out of a buffer's bounds is reported whatever the options.
# Fails on any Oclgrind report, on a non-zero exit of hetsim, on a run that
# did not take the path it is there for (particles leaving the domain), and
# on a kernel of cl/*.cl that no run enqueued (from --inst-counts).
# docs/reliability.md, "Kernel checks".
set -euo pipefail
cd "$(dirname "$0")/.."
hetsim=build/hetsim
kernel_test=Kernels.FluidPassesMatchTheHostBitForBit
for built in "$hetsim" build/tests/hetsim_tests; do
  [[ -x $built ]] || { echo "oclgrind check: $built is not built (run scripts/build.sh)" >&2; exit 1; }
done
command -v oclgrind >/dev/null || { echo "oclgrind check: oclgrind is not installed (apt-get install oclgrind)" >&2; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# scene (tests/oclgrind/), steps, what the report must show ("leaves": some
# particles left the domain), then hetsim's options. Together they enqueue
# every kernel hetsim has (checked below): the granular pipeline, with
# neighbour lists (the device's default) and without (granular_grid), with walls
# that rock, rigid bodies and large particles (on the device in the gpu mode,
# on the pool in the hetero mode), Z-order sorting (the device's permute),
# both memory modes, and the fluid's pbf passes alone, coupled with large
# particles and with bodies, and the sph solver's (35 steps: its particles
# move a tenth of their radius a step and are counted outside one cell past
# the domain).
runs=(
  "granular_grid 10 leaves --mode gpu"
  "granular 10 leaves --mode hetero --memory shared"
  "granular 10 leaves --mode hetero --memory copy --sort incremental"
  "granular 10 leaves --mode hetero --memory shared --sort full"
  "fluid_pbf 10 leaves --mode gpu"
  "fluid_pbf 10 leaves --mode hetero --memory copy --sort incremental"
  "fluid_pbf_large 10 - --mode hetero --memory shared"
  "fluid_pbf_large 10 - --mode gpu"
  "fluid_pbf_bodies 10 - --mode gpu"
  "fluid_pbf_bodies 10 - --mode hetero --memory copy --sort full"
  "fluid_sph 35 leaves --mode hetero --memory shared"
  "fluid_sph 35 leaves --mode gpu"
)

# Runs without --inst-counts: Oclgrind 21.10's instruction counter crashes
# (a segfault in InstructionCounter::getOpcodeName, inside LLVM's
# Value::getName) on the gpu mode with neighbour lists; the kernels it runs
# are counted by the runs above.
uncounted_runs=(
  "granular 10 leaves --mode gpu"
)

failed=0
start_all=$SECONDS
counts=(--inst-counts)
# check LABEL EXPECT REPORT COMMAND...: runs COMMAND under oclgrind and
# prints one line with its time; REPORT is the run's --report (or "-").
check() {
  local label=$1 expect=$2 report=$3
  shift 3
  local run="$work/$((++run_count))" rc=0 problem=""
  local start=${EPOCHREALTIME/./}
  oclgrind --check-api --data-races "${counts[@]}" --max-errors 20 --log "$run.log" "$@" >"$run.counts" 2>"$run.err" ||
    rc=$?
  local micros=$((${EPOCHREALTIME/./} - start))
  if [[ $rc -ne 0 ]]; then
    problem="exited $rc"
  elif [[ -s $run.log ]]; then
    # Each of Oclgrind's messages starts at the margin; its details are indented.
    problem="oclgrind reported $(grep -c '^[^[:space:]]' "$run.log" || true) message(s)"
  elif [[ $report != - ]] && ! grep -q '"backend": ".*Oclgrind Simulator' "$report"; then
    problem="the run was not on Oclgrind's device"
  elif [[ $expect == leaves ]] && grep -q '"max_small": 0' "$report"; then
    problem="no small particle left the domain"
  fi
  local seconds="$((micros / 1000000)).$((micros / 100000 % 10))"
  if [[ -n $problem ]]; then
    failed=1
    printf 'FAIL %-70s %5s s  %s\n' "$label" "$seconds" "$problem"
    awk 'FNR <= 40 { print "    " $0 }' "$run.log" "$run.err"
  else
    printf 'ok   %-70s %5s s\n' "$label" "$seconds"
  fi
}
run_count=0
# run_scene ENTRY [NOTE]: one entry of runs (scene steps expect options).
run_scene() {
  local scene steps expect options report
  read -r scene steps expect options <<<"$1"
  report="$work/report$((run_count + 1)).json"
  # shellcheck disable=SC2086  # options are words
  check "$scene --steps $steps $options${2:-}" "$expect" "$report" \
    "$hetsim" run "tests/oclgrind/$scene.json" --steps "$steps" $options --quiet --report "$report"
}
for entry in "${runs[@]}"; do run_scene "$entry"; done
counts=()
for entry in "${uncounted_runs[@]}"; do run_scene "$entry" " (no --inst-counts)"; done
counts=(--inst-counts)
# fluid_xsph, the XSPH pass alone, is enqueued only by this test (hetsim's
# step runs XSPH inside fluid_finish and its coupled forms).
check "hetsim_tests $kernel_test" - - build/tests/hetsim_tests --gtest_filter="$kernel_test"

# Every kernel of cl/*.cl, against those the runs enqueued.
grep -ho '__kernel void [a-z_0-9]*' cl/*.cl | sed 's/__kernel void //' | sort -u >"$work/kernels"
cat "$work"/*.counts | sed -n "s/^Instructions executed for kernel '\(.*\)':$/\1/p" | sort -u >"$work/enqueued"
missing=$(comm -23 "$work/kernels" "$work/enqueued" | tr '\n' ' ')
echo "kernels enqueued: $(wc -l <"$work/enqueued") of $(wc -l <"$work/kernels") in cl/*.cl"
if [[ -n $missing ]]; then
  failed=1
  echo "FAIL no run enqueued: $missing"
fi
echo "oclgrind check: $run_count runs in $((SECONDS - start_all)) s"
if [[ $failed -ne 0 ]]; then
  echo "oclgrind check: FAILED" >&2
  exit 1
fi
echo "oclgrind check: no report from oclgrind"
