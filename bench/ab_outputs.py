#!/usr/bin/python3
"""A/B "behaviour unchanged" check of `fgmcal` (two builds, identical arguments).

usage: /usr/bin/python3 bench/ab_outputs.py BASE NEW [--keep] [--only SUBSTRING] [--jobs N]

BASE, NEW: the two `fgmcal` binaries (e.g. /tmp/base/build/src/fgmcal and
/work/main/build/release/src/fgmcal). Both are copied into a temporary
directory first (a consistent snapshot even if a build is re-linked during the
run), then every case below is run with each, from its own empty working
directory with the same relative output names and the same absolute input
paths, so that names written into the outputs (CDF Logical_file_id, TEXT,
the cal file's comment) are the same. Compared, per case: the exit code,
stdout, and every file the run created (sha256); stderr is compared and shown
too. Normalised before hashing: bytes 16..23 of a recording (*.fgmrec), the
header's creation time (wall clock by design). Nothing else.

Inputs are built in the temp dir from the project's own test helpers
(tests/support/cdf_py.py, fgm_csv.py, spin_sim.py, mission_ref.py are imported;
tests/tool/test_cdf.py's and test_spin_harmonics.py's builders too; those of
tests/daemon/test_mission.py and fgmtest.py are copied below). The one
recording made by the new build's own tools (fgm-sim -> fgm-record) uses an
ipc:// socket inside the temp dir and bounded timeouts; it is skipped (and said
so) when those tools are not found next to NEW.

Exit 0 when every compared output is identical, 1 when any differs, 2 on a
usage or set-up error. Nothing is written outside the temp dir (no bytecode
caches in the source tree either).
"""
import argparse
import concurrent.futures as cf
import hashlib
import math
import os
import random
import shutil
import struct
import subprocess
import sys
import tempfile
import time
import zlib

sys.dont_write_bytecode = True  # never write __pycache__ into the source tree we import from

