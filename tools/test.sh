#!/bin/bash
# The whole test suite: release build with warnings as errors + ctest, then the
# ASan+UBSan build + ctest. Later stages (TSan, fuzz) are added by their issues.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
JOBS=${JOBS:-$(nproc)}
stage() { echo; echo "==== $* ($(date -u +%H:%M:%S))"; }

stage "release build (-Werror)"
cmake --preset release -DFGMCAL_WERROR=ON >/dev/null
cmake --build --preset release -j "$JOBS"
stage "release tests"
ctest --preset release -j "$JOBS"

stage "asan+ubsan build"
cmake --preset asan -DFGMCAL_WERROR=ON >/dev/null
cmake --build --preset asan -j "$JOBS"
stage "asan+ubsan tests"
ctest --preset asan -j "$JOBS"

stage "demo (main job) on the release build"
FGMCAL_DEMO_DIR=build/demo bash tools/demo.sh
stage "all stages passed"
