#!/usr/bin/python3
"""fgm-archive speed (issue 11 item 5), printed as a table.

1. Ingest against fgmcald's full end-to-end throughput: fgm-sim --max ->
   fgmcald -> one sink, a day of FGH (128 Hz, 11 059 200 samples in 10 800
   frames of 1024). The chain is loss-free (NODROP publishers), so a slow sink
   slows the chain: the ratio of the wall times with fgm-record (a bare sink:
   one write(2) a frame) and with fgm-archive is how far ingest keeps up.
   Interleaved, best of --runs.
2. HAPI data of that whole day in one request, binary and CSV: samples/s as
   the client receives them (Python reading 1 MiB chunks and discarding them).
   Binary against a raw socket copy of the same bytes, fetched in turn
   (--pairs times): the best of each, and the median of the pairs' ratios.
3. With --compare BUILD: that build's fgm-archive serves the same database,
   and the two are asked in turn, --pairs rounds of binary and 3 of CSV: the
   best and median of each and the median of the rounds' time ratios.

Usage: /usr/bin/python3 bench/archive_hapi.py [BUILD] [--runs N] [--pairs N] [--compare BUILD]
"""
import argparse
import http.client
import json
import os
import re
import sqlite3
import statistics
import shutil
import subprocess
import tempfile
import time

TMPS = []  # temporary directories, removed at exit

FRAMES, PER_FRAME, RATE = 10800, 1024, 128.0
START = "2027-01-15T00:00:00Z"


def exe(build, name):
    return os.path.join(build, "daemon" if name == "fgmcald" else "tools", name)


def write_cal(d):
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, "tha_fgmcal.txt"), "w") as f:
        f.write("2020-01-01T00:00:00Z 1.5 -2.0 0.25 0 0 -1 0 -1 0 -1 0 0 3.0\n")


def chain(build, tmp, tag, sink):
    """Runs sim -> fgmcald -> sink; returns seconds from the first frame sent to the last one stored."""
    cal = os.path.join(tmp, "cal")
    sim_ep, out_ep = f"ipc://{tmp}/{tag}_sim", f"ipc://{tmp}/{tag}_out"
    d = subprocess.Popen([exe(build, "fgmcald"), "--input", sim_ep, "--output", out_ep, "--cal-dir", cal,
                          "--stats-interval", "60"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        done, s = sink(out_ep)
        time.sleep(0.5)
        t0 = time.time()
        sim = subprocess.run([exe(build, "fgm-sim"), "--output", sim_ep, "--cal-dir", cal, "--probe", "tha",
                              "--datatype", "fgh", "--samples-per-frame", str(PER_FRAME), "--frames", str(FRAMES),
                              "--start", START, "--max", "--quiet", "--wait-subscribers", "10"],
                             stderr=subprocess.DEVNULL, timeout=600)
        assert sim.returncode == 0
        done()
        return time.time() - t0, s
    finally:
        d.terminate()
        d.wait(30)


def record_sink(tmp, tag):
    def start(out_ep):
        path = os.path.join(tmp, f"{tag}.fgmrec")
        p = subprocess.Popen([exe(BUILD, "fgm-record"), "--input", out_ep, "--kind", "ssl", "--out", path,
                              "--count", str(FRAMES)], stderr=subprocess.DEVNULL)

        def done():
            p.wait(600)
        return done, path
    return start


def archive_sink(tmp, tag, keep=None):
    def start(out_ep):
        db = os.path.join(tmp, f"{tag}.db")
        log = open(os.path.join(tmp, f"{tag}.log"), "w")
        p = subprocess.Popen([exe(BUILD, "fgm-archive"), "--input", out_ep, "--db", db, "--http", "127.0.0.1:0"],
                             stderr=log)

        def done():
            while True:  # until every frame is committed
                try:
                    c = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
                    n = c.execute("SELECT count(*) FROM frames").fetchone()[0]
                    c.close()
                except sqlite3.Error:
                    n = 0
                if n >= FRAMES:
                    break
                time.sleep(0.02)
            if keep is not None:
                keep.append((p, log, db))
            else:
                p.terminate()
                p.wait(30)
        return done, db
    return start


def fetch(port, path):
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=600)
    t0 = time.time()
    c.request("GET", path)
    r = c.getresponse()
    n = 0
    while True:
        b = r.read(1 << 20)
        if not b:
            break
        n += len(b)
    dt = time.time() - t0
    c.close()
    return r.status, n, dt


RAW_SERVER = r"""
import socket, sys
data = open(sys.argv[1], "rb").read()
s = socket.socket()
s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
s.bind(("127.0.0.1", 0))
s.listen(4)
print(s.getsockname()[1], flush=True)
head = b"HTTP/1.1 200 OK\r\nContent-Type: application/octet-stream\r\nContent-Length: %d\r\n\r\n" % len(data)
while True:
    c, _ = s.accept()
    req = b""
    while b"\r\n\r\n" not in req:
        req += c.recv(65536)
    c.sendall(head)
    c.sendall(data)
    c.close()
"""


def raw_socket_server(tmp, port, q):
    """The floor of a binary response (issue 26 item 5): the same bytes,
    fetched once from fgm-archive, sent from memory by a bare socket server in
    another process, at the data threads' priority (nice +10, issue 28: HAPI
    yields to ingest) so both servers meet the client on the same terms.
    Returns (process, port)."""
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=600)
    c.request("GET", q)
    body = c.getresponse().read()
    c.close()
    path = os.path.join(tmp, "raw.bin")
    with open(path, "wb") as f:
        f.write(body)
    del body
    srv = subprocess.Popen(["nice", "-n", "10", "/usr/bin/python3", "-c", RAW_SERVER, path], stdout=subprocess.PIPE,
                           text=True)
    return srv, int(srv.stdout.readline())