SRC = os.environ.get("AB_SRC", os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
SUPPORT = os.path.join(SRC, "tests", "support")
sys.path.insert(0, SUPPORT)
import numpy as np  # noqa: E402,F401  (mission_ref needs it)
import cdf_py  # noqa: E402
import mission_ref as mref  # noqa: E402
import spin_sim  # noqa: E402
from fgm_csv import iso_to_unix, write_rows  # noqa: E402

TIMEOUT = 120  # s, per fgmcal run


# ---------------------------------------------------------------- small helpers
def wtext(path, s):
    with open(path, "w") as f:
        f.write(s)
    return path


def sha(b):
    return hashlib.sha256(b).hexdigest()


# ---------------------------------------------------------------- case 1, 2: the bundled sample
def sample_rows(path):
    with open(path) as f:
        lines = f.read().splitlines()
    return lines[0], lines[1:]


def sample_with_sun(src, dst):
    """The sample's rows plus sun_pulse_time: pulses every 3 s; some rows without one."""
    header, rows = sample_rows(src)
    t_first = float(rows[0].split(",")[0])
    p0 = t_first - 0.9  # a pulse 0.9 s before the first row, then every 3 s (a whole spin inside the FGH part)
    out = [header + ",sun_pulse_time"]
    # Rows without a phase reference: in FGL 4 Hz, at the end of FGH, in FGE and in FGL 16 Hz.
    no_phase = set(range(30, 42)) | set(range(850, 880)) | set(range(905, 915)) | set(range(1150, 1160))
    for i, r in enumerate(rows):
        t = float(r.split(",")[0])
        sun = p0 + 3.0 * math.floor((t - p0) / 3.0)
        out.append(r + "," + ("" if i in no_phase else repr(sun)))
    wtext(dst, "\n".join(out) + "\n")
    times = [float(r.split(",")[0]) for r in rows]
    return min(times), max(times)


def attitude(t0, t1):
    """1-min spin-axis attitude over [t0-120, t1+120], a slow precession across RA 360 -> 0."""
    rows = []
    k = 0
    t = t0 - 120.0
    while t <= t1 + 120.0:
        rows.append((t, (359.95 + 0.02 * k) % 360.0, 62.0 - 0.01 * k))
        k += 1
        t += 60.0
    return rows


def write_attitude_csv(path, rows):
    wtext(path, "time,spinras,spindec\n" + "".join(f"{t!r},{ra!r},{d!r}\n" for t, ra, d in rows))


def write_state_cdf(path, probe, rows):
    """As tests/tool/test_cdf.py's test_a_state_cdf_...: th?_state_time, th?_spinras, th?_spindec."""
    w = cdf_py.Writer(cvvr_level=4, block_records=3)
    w.var(f"{probe}_state_time", cdf_py.CDF_DOUBLE, [], [[t] for t, _, _ in rows])
    for name, col in ((f"{probe}_spinras", 1), (f"{probe}_spindec", 2)):
        v = w.var(name, cdf_py.CDF_DOUBLE, [], [[r[col]] for r in rows])
        w.vattr("DEPEND_TIME", v, cdf_py.CDF_CHAR, f"{probe}_state_time")
    w.write(path)


# The tests' own builders (tests/tool), imported rather than copied.
sys.path.insert(0, os.path.join(SRC, "tests", "tool"))
import test_cdf  # noqa: E402
import test_spin_harmonics  # noqa: E402

table_rows, write_table = test_spin_harmonics.table_rows, test_spin_harmonics.write_table


def harmonics_dir(root):
    """The month's table (2007-02), the default, and a later month in the mission's layout."""
    d = os.path.join(root, "spin_cal")
    os.makedirs(os.path.join(d, "tha", "l1", "fgm", "0000", "spin_cal"))
    write_table(os.path.join(d, "tha_20070201_20070228_avgdist.txt"), table_rows(1.0))
    write_table(os.path.join(d, "tha_default_avgdist.txt"), table_rows(-0.6, step=10.0, last=350.0))
    write_table(os.path.join(d, "tha", "l1", "fgm", "0000", "spin_cal", "tha_20070301_20070331_avgdist.txt"),
                table_rows(2.5))
    return d


# ---------------------------------------------------------------- case 4: L1 CDF (tests/tool/test_cdf.py)
L1_CAL, L1_T0 = test_cdf.CAL, test_cdf.T0
l1_header, l1_packets, make_l1 = test_cdf.header, test_cdf.packets, test_cdf.make_l1


# ---------------------------------------------------------------- case 5: recordings
REC_C_CAL = "2020-01-01T00:00:00Z 0.5 -0.25 1.0 0.02 -0.01 -1.0 0.001 -1.0 0.002 -1.0 0.003 -0.004 3.0\n"
REC_E_CAL = ("2024-05-24T23:00:00Z 0 0 0 1 0 0 0 1 0 0 0 1 3.0 1.0 0.5\n"
             "2024-05-24T23:59:00Z 0 0 0 1 0 0 0 1 0 0 0 1 3.0 2.0 0.25\n")
SIM_CAL = ("2007-02-28T09:38:55.123Z 3.60605 10.99741 5.35274 0.08291 -0.0032 -0.99635 -0.00041 -1 0.00116 "
           "-0.99654 -0.00292 -0.08448 3\n")  # tests/daemon/test_replay.py


def load_pb2(new_bin, base_bin):
    for b in (new_bin, base_bin):
        d = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(b))), "python")
        if os.path.exists(os.path.join(d, "fgm_pb2.py")):
            sys.path.insert(0, d)
            import fgm_pb2  # noqa: E402
            return fgm_pb2
    return None


def write_recording(path, frames, created=1.7e9):
    """tests/daemon/test_mission.py's writer (recording.h format), with a fixed creation time."""
    with open(path, "wb") as f:
        f.write(b"FGMREC\r\n" + struct.pack("<IId", 1, 1, created) + b"\0" * 8)
        for i, (topic, fr) in enumerate(frames):
            payload = fr.SerializeToString()
            t = topic.encode()
            f.write(struct.pack("<IIdH", len(payload), zlib.crc32(t + payload), 1.0 + i, len(t)) + t + payload)


