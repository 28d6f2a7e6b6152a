#!/usr/bin/env bash
# Data-race check of the host code: the cpu and hetero paths under
# ThreadSanitizer. The CPU phases run on std::thread here
# (HETSIM_PARALLEL_STD_THREADS), since Debian's libtbb is not instrumented and
# its synchronisation would be invisible to the sanitizer.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake --preset tsan >/dev/null
cmake --build --preset tsan -j "$(nproc)"
mkdir -p build-tsan/pocl-cache
POCL_CACHE_DIR="$PWD/build-tsan/pocl-cache" TSAN_OPTIONS="halt_on_error=1 exitcode=66" \
  ./build-tsan/tests/race_tests \
  --gtest_filter='Determinism.*:Merge.*:OwnedChunks.*:NeighbourLists.LargeParticlesInMotionRebuildThePoolsLists:ControlThread.*:Modes/EveryMode.MatchesTheReferenceBitForBitOnRandomScenes/hetero*:Modes/EveryMode.MatchesTheReferenceBitForBitOnRandomScenes/cpu*:Modes/WithSorting.*:Bodies.EveryModeMatchesTheReferenceBitForBit:FluidDeterminism.*:FluidCoupling.CpuMatchesTheReferenceBitForBitAtAnyThreadCount:FluidBodies.CpuMatchesTheReferenceBitForBitAtAnyThreadCount:FluidBodies.ZOrderSortingGivesTheUnsortedBitsById:Fluid.ZOrderSortingGivesTheUnsortedBitsById:FluidDevice.EveryModeGivesTheReferenceBitsWithThrownDisksInARockingTank'
echo "race check: no data race reported"