def binary_against_raw(port, q, tmp, pairs, samples):
    """HAPI binary and the raw copy fetched in turn, `pairs` times: both meet
    the same moments of a shared, noisy machine. Returns (hapi times, raw times)."""
    srv, raw_port = raw_socket_server(tmp, port, q)
    hapi, raw = [], []
    try:
        for _ in range(pairs):
            st, n, dt = fetch(port, q)
            assert st == 200 and n == samples * (27 + 24 + 8), (st, n)
            hapi.append(dt)
            st, n2, dt = fetch(raw_port, "/")
            assert n2 == n, (n2, n)
            raw.append(dt)
    finally:
        srv.terminate()
        srv.wait(30)
    return hapi, raw


def main():
    global BUILD
    ap = argparse.ArgumentParser()
    ap.add_argument("build", nargs="?", default="build/release")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--pairs", type=int, default=15, help="HAPI binary and raw copy fetched in turn, this many times")
    ap.add_argument("--compare", help="another build dir: its fgm-archive serves the same day too (HAPI A/B, "
                                      "interleaved, same run)")
    a = ap.parse_args()
    BUILD = a.build
    tmp = tempfile.mkdtemp(prefix="fgm-archive-bench-")
    TMPS.append(tmp)
    write_cal(os.path.join(tmp, "cal"))
    samples = FRAMES * PER_FRAME
    rec_t, arc_t = [], []
    for k in range(a.runs):
        rec_t.append(chain(BUILD, tmp, f"rec{k}", record_sink(tmp, f"rec{k}"))[0])
        arc_t.append(chain(BUILD, tmp, f"arc{k}", archive_sink(tmp, f"arc{k}"))[0])
    keep = []
    chain(BUILD, tmp, "day", archive_sink(tmp, "day", keep))
    p, log, db = keep[0]
    log.flush()
    port = None
    for _ in range(100):
        m = re.search(r"http://127\.0\.0\.1:(\d+)/hapi", open(log.name).read())
        if m:
            port = int(m.group(1))
            break
        time.sleep(0.05)
    c = http.client.HTTPConnection("127.0.0.1", port)
    c.request("GET", "/hapi/info?dataset=tha_fgh_ssl")
    info = json.loads(c.getresponse().read())
    q = f"/hapi/data?dataset=tha_fgh_ssl&start={info['startDate']}&stop={info['stopDate']}"
    best_csv, csv_bytes = None, 0
    for _ in range(5):
        st, csv_bytes, dt = fetch(port, q + "&format=csv")
        assert st == 200, st
        best_csv = dt if best_csv is None or dt < best_csv else best_csv
    hapi_t, raw_t = binary_against_raw(port, q + "&format=binary", tmp, a.pairs, samples)
    ab = []
    if a.compare:
        q_log = open(os.path.join(tmp, "compare.log"), "w")
        other = subprocess.Popen([exe(a.compare, "fgm-archive"), "--input", f"ipc://{tmp}/none", "--db", db,
                                  "--http", "127.0.0.1:0"], stderr=q_log)
        port2 = None
        for _ in range(100):
            m = re.search(r"http://127\.0\.0\.1:(\d+)/hapi", open(q_log.name).read())
            if m:
                port2 = int(m.group(1))
                break
            time.sleep(0.05)
        # Binary: --pairs rounds, the first server first in even rounds and second
        # in odd ones (each meets the other's moments); CSV: 3 rounds.
        for fmt, rounds in (("binary", a.pairs), ("csv", 3)):
            times = {port: [], port2: []}
            for k in range(rounds):
                for pt in ((port, port2) if k % 2 == 0 else (port2, port)):
                    st, n, dt = fetch(pt, q + f"&format={fmt}")
                    assert st == 200, st
                    times[pt].append(dt)
            ab.append((fmt, times[port], times[port2]))
        other.terminate()
        other.wait(30)
    p.terminate()
    p.wait(30)
    br, ba = min(rec_t), min(arc_t)
    print(f"| chain (a day of FGH, {FRAMES} frames x {PER_FRAME}) | seconds (best of {a.runs}) | samples/s |")
    print("|---|---:|---:|")
    print(f"| fgm-sim -> fgmcald -> fgm-record (bare sink) | {br:.2f} | {samples / br / 1e6:.2f} M |")
    print(f"| fgm-sim -> fgmcald -> fgm-archive (SQLite) | {ba:.2f} | {samples / ba / 1e6:.2f} M |")
    print(f"| ingest / bare sink ratio | | **{br / ba:.2f}** |")
    print()
    bin_mb = samples * (27 + 24 + 8) / 1e6
    med = statistics.median
    ratios = [h / r for h, r in zip(hapi_t, raw_t)]
    print(f"| HAPI data, one request for the whole day ({samples} samples) | MB | seconds | samples/s |")
    print("|---|---:|---:|---:|")
    print(f"| csv (best of 5) | {csv_bytes / 1e6:.0f} | {best_csv:.3f} | **{samples / best_csv / 1e6:.2f} M** |")
    print(f"| binary, best of {a.pairs} / median | {bin_mb:.0f} | {min(hapi_t):.3f} / {med(hapi_t):.3f} "
          f"| {samples / min(hapi_t) / 1e6:.2f} M / {samples / med(hapi_t) / 1e6:.2f} M |")
    print(f"| raw socket copy of the binary bytes (a bare server, nice +10), best / median | {bin_mb:.0f} "
          f"| {min(raw_t):.3f} / {med(raw_t):.3f} | {samples / min(raw_t) / 1e6:.2f} M / "
          f"{samples / med(raw_t) / 1e6:.2f} M |")
    print(f"| binary / raw socket copy, time: best / best | | **{min(hapi_t) / min(raw_t):.2f}x** | |")
    print(f"| binary / raw socket copy, time: median of the {a.pairs} pairs' ratios | | "
          f"**{med(ratios):.2f}x** | |")
    if ab:
        print()
        print(f"| HAPI A/B on the same day, interleaved | rounds | A = {a.build}: best / median s "
              f"| B = {a.compare}: best / median s | median of the rounds' A / B time |")
        print("|---|---:|---:|---:|---:|")
        for fmt, ta, tb in ab:
            print(f"| {fmt} | {len(ta)} | {min(ta):.3f} / {med(ta):.3f} | {min(tb):.3f} / {med(tb):.3f} "
                  f"| **{med([x / y for x, y in zip(ta, tb)]):.3f}** |")


if __name__ == "__main__":
    try:
        main()
    finally:  # the days of data (GBs) left in /tmp slowed the next runs' writes
        for d in TMPS:
            shutil.rmtree(d, ignore_errors=True)