def python_recording(pb2, path):
    """Frames as tests/daemon/test_mission.py's series_frames (DAC-crossing perigee field, thc FGH with a source
    restart, thc FGL 16 Hz in 7-sample frames, probe E across 2024-05-25), plus a sun pulse (every 3 s) on every
    frame but a few, so DSL and spin fits have a phase reference."""
    frames = []
    t0_c = 1.7e9
    t0_e = iso_to_unix("2024-05-24T23:59:50Z")
    dtc = {"fgl": 0, "fgh": 1, "fge": 2}

    def add(probe, pidx, dt, rate, seconds, t0, per_frame, seq0, start=0.0, no_phase=()):
        _, meas = mref.perigee_ticks(seconds, pidx, t0=start)
        got = mref.sample(meas, dt, rate)
        n = len(got[0])
        p0 = t0 - 0.35
        seq = seq0
        for k, off in enumerate(range(0, n, per_frame)):
            m = min(per_frame, n - off)
            ts = t0 + off / rate
            f = pb2.RawFrame(probe=probe, datatype=dtc[dt], sequence=seq, start_time=ts, sample_rate=rate, range=8,
                             mode=0, filter=2 if dt == "fgl" else 0, spin_period=0.0)
            for i in range(off, off + m):
                f.b1.append(got[0][i])
                f.b2.append(got[1][i])
                f.b3.append(got[2][i])
            if k not in no_phase:
                f.sun_pulse_time = p0 + 3.0 * math.floor((ts - p0) / 3.0)
            frames.append((probe, f))
            seq += 1

    add("thc", 2, "fgh", 128, 6, t0_c, 128, 100)
    add("thc", 2, "fgl", 16, 40, t0_c + 10, 7, 200, no_phase={10, 11, 12})
    add("thc", 2, "fgh", 128, 6, t0_c + 60, 128, 0, start=0.7)  # a source restart: sequence back to 0
    add("the", 4, "fgl", 4, 30, t0_e, 5, 10, no_phase={3})
    # THA FGH 160 s with a drifting spin-plane offset (tests/support/spin_sim.py), long enough for the live
    # spin-tone estimate (40 fits = 100 s), in 1024-sample frames; the field's phase is 0 at T0 + 3k.
    rows = spin_sim.rows_for("fgh", 128, 160, 0.0, 7)
    for k, off in enumerate(range(0, len(rows), 1024)):
        part = rows[off:off + 1024]
        ts = part[0]["time"]
        f = pb2.RawFrame(probe="tha", datatype=1, sequence=1000 + k, start_time=ts, sample_rate=128.0, range=8)
        for r in part:
            f.b1.append(r["b"][0])
            f.b2.append(r["b"][1])
            f.b3.append(r["b"][2])
        f.sun_pulse_time = spin_sim.T0 + 3.0 * math.floor((ts - spin_sim.T0) / 3.0)
        frames.append(("tha", f))
    write_recording(path, frames)
    return len(frames)


def sim_recording(tools, tmp, cal_dir, path):
    """fgm-sim -> fgm-record over ipc:// in the temp dir: all five probes FGL 16 Hz averaged with the 16-byte
    header, then THA FGH appended. Returns (frames, note) or (0, why not)."""
    sim, rec = os.path.join(tools, "fgm-sim"), os.path.join(tools, "fgm-record")
    if not (os.access(sim, os.X_OK) and os.access(rec, os.X_OK)):
        return 0, "fgm-sim/fgm-record of the new build not available (looked next to NEW: ../tools)"
    segs = [(["--probe", "all", "--rate", "16", "--filter", "2", "--header", "--frames", "12",
              "--samples-per-frame", "40", "--start", "2007-03-01T00:00:00Z", "--field", "-18.25", "42.5", "-27.125"],
             60, False),
            (["--probe", "tha", "--datatype", "fgh", "--frames", "6", "--samples-per-frame", "256",
              "--first-sequence", "500", "--start", "2007-03-01T00:01:00Z", "--field", "5", "-3", "20"], 6, True)]
    for k, (args, count, append) in enumerate(segs):
        ep = f"ipc://{tmp}/sim{k}.ipc"
        log = open(os.path.join(tmp, f"fgm-record{k}.log"), "w")
        r = subprocess.Popen([rec, "--input", ep, "--out", path, "--kind", "raw", "--count", str(count),
                              "--duration", "20"] + (["--append"] if append else []),
                             stdout=log, stderr=log)
        try:
            time.sleep(0.3)
            p = subprocess.run([sim, "--output", ep, "--cal-dir", cal_dir, "--max", "--subscribers", "1",
                                "--wait-subscribers", "10", "--quiet", *args], capture_output=True, text=True,
                               timeout=30)
            if p.returncode != 0:
                return 0, f"fgm-sim failed ({p.returncode}): {p.stderr.strip()[:200]}"
            r.wait(timeout=25)
        except subprocess.TimeoutExpired:
            return 0, "fgm-sim/fgm-record timed out"
        finally:
            if r.poll() is None:
                r.kill()  # only the process we started, by its handle
                r.wait()
            log.close()
    n = 0
    with open(path, "rb") as f:
        data = f.read()
    pos = 32
    while pos + 18 <= len(data):
        length, _, _, tlen = struct.unpack_from("<IIdH", data, pos)
        pos += 18 + tlen + length
        n += 1
    return n, ""


# ---------------------------------------------------------------- running and comparing
def run_one(binary, cwd, args):
    os.makedirs(cwd, exist_ok=True)
    t = time.time()
    try:
        p = subprocess.run([binary, *args], cwd=cwd, capture_output=True, timeout=TIMEOUT)
        rc, out, err = p.returncode, p.stdout, p.stderr
    except subprocess.TimeoutExpired as e:
        rc, out, err = "timeout", e.stdout or b"", (e.stderr or b"") + b"\n[timed out]"
    files = {}
    for root, _, names in os.walk(cwd):
        for n in names:
            full = os.path.join(root, n)
            with open(full, "rb") as f:
                files[os.path.relpath(full, cwd)] = f.read()
    return dict(rc=rc, stdout=out, stderr=err, files=files, secs=time.time() - t)


