#!/usr/bin/python3
"""End-to-end benchmark of fgmcald against its null forwarder, in the same run.

For each transport (ipc://, tcp://127.0.0.1) and each daemon mode (calibrating,
--null-forwarder) it starts a fresh daemon and runs fgm-bench:
  throughput at 128, 1024, 4096 samples per frame (as fast as back-pressure allows;
  median of three interleaved runs),
  latency at nominal load (5 probes x 128 Hz, one 128-sample frame a second per probe),
  10x and 100x that.
Prints a table with the daemon/null ratios. Bounded: a few minutes in total.

usage: bench/run_e2e.py [BUILD_DIR] [--profiles]   (default build/release)
  --profiles: only the spedas-vs-seed profile comparison (DAC correction cost end to end)
"""
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time

ARGS = [a for a in sys.argv[1:] if not a.startswith("--")]
BUILD = ARGS[0] if ARGS else "build/release"
REC = "2020-01-01T00:00:00Z 3.61 11.00 5.35 0.08291 -0.0032 -0.99635 -0.00041 -1 0.00116 -0.99654 -0.00292 -0.08448 3.0\n"


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def endpoints(transport, tmp, tag):
    if transport == "ipc":
        return f"ipc://{tmp}/{tag}_in", f"ipc://{tmp}/{tag}_out"
    return f"tcp://127.0.0.1:{free_port()}", f"tcp://127.0.0.1:{free_port()}"


def run_case(transport, null, tmp, bench_args, profile=None):
    tag = f"{transport}{'_null' if null else ''}_{int(time.time() * 1e6)}"
    inp, out = endpoints(transport, tmp, tag)
    args = [f"{BUILD}/daemon/fgmcald", "--input", inp, "--input-bind", "--output", out, "--cal-dir", f"{tmp}/cal",
            "--log-level", "warn", "--max-samples", "8192", "--stats-interval", "60"]
    if null:
        args.append("--null-forwarder")
    if profile:
        args += ["--profile", profile]
    d = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(0.4)
    try:
        p = subprocess.run([f"{BUILD}/bench/fgm-bench", "--input", inp, "--output", out, *bench_args],
                           capture_output=True, text=True, timeout=300)
        return json.loads(p.stdout.strip().splitlines()[-1])
    finally:
        d.send_signal(signal.SIGTERM)
        d.wait(30)


def profiles(tmp):
    """Throughput of the spedas profile (DAC correction on) against the seed
    profile, ipc, interleaved, median of three; on the default small field
    (far below the DAC threshold, as most of an orbit) and on --perigee counts."""
    print(f"{'profiles':<11}{'field':<10}{'size':>6}  {'seed':>16}  {'spedas':>16}  ratio")
    for field in ("quiet", "perigee"):
        for n, frames in ((128, 40000), (4096, 4000)):
            runs = {"seed": [], "spedas": []}
            for _ in range(3):
                for prof in ("seed", "spedas"):
                    extra = ["--perigee"] if field == "perigee" else []
                    res = run_case("ipc", False, tmp, ["--mode", "throughput", "--samples", str(n),
                                                       "--frames", str(frames), *extra], profile=prof)
                    runs[prof].append(res["samples_per_s"] if res["received"] == frames else 0)
            med = {k: sorted(v)[1] for k, v in runs.items()}
            print(f"{'throughput':<11}{field:<10}{n:>6}  {med['seed'] / 1e6:>10.1f} M sa/s  "
                  f"{med['spedas'] / 1e6:>10.1f} M sa/s  {med['spedas'] / med['seed']:.2f}", flush=True)


def main():
    tmp = tempfile.mkdtemp(prefix="fgmcal-bench-")
    os.makedirs(f"{tmp}/cal")
    for p in ("tha", "thb", "thc", "thd", "the"):
        with open(f"{tmp}/cal/{p}_fgmcal.txt", "w") as f:
            f.write(REC)
    if "--profiles" in sys.argv:
        profiles(tmp)
        return
    rows = []
    for transport in ("ipc", "tcp"):
        for n, frames in ((128, 40000), (1024, 12000), (4096, 4000)):
            runs = {False: [], True: []}
            for _ in range(3):  # interleaved, median of three: the machine is shared and noisy
                for null in (False, True):
                    res = run_case(transport, null, tmp, ["--mode", "throughput", "--samples", str(n),
                                                          "--frames", str(frames)])
                    runs[null].append(res["samples_per_s"] if res["received"] == frames else 0)
            med = {k: sorted(v)[1] for k, v in runs.items()}
            rows.append(("throughput", transport, n, med[False], med[True]))
        for load in (1, 10, 100):
            r = {}
            for null in (False, True):
                r[null] = run_case(transport, null, tmp, ["--mode", "latency", "--samples", "128",
                                                          "--frames-per-second", str(5 * load),
                                                          "--seconds", str(20 if load == 1 else 10)])
            rows.append(("latency", transport, load, r[False], r[True]))
    print(f"{'kind':<11}{'transport':<10}{'size/load':>10}  {'fgmcald':>36}  {'null forwarder':>36}  ratio")
    for kind, tr, k, a, b in rows:
        if kind == "throughput":
            print(f"{kind:<11}{tr:<10}{k:>10}  {a / 1e6:>28.1f} M sa/s  {b / 1e6:>28.1f} M sa/s  "
                  f"{a / b if b else 0:.2f}")
        else:
            fa = f"p50 {a['p50_us']:.0f} p99 {a['p99_us']:.0f} p99.9 {a['p999_us']:.0f} us"
            fb = f"p50 {b['p50_us']:.0f} p99 {b['p99_us']:.0f} p99.9 {b['p999_us']:.0f} us"
            print(f"{kind:<11}{tr:<10}{str(k) + 'x':>10}  {fa:>36}  {fb:>36}  "
                  f"p99 {a['p99_us'] / b['p99_us'] if b['p99_us'] else 0:.2f}  (n={a['received']}/{b['received']})")


if __name__ == "__main__":
    main()
