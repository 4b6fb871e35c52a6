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
  END {printf "== |B| over %d calibrated samples: %.4f .. %.4f nT (true field 53.6198 nT)\n", n, lo, hi}' "$OUT/tha_ssl.csv"