def normalised(name, data):
    if name.endswith(".fgmrec") and len(data) >= 24 and data[:8] == b"FGMREC\r\n":
        return data[:16] + b"\0" * 8 + data[24:]  # the header's creation time (wall clock)
    return data


def clip(s, n=160):
    s = s if isinstance(s, str) else repr(s)
    return s if len(s) <= n else s[:n] + "..."


def first_line_diff(a, b):
    la, lb = a.decode(errors="replace").split("\n"), b.decode(errors="replace").split("\n")
    for i in range(max(len(la), len(lb))):
        x = la[i] if i < len(la) else "<end of file>"
        y = lb[i] if i < len(lb) else "<end of file>"
        if x != y:
            return f"line {i + 1} (of {len(la)} / {len(lb)}): BASE {clip(x)!s} | NEW {clip(y)!s}"
    return "same lines (bytes differ?)"


def cdf_diff(a, b, tmp):
    pa, pb = os.path.join(tmp, "_a.cdf"), os.path.join(tmp, "_b.cdf")
    open(pa, "wb").write(a)
    open(pb, "wb").write(b)
    try:
        ra, rb = cdf_py.Reader(pa), cdf_py.Reader(pb)
        for n in sorted(set(ra.vars) | set(rb.vars)):
            if n not in ra.vars or n not in rb.vars:
                return f"variable {n} only in {'BASE' if n in ra.vars else 'NEW'}"
            va, vb = ra.values(n), rb.values(n)
            pk = lambda v: struct.pack("<d", v) if isinstance(v, float) else v  # noqa: E731
            if len(va) != len(vb):
                return f"variable {n}: {len(va)} vs {len(vb)} values"
            for i, (x, y) in enumerate(zip(va, vb)):
                if pk(x) != pk(y):
                    return f"variable {n} value {i}: BASE {x!r} | NEW {y!r}"
        for kind, da, db in (("global", ra.gattrs, rb.gattrs), ("variable", ra.vattrs, rb.vattrs)):
            if da != db:
                keys = sorted(k for k in set(da) | set(db) if da.get(k) != db.get(k))
                k = keys[0]
                return f"{kind} attribute {k}: BASE {clip(str(da.get(k)), 80)} | NEW {clip(str(db.get(k)), 80)}"
    except Exception as e:  # noqa: BLE001
        return f"(CDF not comparable by cdf_py: {e}); " + byte_diff(a, b)
    return "values and attributes equal; " + byte_diff(a, b)


def byte_diff(a, b):
    for i in range(min(len(a), len(b))):
        if a[i] != b[i]:
            return f"first differing byte at offset {i} (sizes {len(a)} / {len(b)})"
    return f"sizes {len(a)} / {len(b)}, one a prefix of the other"


def records(data):
    pos, out = 32, []
    while pos + 18 <= len(data):
        length, _, t, tlen = struct.unpack_from("<IIdH", data, pos)
        out.append((t, data[pos + 18:pos + 18 + tlen].decode(errors="replace"),
                    data[pos + 18 + tlen:pos + 18 + tlen + length]))
        pos += 18 + tlen + length
    return out


def rec_diff(a, b, pb2):
    if a[:32] != b[:32]:
        return f"header differs: BASE {a[:32]!r} | NEW {b[:32]!r}"
    ra, rb = records(a), records(b)
    for i in range(max(len(ra), len(rb))):
        if i >= len(ra) or i >= len(rb):
            return f"{len(ra)} vs {len(rb)} records"
        if ra[i] != rb[i]:
            msg = f"record {i} (topic {ra[i][1]} / {rb[i][1]})"
            if pb2 is not None and ra[i][1] == rb[i][1]:
                cls = pb2.SpinFit if ra[i][1].startswith("fit") else pb2.SslFrame
                try:
                    fa, fb = cls.FromString(ra[i][2]), cls.FromString(rb[i][2])
                    for fd in cls.DESCRIPTOR.fields:
                        x, y = getattr(fa, fd.name), getattr(fb, fd.name)
                        if fd.label == fd.LABEL_REPEATED:
                            x, y = list(x), list(y)
                        if x != y and not (x != x and y != y):
                            if isinstance(x, list):
                                j = next((j for j, (p, q) in enumerate(zip(x, y)) if p != q and not (p != p and q != q)),
                                         min(len(x), len(y)))
                                return msg + f": field {fd.name}[{j}]: BASE {x[j] if j < len(x) else '-'!r} | " \
                                             f"NEW {y[j] if j < len(y) else '-'!r}"
                            return msg + f": field {fd.name}: BASE {x!r} | NEW {y!r}"
                except Exception:  # noqa: BLE001
                    pass
            return msg + " differs"
    return "records equal"


