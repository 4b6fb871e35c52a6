#!/bin/bash
# Builds the libFuzzer targets (clang, ASan+UBSan) and runs each for a bounded
# time from the seed corpus in tests/fuzz/corpus/. Any crash fails the run; the
# reproducer is left in build/fuzz/artifacts/ (add it to the corpus and a
# regression test when fixing).
set -euo pipefail
cd "$(dirname "$0")/.."
SECS=${FUZZ_SECONDS:-32}
cmake --preset fuzz >/dev/null
cmake --build --preset fuzz
mkdir -p build/fuzz/artifacts
for t in raw_frame cal_file csv recording cdf; do
  work=$(mktemp -d)
  cp -r tests/fuzz/corpus/$t/. "$work/"
  echo "fuzz_$t: ${SECS}s"
  ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
    build/fuzz/tests/fuzz/fuzz_$t -max_total_time="$SECS" -max_len=8192 -timeout=10 -rss_limit_mb=2048 \
    -print_final_stats=1 -artifact_prefix=build/fuzz/artifacts/${t}- "$work" 2>&1 | tail -12
  rm -rf "$work"
done
