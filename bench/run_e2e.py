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
  --spin-tone: only the live spin-tone estimate's cost (spedas with and without it)
  --products: only the products' cost: SSL only against ssl+dsl+gse+gsm and spin fits (throughput and
              process CPU per sample, every product message received; and "all, ssl read": every product
              made and published while the client subscribes to the SSL frames only)
     --base DIR: with --products, also DIR/daemon/fgmcald (another build, e.g. the previous commit's),
              interleaved with this build's in every repetition (this build's fgm-bench for both)
     --runs N:  with --products, N repetitions (default 3), the median of each cell
  --bare:     only fgmcald against the bare forwarder (bench/bare_forwarder.cpp): throughput, process
              CPU per sample, latency p50 at 200 frames/s, idle CPU and wake-ups
"""
import json
import os
import signal
import socket
import shutil
import subprocess
import sys
import tempfile
import time

TMPS = []  # temporary directories, removed at exit

def option(name, default=None):
    """The value after `name` on the command line (default: absent)."""
    return sys.argv[sys.argv.index(name) + 1] if name in sys.argv[:-1] else default


ARGS = [a for i, a in enumerate(sys.argv[1:], 1)
        if not a.startswith("--") and sys.argv[i - 1] not in ("--base", "--runs")]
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


def run_case(transport, null, tmp, bench_args, profile=None, daemon_args=()):
    tag = f"{transport}{'_null' if null else ''}_{int(time.time() * 1e6)}"
    inp, out = endpoints(transport, tmp, tag)
    args = [f"{BUILD}/daemon/fgmcald", "--input", inp, "--input-bind", "--output", out, "--cal-dir", f"{tmp}/cal",
            "--log-level", "warn", "--max-samples", "8192", "--stats-interval", "60"]
    if null:
        args.append("--null-forwarder")
    if profile:
        args += ["--profile", profile]
    args += list(daemon_args)
    d = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(0.4)
    try:
        p = subprocess.run([f"{BUILD}/bench/fgm-bench", "--input", inp, "--output", out, *bench_args],
                           capture_output=True, text=True, timeout=300)
        return json.loads(p.stdout.strip().splitlines()[-1])
    finally:
        d.send_signal(signal.SIGTERM)
        d.wait(30)


def proc_cpu(pid):
    """utime + stime of a process, seconds, and its threads' context switches (wake-ups)."""
    with open(f"/proc/{pid}/stat") as f:
        v = f.read().rsplit(")", 1)[1].split()
    cpu = (int(v[11]) + int(v[12])) / os.sysconf("SC_CLK_TCK")
    sw = 0
    for t in os.listdir(f"/proc/{pid}/task"):
        with open(f"/proc/{pid}/task/{t}/status") as f:
            sw += sum(int(line.split()[1]) for line in f if "ctxt_switches" in line)
    return cpu, sw


def start_forwarder(kind, tmp):
    tag = f"{kind}_{int(time.time() * 1e6)}"
    inp, out = endpoints("ipc", tmp, tag)
    if kind == "bare":
        args = [f"{BUILD}/bench/bare-forwarder", "--input", inp, "--output", out]
    else:
        args = [f"{BUILD}/daemon/fgmcald", "--input", inp, "--input-bind", "--output", out, "--cal-dir", f"{tmp}/cal",
                "--log-level", "warn", "--max-samples", "8192", "--stats-interval", "60"]
    p = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(0.4)
    return p, inp, out


