#!/bin/bash
# The whole test suite: release build with warnings as errors + ctest, then the
# ASan+UBSan build + ctest, the TSan build on the threaded parts, and the demo.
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

stage "plain CMake (the default generator, what most people type): the layer check and fgmcal from a clean tree"
rm -rf build/plain
cmake -S . -B build/plain -DCMAKE_BUILD_TYPE=Release -DFGMCAL_BUILD_TESTS=OFF -DFGMCAL_BUILD_BENCH=OFF >/dev/null
cmake --build build/plain -j "$JOBS" --target fgmcal_layer_check fgmcal >/dev/null

stage "package: .deb built, installed, run from its unit's config, removed"
bash tests/package/test_deb.sh build/release

stage "asan+ubsan build"
cmake --preset asan -DFGMCAL_WERROR=ON >/dev/null
cmake --build --preset asan -j "$JOBS"
stage "asan+ubsan tests"
ctest --preset asan -j "$JOBS" -LE soak

stage "tsan build"
cmake --preset tsan -DFGMCAL_WERROR=ON >/dev/null
cmake --build --preset tsan -j "$JOBS" --target fgmcal_core_tests fgmcal_pipeline_tests fgmcald fgmcal fgm-sim fgm-sub fgm-record fgm-replay fgm-proxy fgm-archive fgmcal_proto_py
stage "tsan tests: ring buffer, pipeline, daemon end-to-end"
ctest --preset tsan -j "$JOBS" -R "SpscRing|CalWatcher|ReloadWatcher|DaemonConfig|daemon\\."

stage "fuzz: each libFuzzer target for ${FUZZ_SECONDS:-20}s"
bash tools/fuzz.sh

stage "demo (main job) on the release build"
FGMCAL_DEMO_DIR=build/demo bash tools/demo.sh
stage "all stages passed"
