#!/usr/bin/python3
"""CDF in and out against CSV in and out (issue 23 item 7), one run, same data:
an FGH day-part of N samples (default 2 M, 128 Hz, one header per 96-sample
packet) as the mission's L1 CDF (written by tests/support/cdf_py.py) and as the
raw CSV with the same rows (the header's state on each row), calibrated by
`fgmcal apply --profile seed` into CSV and into CDF. Best of 3 wall times;
ratios to CSV -> CSV from the same run.

usage: bench/cdf_e2e.py [--fgmcal build/release/src/fgmcal] [--samples N]
"""
import argparse
import math
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests", "support"))
import cdf_py  # noqa: E402

CAL = "2020-01-01T00:00:00Z 1.5 -2.25 3.5 0.0821 0.0041 -0.9961 0.0012 -0.9999 -0.0021 -0.9962 -0.0031 0.0849 3.0\n"


def make_inputs(d, n):
    t0 = 1577836800.0 + 3600
    times = [t0 + i / 128.0 for i in range(n)]
    counts = [[int(9000 * math.sin(i * 0.0164)), int(9000 * math.cos(i * 0.0164)), 1200 + (i % 7)] for i in range(n)]
    heds, hed_times = [], []
    for k in range(0, n, 96):
        heds.append([0x04, 0x61] + [0] * 11 + [0x80, 0x88, 0x80])
        hed_times.append(times[k])
    w = cdf_py.Writer(block_records=65536)
    w.var("tha_fgh", cdf_py.CDF_INT4, [3], counts)
    w.var("tha_fgh_time", cdf_py.CDF_DOUBLE, [], [[t] for t in times])
    w.var("tha_fgh_hed", cdf_py.CDF_UINT1, [16], heds)
    w.var("tha_fgh_hed_time", cdf_py.CDF_DOUBLE, [], [[t] for t in hed_times])
    l1 = os.path.join(d, "tha_l1_fgm_20200101_v01.cdf")
    w.write(l1)
    csv = os.path.join(d, "raw.csv")
    with open(csv, "w") as f:
        f.write("time,b1,b2,b3,datatype,rate_hz,range,mode,filter\n")
        f.writelines(f"{t!r},{b[0]},{b[1]},{b[2]},fgh,128,8,0,0\n" for t, b in zip(times, counts))
    return l1, csv


def best(cmd, reps=3):
    out = []
    for _ in range(reps):
        t = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        out.append(time.perf_counter() - t)
    return min(out)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--fgmcal", default="build/release/src/fgmcal")
    ap.add_argument("--samples", type=int, default=2_000_000)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="fgmcal-cdfbench-") as d:
        cal = os.path.join(d, "tha_fgmcal.txt")
        with open(cal, "w") as f:
            f.write(CAL)
        l1, csv = make_inputs(d, a.samples)
        base = [a.fgmcal, "apply", "--cal", cal, "--profile", "seed"]
        cases = [("CSV -> CSV", csv, "o.csv", []), ("L1 CDF -> CSV", l1, "o.csv", ["--datatype", "fgh"]),
                 ("L1 CDF -> CDF", l1, "o.cdf", ["--datatype", "fgh"]), ("CSV -> CDF", csv, "o.cdf", [])]
        rows = []
        for name, src, out, extra in cases:
            rows.append((name, best(base + ["--in", src, "--out", os.path.join(d, out)] + extra)))
        ref = rows[0][1]
        print(f"{a.samples} FGH samples; L1 file {os.path.getsize(l1) / 1e6:.1f} MB, CSV {os.path.getsize(csv) / 1e6:.1f} MB")
        print(f"{'case':<16} {'seconds':>8} {'M rows/s':>9} {'vs CSV->CSV':>12}")
        for name, s in rows:
            print(f"{name:<16} {s:8.3f} {a.samples / s / 1e6:9.2f} {ref / s:11.2f}x")


if __name__ == "__main__":
    main()