def bare(tmp):
    """fgmcald against the bare forwarder (issue 10): throughput and process CPU per
    sample at 128/1024/4096 samples a frame, latency p50 at 200 frames/s, idle CPU and
    wake-ups; ipc, interleaved, median of three."""
    print(f"{'bare':<11}{'size':>6}  {'fgmcald':>30}  {'bare forwarder':>30}  throughput  cpu/sample")
    for n, frames in ((128, 40000), (1024, 12000), (4096, 4000)):
        res = {"fgmcald": [], "bare": []}
        for _ in range(3):
            for kind in ("fgmcald", "bare"):
                p, inp, out = start_forwarder(kind, tmp)
                try:
                    c0, _ = proc_cpu(p.pid)
                    r = subprocess.run([f"{BUILD}/bench/fgm-bench", "--input", inp, "--output", out, "--mode",
                                        "throughput", "--samples", str(n), "--frames", str(frames)],
                                       capture_output=True, text=True, timeout=300)
                    c1, _ = proc_cpu(p.pid)
                    j = json.loads(r.stdout.strip().splitlines()[-1])
                    ok = j["received"] == frames
                    res[kind].append((j["samples_per_s"] if ok else 0, (c1 - c0) / (n * frames) * 1e9))
                finally:
                    p.send_signal(signal.SIGTERM)
                    p.wait(30)
        med = {k: (sorted(x[0] for x in v)[1], sorted(x[1] for x in v)[1]) for k, v in res.items()}
        a, b = med["fgmcald"], med["bare"]
        print(f"{'throughput':<11}{n:>6}  {a[0] / 1e6:>8.1f} M sa/s {a[1]:>7.1f} ns cpu/sa  "
              f"{b[0] / 1e6:>8.1f} M sa/s {b[1]:>7.1f} ns cpu/sa  {a[0] / b[0]:>10.2f}  {a[1] / b[1]:>10.2f}",
              flush=True)
    lat = {}
    for kind in ("fgmcald", "bare"):
        p, inp, out = start_forwarder(kind, tmp)
        try:
            r = subprocess.run([f"{BUILD}/bench/fgm-bench", "--input", inp, "--output", out, "--mode", "latency",
                                "--samples", "128", "--frames-per-second", "200", "--seconds", "10"],
                               capture_output=True, text=True, timeout=300)
            lat[kind] = json.loads(r.stdout.strip().splitlines()[-1])
        finally:
            p.send_signal(signal.SIGTERM)
            p.wait(30)
    print(f"{'latency':<11}{'200/s':>6}  p50 {lat['fgmcald']['p50_us']:.0f} us, p99 {lat['fgmcald']['p99_us']:.0f} us"
          f"   bare p50 {lat['bare']['p50_us']:.0f} us, p99 {lat['bare']['p99_us']:.0f} us   "
          f"p50 difference {lat['fgmcald']['p50_us'] - lat['bare']['p50_us']:.0f} us", flush=True)
    for kind in ("fgmcald", "bare"):
        p, _, _ = start_forwarder(kind, tmp)
        try:
            time.sleep(1.0)
            c0, s0 = proc_cpu(p.pid)
            t0 = time.time()
            time.sleep(10)
            c1, s1 = proc_cpu(p.pid)
            dt = time.time() - t0
            print(f"{'idle':<11}{kind:>14}  {100 * (c1 - c0) / dt:.2f}% of a core, {(s1 - s0) / dt:.1f} wake-ups/s",
                  flush=True)
        finally:
            p.send_signal(signal.SIGTERM)
            p.wait(30)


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


def spin_tone(tmp):
    """Throughput of the spedas profile with the live spin-tone estimate
    against the same profile without it (--spin-tone off), ipc, interleaved,
    median of three, on a spinning field with a continuous time axis (every
    chunk is fitted)."""
    print(f"{'spin tone':<11}{'size':>6}  {'off':>16}  {'live':>16}  ratio")
    for n, frames in ((128, 40000), (4096, 4000)):
        runs = {"off": [], "on": []}
        for _ in range(3):
            for st in ("off", "on"):
                res = run_case("ipc", False, tmp, ["--mode", "throughput", "--samples", str(n), "--frames", str(frames),
                                                   "--spinning", "--probes", "1"], profile="spedas",
                               daemon_args=["--spin-tone", st])
                runs[st].append(res["samples_per_s"] if res["received"] == frames else 0)
        med = {k: sorted(v)[1] for k, v in runs.items()}
        print(f"{'throughput':<11}{n:>6}  {med['off'] / 1e6:>10.1f} M sa/s  {med['on'] / 1e6:>10.1f} M sa/s  "
              f"{med['on'] / med['off']:.2f}", flush=True)


