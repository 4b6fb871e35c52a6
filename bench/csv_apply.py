#!/usr/bin/python3
"""fgmcal apply CSV -> CSV against its I/O floor (issue 26 items 1-3), one run:
an FGH CSV of N rows (default 2 M, 128 Hz, a spinning field that never nears
a DAC threshold) calibrated under --profile seed and --profile spedas
--spin-tone off, and the same CSV through bench/csv_floor (parse and format
only, 1 and 2 threads). Best of R wall times each, interleaved; rates in
M rows/s and ratios to the 2-thread floor from the same run. With --base
BINARY the outputs of both profiles are compared with that binary's byte for
byte (bit-identical to an earlier build).

usage: bench/csv_apply.py [--build build/release] [--rows N] [--reps R] [--base OLD_FGMCAL]
"""
import argparse
import filecmp
import math
import os
import resource
import subprocess
import sys
import tempfile
import time

CAL = "2020-01-01T00:00:00Z 1.5 -2.25 3.5 0.0821 0.0041 -0.9961 0.0012 -0.9999 -0.0021 -0.9962 -0.0031 0.0849 3.0\n"


def make_csv(path, n):
    t0 = 1577836800.0 + 3600
    with open(path, "w") as f:
        f.write("time,b1,b2,b3,datatype,rate_hz,range,mode,filter\n")
        for i in range(n):
            f.write(f"{t0 + i / 128.0!r},{int(9000 * math.sin(i * 0.0164))},"
                    f"{int(9000 * math.cos(i * 0.0164))},{1200 + i % 7},fgh,128,8,0,0\n")


def timed(cmd):
    """(wall seconds, CPU seconds user + system) of one run."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    wall = time.perf_counter() - t
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default="build/release")
    ap.add_argument("--rows", type=int, default=2_000_000)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--base", help="an earlier fgmcal whose outputs must be the same bytes")
    a = ap.parse_args()
    fgmcal = os.path.join(a.build, "src", "fgmcal")
    floor = os.path.join(a.build, "bench", "csv_floor")
    with tempfile.TemporaryDirectory() as d:
        cal = os.path.join(d, "tha_fgmcal.txt")
        with open(cal, "w") as f:
            f.write(CAL)
        raw = os.path.join(d, "raw.csv")
        make_csv(raw, a.rows)

        def apply(binary, profile, out):
            extra = ["--spin-tone", "off"] if profile == "spedas" else []
            return [binary, "apply", "--cal", cal, "--in", raw, "--out", out, "--profile", profile] + extra

        cases = [
            ("floor, 1 thread", [floor, raw, os.path.join(d, "f1.csv"), "--threads", "1"]),
            ("floor, 2 threads", [floor, raw, os.path.join(d, "f2.csv"), "--threads", "2"]),
            ("apply seed", apply(fgmcal, "seed", os.path.join(d, "seed.csv"))),
            ("apply spedas", apply(fgmcal, "spedas", os.path.join(d, "spedas.csv"))),
        ]
        if a.base:
            cases.append(("base seed", apply(a.base, "seed", os.path.join(d, "base_seed.csv"))))
            cases.append(("base spedas", apply(a.base, "spedas", os.path.join(d, "base_spedas.csv"))))
        best = {name: math.inf for name, _ in cases}
        cpu = {name: math.inf for name, _ in cases}
        for _ in range(a.reps):
            for name, cmd in cases:
                w, c = timed(cmd)
                best[name] = min(best[name], w)
                cpu[name] = min(cpu[name], c)
        ref = best["floor, 2 threads"]
        print(f"{a.rows} FGH rows, {os.path.getsize(raw) / 1e6:.1f} MB in; best of {a.reps} (wall and CPU apart)")
        print("| case | seconds | M rows/s | / floor (2 threads) | CPU s | CPU / floor (2 threads) |")
        print("|---|---:|---:|---:|---:|---:|")
        for name, _ in cases:
            print(f"| {name} | {best[name]:.3f} | {a.rows / best[name] / 1e6:.2f} | {best[name] / ref:.2f}x "
                  f"| {cpu[name]:.3f} | {cpu[name] / cpu['floor, 2 threads']:.2f}x |")
        if a.base:
            for p in ("seed", "spedas"):
                same = filecmp.cmp(os.path.join(d, f"{p}.csv"), os.path.join(d, f"base_{p}.csv"), shallow=False)
                print(f"{p}: output {'identical to' if same else 'DIFFERS from'} {a.base}")
                if not same:
                    return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
