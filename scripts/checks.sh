#!/usr/bin/env bash
# The checks beyond the test suite (docs/reliability.md, "Checks"), after
# scripts/build.sh: data races (ThreadSanitizer), memory errors, undefined
# behaviour and the bad-input corpus under clang's AddressSanitizer and
# UndefinedBehaviorSanitizer, a minute of fuzzing the scene loader, and the
# kernels and the host's OpenCL calls under Oclgrind. Stops at the first
# that fails.
set -euo pipefail
cd "$(dirname "$0")/.."
for check in oclgrind_check race_check sanitize_check; do
  started=$SECONDS
  bash "scripts/$check.sh"
  echo "checks: $check passed in $((SECONDS - started)) s"
done
