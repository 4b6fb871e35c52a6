#!/bin/bash
# Builds the libFuzzer targets (clang, ASan+UBSan) and runs each for a bounded
# time from the seed corpus in tests/fuzz/corpus/. Any crash fails the run; the
# reproducer is left in build/fuzz/artifacts/ (add it to the corpus and a
# regression test when fixing).
set -euo pipefail
cd "$(dirname "$0")/.."
SECS=${FUZZ_SECONDS:-20}
cmake --preset fuzz >/dev/null
cmake --build --preset fuzz
mkdir -p build/fuzz/artifacts
# Each libFuzzer run is single-threaded: the targets run FUZZ_JOBS at a time
# (default the cores), each into its own log, printed in order when all are done.
JOBS=${FUZZ_JOBS:-$(nproc)}
logs=$(mktemp -d)
fuzz_one() {
  local t=$1 work
  work=$(mktemp -d)
  cp -r tests/fuzz/corpus/$t/. "$work/"
  ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
    build/fuzz/tests/fuzz/fuzz_$t -max_total_time="$SECS" -max_len=8192 -timeout=10 -rss_limit_mb=2048 \
    -print_final_stats=1 -artifact_prefix=build/fuzz/artifacts/${t}- "$work" >"$logs/$t.log" 2>&1
  echo $? >"$logs/$t.rc"
  rm -rf "$work"
}
targets=(raw_frame cal_file csv recording cdf http_request)
for t in "${targets[@]}"; do
  while [ "$(jobs -rp | wc -l)" -ge "$JOBS" ]; do wait -n || true; done
  fuzz_one "$t" &
done
wait
failed=0
for t in "${targets[@]}"; do
  rc=$(cat "$logs/$t.rc" 2>/dev/null || echo 1)
  echo "fuzz_$t: ${SECS}s (exit $rc)"
  tail -12 "$logs/$t.log"
  [ "$rc" -eq 0 ] || failed=1
done
rm -rf "$logs"
exit $failed