def products(tmp):
    """fgmcald with every product on (coordinates ssl, dsl, gse, gsm; spin fits;
    an attitude file) against SSL only, on the same spinning frames with a
    phase reference: throughput and the daemon's CPU per sample, ipc,
    interleaved, the median of --runs (3), the ratios the medians of each
    repetition's own; with --base, another build's daemon in the same
    repetitions."""
    att = f"{tmp}/att.csv"
    with open(att, "w") as f:
        f.write("time,spinras,spindec\n")
        for k in range(0, 200000, 60):
            f.write(f"{1.7e9 - 60 + k},{40 + k * 1e-5},{63 - k * 1e-6}\n")
    variants = {
        "ssl": None,
        "+dsl": '[output]\ncoordinates = ["ssl", "dsl"]\n',
        "+gse,gsm": f'[output]\ncoordinates = ["ssl", "gse", "gsm"]\n[attitude]\nfile = "{att}"\n',
        "+fgs": '[output]\nspin_fits = true\n',
        "all": f'[output]\ncoordinates = ["ssl", "dsl", "gse", "gsm"]\nspin_fits = true\n[attitude]\nfile = "{att}"\n',
        "all, ssl read": None,  # every product made and published; the client subscribes to the SSL frames only
    }
    args = {}
    for name, text in variants.items():
        args[name] = []
        if name == "all, ssl read":
            args[name] = args["all"]
        elif text:
            path = f"{tmp}/{name.strip('+').replace(',', '_')}.toml"
            with open(path, "w") as f:
                f.write(text)
            args[name] = ["--config", path]
    base_dir, reps = option("--base"), int(option("--runs", "3"))
    daemons = {"": BUILD} if not base_dir else {"base ": base_dir, "this ": BUILD}
    print(f"{'products':<10}{'size':>6}" + "".join(f"{k:>26}" for k in variants) + "   (M samples/s, ns CPU/sample; "
          "ratios to ssl)")
    for n, frames in ((128, 20000), (1024, 4000)):
        runs = {d: {k: [] for k in variants} for d in daemons}
        for _ in range(reps):  # interleaved, the median
            for d, build in daemons.items():
                for name in variants:
                    only_ssl = ["--subscribe", "th"] if name == "all, ssl read" else []
                    runs[d][name].append(run_cpu_case(tmp, ["--mode", "throughput", "--samples", str(n), "--frames",
                                                            str(frames), "--spinning", "--sun-pulse", "--probes", "1",
                                                            *only_ssl], args[name], frames, n, build))
        for d in daemons:
            # Each cell: the medians; the ratios are the medians of each repetition's ratios to its own
            # SSL-only run (run next to it: the machine's load moves less between the two).
            def mid(v):
                return sorted(v)[len(v) // 2]
            ssl = runs[d]["ssl"]
            cells = ""
            for v in runs[d].values():
                rate = mid([a[0] / b[0] if b[0] else 0.0 for a, b in zip(v, ssl)])
                cpu = mid([a[1] / b[1] for a, b in zip(v, ssl)])
                cells += f"{mid([a[0] for a in v]) / 1e6:>6.2f} {mid([a[1] for a in v]):>6.1f} ({rate:.2f} {cpu:.2f})"
            print(f"{d:<10}{n:>6}  {cells}", flush=True)


def run_cpu_case(tmp, bench_args, daemon_args, frames, n, daemon_build=None):
    """(samples/s, daemon CPU ns per sample) of one fgmcald run (daemon_build's fgmcald, default BUILD's)."""
    tag = f"cpu_{int(time.time() * 1e6)}"
    inp, out = endpoints("ipc", tmp, tag)
    d = subprocess.Popen([f"{daemon_build or BUILD}/daemon/fgmcald", "--input", inp, "--input-bind", "--output", out, "--cal-dir",
                          f"{tmp}/cal", "--log-level", "warn", "--max-samples", "8192", "--stats-interval", "60",
                          *daemon_args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(0.4)
    try:
        c0, _ = proc_cpu(d.pid)
        p = subprocess.run([f"{BUILD}/bench/fgm-bench", "--input", inp, "--output", out, *bench_args],
                           capture_output=True, text=True, timeout=300)
        c1, _ = proc_cpu(d.pid)
        res = json.loads(p.stdout.strip().splitlines()[-1])
        ok = res["received"] == frames
        return (res["samples_per_s"] if ok else 0.0, (c1 - c0) * 1e9 / (frames * n))
    finally:
        d.send_signal(signal.SIGTERM)
        d.wait(30)


def main():
    tmp = tempfile.mkdtemp(prefix="fgmcal-bench-")
    TMPS.append(tmp)
    os.makedirs(f"{tmp}/cal")
    for p in ("tha", "thb", "thc", "thd", "the"):
        with open(f"{tmp}/cal/{p}_fgmcal.txt", "w") as f:
            f.write(REC)
    if "--profiles" in sys.argv:
        profiles(tmp)
        return
    if "--spin-tone" in sys.argv:
        spin_tone(tmp)
        return
    if "--products" in sys.argv:
        products(tmp)
        return
    if "--bare" in sys.argv:
        bare(tmp)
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
    try:
        main()
    finally:  # the days of data (GBs) left in /tmp slowed the next runs' writes
        for d in TMPS:
            shutil.rmtree(d, ignore_errors=True)