def diff_text(name, a, b, tmp, pb2):
    if name.endswith(".cdf"):
        return cdf_diff(a, b, tmp)
    if name.endswith(".fgmrec"):
        return rec_diff(a, b, pb2)
    if b"\0" in a[:4096] or b"\0" in b[:4096]:
        return byte_diff(a, b)
    return first_line_diff(a, b)


def compare(case, ra, rb, tmp, pb2):
    diffs = []
    n = 0
    names = sorted(set(ra["files"]) | set(rb["files"]))
    for name in names:
        n += 1
        if name not in ra["files"] or name not in rb["files"]:
            diffs.append((name, f"only in {'BASE' if name in ra['files'] else 'NEW'}"))
            continue
        a, b = normalised(name, ra["files"][name]), normalised(name, rb["files"][name])
        if sha(a) != sha(b):
            diffs.append((name, diff_text(name, a, b, tmp, pb2)))
    n += 1
    if sha(ra["stdout"]) != sha(rb["stdout"]):
        diffs.append(("<stdout>", first_line_diff(ra["stdout"], rb["stdout"])))
    if ra["rc"] != rb["rc"]:
        diffs.append(("<exit code>", f"BASE {ra['rc']} | NEW {rb['rc']}"))
    stderr_same = ra["stderr"] == rb["stderr"]
    notes = []
    if not stderr_same:
        notes.append(("<stderr>", first_line_diff(ra["stderr"], rb["stderr"])))
    return dict(case=case, n=n, names=names, diffs=diffs, stderr_same=stderr_same, notes=notes, rc=(ra["rc"], rb["rc"]),
                secs=max(ra["secs"], rb["secs"]), stderr_tail=ra["stderr"].decode(errors="replace").strip()[-300:])


