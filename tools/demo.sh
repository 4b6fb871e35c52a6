#!/bin/bash
# Demo on the embedded default: build a THA cal record from the pre-flight tables
# (with the documented section-4 assumptions for the values the document does
# not print) and calibrate the bundled raw sample file into SSL.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${FGMCAL_BIN:-build/release}
OUT=${FGMCAL_DEMO_DIR:-out/demo}
mkdir -p "$OUT"
"$BIN/src/fgmcal" build --components deploy/preflight/tha.toml \
  --overlay deploy/preflight/assumed/tha_section4.toml --out "$OUT/tha_fgmcal.txt"
echo "== cal record ($OUT/tha_fgmcal.txt)"; cat "$OUT/tha_fgmcal.txt"
"$BIN/src/fgmcal" apply --cal "$OUT/tha_fgmcal.txt" --in deploy/sample/tha_raw_sample.csv --out "$OUT/tha_ssl.csv"
echo "== first SSL vectors ($OUT/tha_ssl.csv)"; head -6 "$OUT/tha_ssl.csv"
awk -F, 'NR>1 && $2!="nan" {b=sqrt($2*$2+$3*$3+$4*$4); n++; if(n==1||b<lo)lo=b; if(b>hi)hi=b}
  END {printf "== |B| over %d calibrated samples: %.4f .. %.4f nT (true field 53.6198 nT)\n", n, lo, hi
       # The main job checks itself: a right calibration gives the true |B| to the quantisation error.
       if (n < 100 || lo < 53.6198 - 0.01 || hi > 53.6198 + 0.01) { print "demo: |B| is not the true field"; exit 1 }}' \
  "$OUT/tha_ssl.csv"

# Streaming: fgmcald on the embedded default config (loopback tcp 7600 in, 7601 out),
# fed by fgm-sim with counts from the inverse chain of the same cal file.
mkdir -p "$OUT/cal"
cp "$OUT/tha_fgmcal.txt" "$OUT/cal/tha_fgmcal.txt"
echo "== fgmcald (embedded default config) <- fgm-sim, -> fgm-sub and fgm-archive (HAPI on 127.0.0.1:7602)"
"$BIN/daemon/fgmcald" --cal-dir "$OUT/cal" --stats-interval 1 >"$OUT/fgmcald.log" 2>&1 &
DAEMON=$!
rm -f "$OUT"/fgm-archive.db*
"$BIN/tools/fgm-archive" --db "$OUT/fgm-archive.db" >"$OUT/fgm-archive.log" 2>&1 &
ARCHIVE=$!
trap 'kill $DAEMON $ARCHIVE 2>/dev/null || true' EXIT
sleep 0.5
"$BIN/tools/fgm-sub" --count 12 --duration 20 2> >(tee "$OUT/fgm-sub.err" >&2) &
SUB=$!
sleep 0.5
"$BIN/tools/fgm-sim" --probe tha --cal-dir "$OUT/cal" --rate 4 --filter 2 --samples-per-frame 16 \
  --frames 12 --speed 40 --field -18.25 42.5 -27.125
wait $SUB
sleep 1
grep -q "received 12 frames" "$OUT/fgm-sub.err" || { echo "demo: fgm-sub did not receive the 12 frames"; exit 1; }
# The archive's HAPI server: the catalog and the first calibrated rows, read
# with nothing but the Python standard library.
/usr/bin/python3 - <<'PY'
import json, sys, urllib.request
base = "http://127.0.0.1:7602/hapi"
cat = json.load(urllib.request.urlopen(base + "/catalog"))
ids = [d["id"] for d in cat["catalog"]]
print("== HAPI catalog:", ", ".join(ids))
info = json.load(urllib.request.urlopen(base + "/info?dataset=tha_fgl_ssl"))
rows = urllib.request.urlopen(f"{base}/data?dataset=tha_fgl_ssl&start={info['startDate']}&stop={info['stopDate']}")
rows = rows.read().decode().splitlines()
print(f"== HAPI data tha_fgl_ssl {info['startDate']} .. {info['stopDate']}: {len(rows)} rows; first three:")
print("\n".join(rows[:3]))
print("== live page: http://127.0.0.1:7602/ (while fgm-archive runs)")
sys.exit(0 if "tha_fgl_ssl" in ids and len(rows) == 12 * 16 else 1)  # every sample of the 12 frames
PY
kill -TERM $DAEMON $ARCHIVE
wait $DAEMON
wait $ARCHIVE
trap - EXIT
echo "== fgmcald log"; cat "$OUT/fgmcald.log"
echo "== fgm-archive log"; cat "$OUT/fgm-archive.log"
