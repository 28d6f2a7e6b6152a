#!/usr/bin/env bash
# Configures and builds Hetsim in ./build (Release, all cores).
set -euo pipefail
cd "$(dirname "$0")/.."
cmake --preset release >/dev/null
cmake --build --preset release -j "$(nproc)"