# ---------------------------------------------------------------- the cases
def build_inputs(d, base_bin, new_bin, pb2, tools):
    """Builds every input; returns (cases [(name, args)], notes)."""
    notes = []
    cases = []
    inp = os.path.join(d, "in")
    os.makedirs(inp)

    # 1. The bundled sample, cal file built from the pre-flight tables as tools/demo.sh does.
    comp = os.path.join(SRC, "deploy", "preflight", "tha.toml")
    overlay = os.path.join(SRC, "deploy", "preflight", "assumed", "tha_section4.toml")
    cases.append(("1 build tha cal (demo.sh)", ["build", "--components", comp, "--overlay", overlay,
                                                "--out", "tha_fgmcal.txt"]))
    cal = os.path.join(inp, "tha_fgmcal.txt")
    p = subprocess.run([base_bin, "build", "--components", comp, "--overlay", overlay, "--out", cal],
                       capture_output=True, text=True, timeout=60)
    if p.returncode != 0:
        raise SystemExit(f"ab.py: BASE could not build the cal file: {p.stderr}")
    cases.append(("1 check cal", ["check", cal]))
    sample = os.path.join(inp, "tha_raw_sample.csv")
    shutil.copyfile(os.path.join(SRC, "deploy", "sample", "tha_raw_sample.csv"), sample)
    for prof in ("seed", "spedas"):
        base = ["apply", "--cal", cal, "--in", sample, "--profile", prof]
        cases.append((f"1 sample {prof} csv", base + ["--out", "ssl.csv"]))
        cases.append((f"1 sample {prof} stdout", base + ["--out", "-"]))
        cases.append((f"1 sample {prof} cdf", base + ["--out", "ssl.cdf"]))

    # 2. The same rows with sun_pulse_time, attitude, spin fits, live tone, spin harmonics and shadows.
    sun = os.path.join(inp, "tha_raw_sample_sun.csv")
    t0, t1 = sample_with_sun(os.path.join(SRC, "deploy", "sample", "tha_raw_sample.csv"), sun)
    att_rows = attitude(t0, t1)
    att = os.path.join(inp, "tha_attitude.csv")
    write_attitude_csv(att, att_rows)
    state = os.path.join(inp, "tha_l1_state_20070228_v01.cdf")
    write_state_cdf(state, "tha", att_rows)
    hdir = harmonics_dir(inp)
    shadows = wtext(os.path.join(inp, "shadows.csv"),
                    f"start,stop\n{t0 + 20.0!r},{t0 + 26.0!r}\n{t0 + 61.0!r},{t0 + 62.5!r}\n")
    geo = ["--coordinates", "ssl,dsl,gse,gsm", "--attitude", att]
    for prof in ("seed", "spedas"):
        base = ["apply", "--cal", cal, "--in", sun, "--profile", prof]
        cases.append((f"2 sun {prof} geo fits.csv", base + geo + ["--spin-fits", "fits.csv", "--out", "ssl.csv"]))
        cases.append((f"2 sun {prof} geo fits.cdf", base + geo + ["--spin-fits", "fits.cdf", "--out", "ssl.csv"]))
        cases.append((f"2 sun {prof} geo cdf+fits.cdf", base + geo + ["--spin-fits", "fits.cdf", "--out", "ssl.cdf"]))
        cases.append((f"2 sun {prof} geo live", base + geo + ["--spin-tone", "live", "--spin-fits", "fits.csv",
                                                             "--out", "ssl.csv"]))
        cases.append((f"2 sun {prof} geo harmonics+shadows", base + geo + ["--spin-harmonics", hdir, "--shadows",
                                                                          shadows, "--spin-fits", "fits.csv",
                                                                          "--out", "ssl.csv"]))
        cases.append((f"2 sun {prof} harmonics cdf", base + ["--coordinates", "ssl,dsl", "--spin-harmonics", hdir,
                                                            "--spin-fits", "fits.cdf", "--out", "ssl.cdf"]))
    cases.append(("2 sun seed geo state-cdf attitude", ["apply", "--cal", cal, "--in", sun, "--coordinates",
                                                        "dsl,gse,gsm", "--attitude", state, "--spin-fits", "fits.csv",
                                                        "--out", "ssl.csv"]))

    # 3. The spin-tone CSV of about 100k rows (tests/daemon/test_spin_tone.py's series: FGL 4 Hz 40 min,
    #    then FGH 128 Hz 12 min; tests/support/spin_sim.py) with test_spin_tone.py's two-record cal file.
    os.makedirs(os.path.join(inp, "st"))
    st_cal = wtext(os.path.join(inp, "st", "tha_fgmcal.txt"),
                   "2023-11-14T00:00:00Z 0.5 -0.25 1.0 1 0 0 0 1 0 0 0 1 3.0\n"
                   "2023-11-14T22:33:20Z -0.75 0.4 0.2 1 0 0 0 1 0 0 0 1 3.0\n")
    st_rows = spin_sim.rows_for("fgl", 4, 40 * 60, 0.0, 1) + spin_sim.rows_for("fgh", 128, 12 * 60, 3000.0, 2)
    st_csv = os.path.join(inp, "st", "spin_tone_raw.csv")
    write_rows(st_csv, st_rows)
    notes.append(f"case 3 input: {len(st_rows)} rows")
    k = f"{len(st_rows) // 1000}k"
    base = ["apply", "--cal", st_cal, "--in", st_csv]
    cases.append((f"3 spin-tone {k} spedas", base + ["--profile", "spedas", "--out", "ssl.csv"]))
    cases.append((f"3 spin-tone {k} spedas live", base + ["--profile", "spedas", "--spin-tone", "live",
                                                          "--out", "ssl.csv"]))
    cases.append((f"3 spin-tone {k} seed tone on", base + ["--spin-tone", "on", "--out", "ssl.csv"]))

    # 4. An L1 CDF (test_cdf.py's make_l1) and a state CDF.
    os.makedirs(os.path.join(inp, "l1"))
    l1_cal = wtext(os.path.join(inp, "l1", "tha_fgmcal.txt"), L1_CAL)
    rng = random.Random(23)
    data = {dt: l1_packets(dt, rng) for dt in ("fgl", "fgh", "fge")}
    l1 = os.path.join(inp, "l1", "tha_l1_fgm_20200101_v01.cdf")
    make_l1(l1, data)
    l1_state = os.path.join(inp, "l1", "tha_l1_state_20200101_v01.cdf")
    write_state_cdf(l1_state, "tha", [(L1_T0 - 120 + 60 * k, 40.0 + 0.05 * k + (360.0 if k == 3 else 0.0),
                                       63.0 - 0.02 * k) for k in range(8)])
    for prof in ("seed", "spedas"):
        base = ["apply", "--cal", l1_cal, "--in", l1, "--profile", prof]
        cases.append((f"4 l1 {prof} all csv", base + ["--out", "o.csv"]))
        cases.append((f"4 l1 {prof} all cdf", base + ["--out", "o.cdf"]))
        for dt in ("fgl", "fgh", "fge"):
            cases.append((f"4 l1 {prof} {dt} csv", base + ["--datatype", dt, "--out", "o.csv"]))
        cases.append((f"4 l1 {prof} fgh cdf", base + ["--datatype", "fgh", "--out", "o.cdf"]))
        cases.append((f"4 l1 {prof} ssl,dsl state", base + ["--coordinates", "ssl,dsl", "--attitude", l1_state,
                                                           "--out", "o.csv"]))
        cases.append((f"4 l1 {prof} geo state fits", base + ["--coordinates", "ssl,dsl,gse,gsm", "--attitude",
                                                            l1_state, "--spin-fits", "fits.cdf", "--out", "o.cdf"]))

    # 5. Raw recordings, applied with --cal-dir.
    recs = []
    if pb2 is None:
        notes.append("case 5a skipped: fgm_pb2 (build/.../python) not found")
    else:
        rdir = os.path.join(inp, "rec_py_cal")
        os.makedirs(rdir)
        wtext(os.path.join(rdir, "thc_fgmcal.txt"), REC_C_CAL)
        wtext(os.path.join(rdir, "the_fgmcal.txt"), REC_E_CAL)
        wtext(os.path.join(rdir, "tha_fgmcal.txt"), "2023-11-14T00:00:00Z 0.5 -0.25 1.0 1 0 0 0 1 0 0 0 1 3.0\n")
        rp = os.path.join(inp, "raw_py.fgmrec")
        n = python_recording(pb2, rp)
        notes.append(f"case 5a input: Python-written raw recording, {n} frames (thc, the, tha)")
        recs.append(("5a rec(py)", rp, rdir))
    sdir = os.path.join(inp, "rec_sim_cal")
    os.makedirs(sdir)
    for p in ("tha", "thb", "thc", "thd", "the"):
        wtext(os.path.join(sdir, f"{p}_fgmcal.txt"), SIM_CAL)
    sp = os.path.join(inp, "raw_sim.fgmrec")
    n, why = sim_recording(tools, d, sdir, sp)
    if n:
        notes.append(f"case 5b input: fgm-sim -> fgm-record over ipc://, {n} frames (5 probes FGL + THA FGH)")
        recs.append(("5b rec(sim)", sp, sdir))
    else:
        notes.append(f"case 5b skipped: {why}")
    for name, rp, rdir in recs:
        for prof in ("seed", "spedas"):
            base = ["apply", "--cal-dir", rdir, "--in", rp, "--profile", prof]
            cases.append((f"{name} {prof} csv", base + ["--out", "o.csv"]))
            cases.append((f"{name} {prof} dsl+fits csv", base + ["--coordinates", "ssl,dsl", "--spin-fits",
                                                                "fits.csv", "--out", "o.csv"]))
            cases.append((f"{name} {prof} dsl+fits rec", base + ["--coordinates", "ssl,dsl", "--spin-fits",
                                                                "fits.csv", "--out", "o.fgmrec"]))
            cases.append((f"{name} {prof} rec", base + ["--out", "o.fgmrec"]))
        cases.append((f"{name} spedas live rec", ["apply", "--cal-dir", rdir, "--in", rp, "--profile", "spedas",
                                                  "--spin-tone", "live", "--out", "o.fgmrec"]))
        cases.append((f"{name} spedas live csv", ["apply", "--cal-dir", rdir, "--in", rp, "--profile", "spedas",
                                                  "--spin-tone", "live", "--out", "o.csv"]))
    return cases, notes


