#!/usr/bin/python3
"""One L1 day to its daily L2 file (issue 36 item 6), one run: an L1 day of
FGL at 4 Hz for 24 h and FGH at 128 Hz for 2 h (the tests' CDF writer), with a
state file of the day, through

  ssl-only  fgmcal apply --profile spedas --out day.cdf           (one file per type, SSL)
  l2        fgmcal l2 --state ... --out-tree L2                   (every product, one file)
  l2 no-tone the same with --spin-tone off

best of R wall times each, interleaved, and the ratio l2 / ssl-only from the
same run; then a tree of D copies of the day (D days) with -j 1 (the day's
process using every CPU, as a user runs it), -j 1 with FGMCAL_THREADS=1 (one
core a day) and -j 2, and -j 2's rate over each. Prints two tables.

usage: bench/l2_day.py [--build build/release] [--reps R] [--days D]
"""
import argparse
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests", "support"))
sys.path.insert(0, os.path.join(HERE, "..", "tests", "tool"))
import cdf_py  # noqa: E402
import state_cdf  # noqa: E402

CAL = "2008-01-01T00:00:00Z 1.5 -2.25 3.5 0.0821 0.0041 -0.9961 0.0012 -0.9999 -0.0021 -0.9962 -0.0031 0.0849 3.0\n"
DAY0 = 1205107200.0  # 2008-03-10


def header(dt, code, filt):
    h = [0] * 16
    h[0], h[1] = (0x04, 0x60) if dt == "fgl" else (0x04, 0x61)
    h[13] = filt << 6
    h[14], h[15] = 0x88, 0x80 | code
    return h


def l1_day(path, day0):
    w = cdf_py.Writer(block_records=100000)
    for dt, rate, seconds, start in (("fgl", 4.0, 86400.0, 0.0), ("fgh", 128.0, 7200.0, 36000.0)):
        n, per = int(seconds * rate), int(64 * rate)
        times = [day0 + start + i / rate for i in range(n)]
        counts = [[int(132000 + 60000 * math.sin(2 * math.pi * t / 3.01 + c)) for c in range(3)] for t in times]
        hed_times = times[::per]
        heds = [header(dt, 0, 2) for _ in hed_times]
        w.var(f"tha_{dt}", cdf_py.CDF_INT4, [3], counts)
        w.var(f"tha_{dt}_time", cdf_py.CDF_DOUBLE, [], [[t] for t in times])
        w.var(f"tha_{dt}_hed", cdf_py.CDF_UINT1, [16], heds)
        w.var(f"tha_{dt}_hed_time", cdf_py.CDF_DOUBLE, [], [[t] for t in hed_times])
    os.makedirs(os.path.dirname(path), exist_ok=True)
    w.write(path)


def timed(cmd, env=None):
    t = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, env=env)
    return time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default="build/release")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--days", type=int, default=30)  # the 30 days
    a = ap.parse_args()
    fgmcal = os.path.join(a.build, "src", "fgmcal")
    with tempfile.TemporaryDirectory(prefix="fgmcal-bench-l2-") as d:
        tree = os.path.join(d, "in")
        cal_dir = os.path.join(tree, "tha", "l1", "fgm", "0000")
        os.makedirs(cal_dir)
        cal = os.path.join(cal_dir, "tha_fgmcal.txt")
        with open(cal, "w") as f:
            f.write(CAL)
        l1 = os.path.join(tree, "tha", "l1", "fgm", "2008", "tha_l1_fgm_20080310_v01.cdf")
        l1_day(l1, DAY0)
        syn = state_cdf.synth_segments(DAY0 - 86400.0 + 0.3, DAY0 + (a.days + 1) * 86400.0 - 0.3, period=3.01,
                                       spin_down=0.01, seed=2, day_files=True)
        ras = [(DAY0 - 86400.0 + 600.0 * i, 20.0 + 0.001 * i) for i in range((a.days + 2) * 144)]
        dec = [(t, 71.0 - 0.0005 * i) for i, (t, _) in enumerate(ras)]
        states = state_cdf.write_days(tree, "a", syn, spinras=ras, spindec=dec)
        day_states = [s for s in states if any(x in s for x in ("20080309", "20080310", "20080311"))]
        runs = {
            "ssl-only CDF (apply)": [fgmcal, "apply", "--cal", cal, "--in", l1, "--profile", "spedas", "--out",
                                     os.path.join(d, "ssl.cdf")],
            "l2, every product": [fgmcal, "l2", "--cal", cal, "--in", l1, "--state", ",".join(day_states),
                                  "--out-tree", os.path.join(d, "l2")],
            "l2, --spin-tone off": [fgmcal, "l2", "--cal", cal, "--in", l1, "--state", ",".join(day_states),
                                    "--out-tree", os.path.join(d, "l2b"), "--spin-tone", "off"],
            "ssl-only, --spin-tone off": [fgmcal, "apply", "--cal", cal, "--in", l1, "--profile", "spedas",
                                          "--spin-tone", "off", "--out", os.path.join(d, "ssl2.cdf")],
        }
        best = {k: float("inf") for k in runs}
        for _ in range(a.reps):
            for k, cmd in runs.items():
                best[k] = min(best[k], timed(cmd))
        # A tree of D days: the same day copied to each date.
        for k in range(1, a.days):
            day = time.strftime("%Y%m%d", time.gmtime(DAY0 + 86400.0 * k))
            shutil.copy(l1, l1.replace("20080310", day))
        # -j 1 as a user runs it (the day's process has every CPU: FGMCAL_THREADS unset),
        # -j 1 with one thread per day (what a day costs on one core), and -j 2; best of R,
        # interleaved.
        tree_t = {"1": float("inf"), "1, one thread": float("inf"), "2": float("inf")}
        last = time.strftime("%Y-%m-%d", time.gmtime(DAY0 + 86400.0 * (a.days - 1)))
        for _ in range(a.reps):
            for k in tree_t:
                out = os.path.join(d, "tree")
                shutil.rmtree(out, ignore_errors=True)
                env = {k2: v for k2, v in os.environ.items() if k2 != "FGMCAL_THREADS"}
                if "one thread" in k:
                    env["FGMCAL_THREADS"] = "1"
                tree_t[k] = min(tree_t[k], timed([fgmcal, "l2", "--tree", tree, "--out-tree", out, "--probes", "a",
                                                  "--from", "2008-03-10", "--to", last, "-j", k[0]], env))
    samples = 4 * 86400 + 128 * 7200
    print(f"one L1 day: FGL 4 Hz 24 h + FGH 128 Hz 2 h = {samples} samples; best of {a.reps}, interleaved")
    print(f"{'run':32s} {'s':>8s} {'M samples/s':>12s} {'/ ssl-only':>11s}")
    for k in runs:
        base = best["ssl-only, --spin-tone off" if "off" in k else "ssl-only CDF (apply)"]
        print(f"{k:32s} {best[k]:8.3f} {samples / best[k] / 1e6:12.3f} {best[k] / base:11.2f}")
    print(f"tree of {a.days} days, best of {a.reps}, interleaved")
    print(f"{'run':32s} {'s':>8s} {'s/day':>8s} {'-j 2 rate / this':>17s}")
    for k, t in tree_t.items():
        print(f"{'-j ' + k:32s} {t:8.2f} {t / a.days:8.3f} {t / tree_t['2']:17.2f}")


if __name__ == "__main__":
    main()