def snapshot(src, dst, wait_s=90.0):
    """Copies the binary once it is stable (size and mtime unchanged for 1 s: not being re-linked) and the copy
    runs (`--help` exits 0). Returns None, or why not within wait_s."""
    deadline = time.time() + wait_s
    why = "not stable"
    while time.time() < deadline:
        try:
            st1 = os.stat(src)
            time.sleep(1.0)
            st2 = os.stat(src)
            if (st1.st_size, st1.st_mtime_ns) == (st2.st_size, st2.st_mtime_ns) and os.access(src, os.X_OK):
                shutil.copy2(src, dst)
                st3 = os.stat(src)
                if (st3.st_size, st3.st_mtime_ns) == (st2.st_size, st2.st_mtime_ns) and \
                        os.path.getsize(dst) == st2.st_size:
                    p = subprocess.run([dst, "--help"], capture_output=True, timeout=10)
                    if p.returncode == 0:
                        return None
                    why = f"--help exits {p.returncode}"
        except (OSError, subprocess.TimeoutExpired) as e:
            why = str(e)
    return f"no stable, runnable copy within {wait_s:.0f} s ({why})"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("base")
    ap.add_argument("new")
    ap.add_argument("--keep", action="store_true", help="keep the temp dir (its path is printed)")
    ap.add_argument("--only", help="run only the cases whose name contains this")
    ap.add_argument("--jobs", type=int, default=max(2, min(4, os.cpu_count() or 2)),
                    help="fgmcal processes at once (default: the cores, 2..4)")
    a = ap.parse_args()
    for b in (a.base, a.new):
        if not os.access(b, os.X_OK):
            print(f"ab.py: not an executable: {b}", file=sys.stderr)
            return 2
    t_start = time.time()
    tmp = tempfile.mkdtemp(prefix="fgmcal-ab-")
    try:
        bins = {}
        for k, b in (("base", a.base), ("new", a.new)):
            os.makedirs(os.path.join(tmp, "bin", k))
            bins[k] = os.path.join(tmp, "bin", k, "fgmcal")
            why = snapshot(b, bins[k])
            if why:
                print(f"ab.py: {k.upper()} {b}: {why}", file=sys.stderr)
                return 2
        # fgm-sim and fgm-record of the new build (only to make an input recording), snapshot likewise.
        tools_src = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(a.new))), "tools")
        tools = os.path.join(tmp, "bin", "tools")
        os.makedirs(tools)
        for t in ("fgm-sim", "fgm-record"):
            if os.access(os.path.join(tools_src, t), os.X_OK):
                why = snapshot(os.path.join(tools_src, t), os.path.join(tools, t))
                if why:
                    print(f"ab.py: {t}: {why} (case 5b will be skipped)", file=sys.stderr)
        pb2 = load_pb2(a.new, a.base)
        print(f"BASE {a.base}  sha256 {sha(open(bins['base'], 'rb').read())[:16]}")
        print(f"NEW  {a.new}  sha256 {sha(open(bins['new'], 'rb').read())[:16]}")
        cases, notes = build_inputs(tmp, bins["base"], bins["new"], pb2, tools)
        if a.only:
            cases = [c for c in cases if a.only in c[0]]
        for n in notes:
            print("  " + n)
        print(f"  inputs built in {time.time() - t_start:.1f} s; {len(cases)} cases, {a.jobs} processes at once")

        results = {}
        with cf.ThreadPoolExecutor(a.jobs) as ex:
            futs = {}
            for i, (name, args) in enumerate(cases):
                cdir = os.path.join(tmp, "out", f"{i:03d}")
                for k in ("base", "new"):
                    futs[ex.submit(run_one, bins[k], os.path.join(cdir, k), args)] = (i, k)
            for f in cf.as_completed(futs):
                i, k = futs[f]
                results.setdefault(i, {})[k] = f.result()
        rows = [compare(name, results[i]["base"], results[i]["new"], tmp, pb2) for i, (name, _) in enumerate(cases)]
        if a.keep:  # for a look afterwards: each run's stderr and the arguments
            for i, (name, args) in enumerate(cases):
                cdir = os.path.join(tmp, "out", f"{i:03d}")
                for k in ("base", "new"):
                    open(os.path.join(cdir, f"{k}.stderr"), "wb").write(results[i][k]["stderr"])
                wtext(os.path.join(cdir, "case.txt"), name + "\n" + " ".join(args) + "\n")

        w = max(len(r["case"]) for r in rows)
        print()
        print(f"{'case':<{w}}  {'outputs compared':<44}  {'rc':<5} identical  stderr")
        print("-" * (w + 76))
        bad = 0
        foot = {}  # distinct first stderr differences -> footnote number
        for r in rows:
            outs = ", ".join(r["names"] + ["stdout"])
            outs = f"{r['n']}: {outs}"
            same = not r["diffs"]
            bad += not same
            rc = "/".join(str(x) for x in r["rc"]) if r["rc"][0] != r["rc"][1] else str(r["rc"][0])
            err = "same"
            if not r["stderr_same"]:
                key = r["notes"][0][1].split(": ", 1)[-1]  # without the line numbers
                err = f"differs [{foot.setdefault(key, len(foot) + 1)}]"
            print(f"{r['case']:<{w}}  {clip(outs, 44):<44}  {rc:<5} {'yes' if same else 'NO':<10} {err}")
            for name, what in r["diffs"]:
                print(f"{'':<{w}}    {name}: {what}")
        print("-" * (w + 76))
        for key, k in foot.items():
            print(f"stderr [{k}] (informational, not counted), first differing line: {key}")
        nonzero = [r for r in rows if r["rc"][0] != 0]
        for r in nonzero:
            print(f"note: '{r['case']}' exits {r['rc'][0]} (both builds): {clip(r['stderr_tail'], 200)}")
        nfiles = sum(r["n"] for r in rows)
        print(f"{len(rows)} cases, {nfiles} outputs compared (files + stdout; .fgmrec header time normalised), "
              f"{bad} case(s) differ; stderr differs in {sum(not r['stderr_same'] for r in rows)} case(s); "
              f"{time.time() - t_start:.1f} s")
        print("RESULT:", "IDENTICAL" if bad == 0 else "DIFFERENCES FOUND")
        return 1 if bad else 0
    finally:
        if a.keep:
            print(f"(kept {tmp})")
        else:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
