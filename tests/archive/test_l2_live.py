#!/usr/bin/python3
"""fgm-archive --l2-tree (issue 36 step 4): the daily L2 files written live
from what the archive holds, into ROOT/thP/l2/fgm/YYYY/thP_l2_fgm_YYYYMMDD_v01.cdf.

The oracle is what the test publishes (SslFrames in SSL, DSL, GSE, GSM and
SpinFits): every row of the file is a published sample at start + i / rate,
in the UT day its time is in (a frame across midnight is split between two
files), read back with the tests' own CDF reader (tests/support/cdf_py.py)
and JCDF. Late frames rewrite their day; a file is replaced by rename while a
reader reads it; a restart writes only what was left; a day that cannot be
written fails alone, logged and counted.

usage: FGMCAL_BUILD=build/release test_l2_live.py [TestClass.test_name]
"""
import math
import os
import re
import signal
import subprocess
import sys
import threading
import time
import unittest

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "support"))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tool"))
import archivetest as at  # noqa: E402
import cdf_py  # noqa: E402
from archivetest import fgm_pb2  # noqa: E402
from test_cdf import tt2000  # noqa: E402

DAY0 = 1_553_040_000.0  # 2019-03-20T00:00:00Z
DAY1 = DAY0 + 86400.0
JCDF = "/usr/share/java/jcdf.jar"
TOPIC = {0: "", 1: "dsl/", 2: "gse/", 3: "gsm/"}


def path_of(tree, probe, day):
    ymd = time.strftime("%Y%m%d", time.gmtime(day))
    return os.path.join(tree, probe, "l2", "fgm", ymd[:4], f"{probe}_l2_fgm_{ymd}_v01.cdf")


class Feed:
    """Publishes frames in every system and spin fits, and remembers them as the oracle."""

    def __init__(self, ctx, endpoint):
        self.pub = at.FramePublisher(ctx, endpoint)
        self.frames = []  # (probe, datatype, coords, SslFrame)
        self.fits = []

    def frame(self, probe, datatype, t0, rate, n, systems=(0, 1, 2, 3), seq=0):
        for c in systems:
            vals = [(math.sin(0.37 * i + t0) * 30 + c + 1 / 3, -17.25 + i * 1e-3 - 10 * c, 40.0 + 0.1 * c + t0 % 7)
                    for i in range(n)]
            f = at.ssl_frame(probe=probe, seq=seq, t0=t0, rate=rate, n=n, datatype=datatype, coords=c,
                             flags=2 + 32 * datatype, values=vals)
            f.cal_time = 1_552_000_000.0 + datatype
            self.pub.s.send_multipart([(TOPIC[c] + probe).encode(), f.SerializeToString()])
            self.frames.append((probe, datatype, c, f))

    def fit(self, probe, t, k):
        m = fgm_pb2.SpinFit(probe=probe, datatype=0, time=t, bx=1.5 + k, by=-2.25 * k, bz=30.0 + k / 3, a=0.125 * k,
                            sigma=0.01 + k * 1e-3, npoints=30 + k, spin_start=t - 1.5, spin_period=3.0,
                            cal_version=1, profile="seed")
        m.gse.extend([k + 0.1, k + 0.2, k + 0.3])
        m.gsm.extend([-k - 0.1, -k - 0.2, -k - 0.3])
        self.pub.s.send_multipart([("fgs/" + probe).encode(), m.SerializeToString()])
        self.fits.append(m)

    def rows(self, probe, datatype, day0):
        """The expected rows of one type and day: {time: {coords: (x, y, z)}} and per-time flags and cal_time."""
        out = {}
        for p, dt, c, f in self.frames:
            if p != probe or dt != datatype:
                continue
            for i in range(len(f.bx)):
                t = f.start_time + i / f.sample_rate
                if day0 <= t < day0 + 86400.0:
                    r = out.setdefault(t, {"flags": f.flags, "cal_time": f.cal_time})
                    r[c] = (f.bx[i], f.by[i], f.bz[i])
        return dict(sorted(out.items()))


def read(path):
    r = cdf_py.Reader(path)
    return r, {name: r.values(name) for name in r.vars}


def vectors(flat):
    return [tuple(flat[i:i + 3]) for i in range(0, len(flat), 3)]


def same(a, b):
    return (math.isnan(a) and math.isnan(b)) or a == b


class LiveL2Test(at.ArchiveTestCase):
    PREFIX = "fgm-archive-l2-"

    def setUp(self):
        super().setUp()
        self.tree = os.path.join(self.tmp, "tree")
        self.inp = f"ipc://{self.tmp}/in"
        self.feed = Feed(self.ctx, self.inp)

    def start_archive(self, *extra, **kw):
        a = self.archive(self.inp, "--l2-tree", self.tree, "--l2-interval", "0.5", "--l2-grace", "0.5", *extra, **kw)
        self.feed.pub.wait_subscriber()
        return a

    def wait_file(self, path, rows_var, n, timeout=15):
        """Waits until `path` holds n records of rows_var; returns its variables."""
        deadline, got = time.time() + timeout, None
        while time.time() < deadline:
            if os.path.exists(path):
                try:
                    _, v = read(path)
                    got = len(v.get(rows_var, []))
                    if got == n:
                        return v
                except (AssertionError, KeyError, ValueError, OSError):
                    pass
            time.sleep(0.1)
        raise AssertionError(f"{path}: {rows_var} has {got} records, waited for {n}")

    def check_type(self, v, probe, dt, datatype, day0):
        want = self.feed.rows(probe, datatype, day0)
        b = f"{probe}_{dt}"
        self.assertEqual(v[b + "_time"], list(want), b)
        self.assertEqual(v[b + "_epoch"], [tt2000(t) for t in want], b)
        for c, name in enumerate(("ssl", "dsl", "gse", "gsm")):
            if f"{b}_{name}" not in v:  # no frame of the probe in that system: no variable
                self.assertFalse([f for f in self.feed.frames if f[0] == probe and f[2] == c], (b, name))
                continue
            got = vectors(v[f"{b}_{name}"])
            for (t, r), g in zip(want.items(), got):
                exp = r.get(c, (math.nan,) * 3)
                self.assertTrue(all(same(x, y) for x, y in zip(exp, g)), (b, name, t, exp, g))
        for (t, r), bt in zip(want.items(), v[b + "_btotal"]):
            x, y, z = r[0]
            self.assertAlmostEqual(bt, math.sqrt(x * x + y * y + z * z), delta=1e-12 * bt)
        self.assertEqual(v[b + "_flags"], [r["flags"] for r in want.values()])
        self.assertEqual(v[b + "_cal_time"], [r["cal_time"] for r in want.values()])

    def test_each_day_gets_its_samples_a_frame_across_midnight_is_split_and_fits_are_kept(self):
        a = self.start_archive()
        for k in range(6):  # 4 Hz FGL, 8 s frames from 20 s before midnight; the third crosses it
            self.feed.frame("tha", 0, DAY1 - 20.0 + 0.1 + 8.0 * k, 4.0, 32, seq=k)
        self.feed.frame("tha", 1, DAY0 + 43200.0 + 1 / 3, 128.0, 256, systems=(0,), seq=9)  # FGH, SSL only
        self.feed.frame("tha", 2, DAY1 - 1.0, 8.0, 16, systems=(0, 1), seq=10)  # FGE: sample 8 at midnight exactly
        for k in range(5):
            self.feed.fit("tha", DAY1 - 7.5 + 3.0 * k, k)
        p0, p1 = path_of(self.tree, "tha", DAY0), path_of(self.tree, "tha", DAY1)
        n0 = len(self.feed.rows("tha", 0, DAY0))
        self.assertGreater(n0, 64)
        self.assertLess(n0, 96, "the frame across midnight is split")
        v0 = self.wait_file(p0, "tha_fgl_time", n0)
        v1 = self.wait_file(p1, "tha_fgl_time", len(self.feed.rows("tha", 0, DAY1)))
        v0 = self.wait_file(p0, "tha_fgs_time", 3)  # the fits were published last: then the files are whole
        v1 = self.wait_file(p1, "tha_fgs_time", 2)
        self.check_type(v0, "tha", "fgl", 0, DAY0)
        self.check_type(v0, "tha", "fgh", 1, DAY0)
        self.check_type(v1, "tha", "fgl", 0, DAY1)
        self.check_type(v0, "tha", "fge", 2, DAY0)
        self.check_type(v1, "tha", "fge", 2, DAY1)
        self.assertEqual(v1["tha_fge_time"][0], DAY1, "a sample at 00:00:00 is the new day's")
        self.assertNotIn("tha_fgh_time", v1, "no FGH that day: no FGH variables")
        self.assertEqual(v0["tha_fgl_time"][-1] < DAY1 <= v1["tha_fgl_time"][0], True)
        for v, fits in ((v0, self.feed.fits[:3]), (v1, self.feed.fits[3:])):
            self.assertEqual(v["tha_fgs_time"], [m.time for m in fits])
            self.assertEqual(vectors(v["tha_fgs_dsl"]), [(m.bx, m.by, m.bz) for m in fits])
            self.assertEqual(vectors(v["tha_fgs_gse"]), [tuple(m.gse) for m in fits])
            self.assertEqual(vectors(v["tha_fgs_gsm"]), [tuple(m.gsm) for m in fits])
            self.assertEqual(v["tha_fgs_a"], [m.a for m in fits])
            self.assertEqual(v["tha_fgs_sigma"], [m.sigma for m in fits])
            self.assertEqual(v["tha_fgs_npoints"], [m.npoints for m in fits])
        r, _ = read(p0)
        self.assertEqual(r.gattrs["Logical_file_id"][0], "tha_l2_fgm_20190320_v01")
        self.assertEqual(r.gattrs["Logical_source"][0], "tha_l2_fgm")
        self.assertFalse([n for n in os.listdir(os.path.dirname(p0)) if n.endswith(".part")])
        if os.path.exists(JCDF):
            j = subprocess.run(["java", "-cp", JCDF, "uk.ac.bristol.star.cdf.util.CdfList", p0],
                               capture_output=True, text=True, timeout=120)
            self.assertEqual(j.returncode, 0, j.stderr)
            for var in ("tha_fgl_gsm", "tha_fgh_btotal", "tha_fgs_npoints"):
                self.assertIn(var, j.stdout)
        self.assertEqual(a.stop(), 0)
        self.assertRegex(a.text(), r"L2 tha: wrote .*tha_l2_fgm_20190320_v01\.cdf \(fgl \d+, fgh 256, fge 8 samples")
        self.assertRegex(a.text(), r"stopped: .*, (\d+) L2 files written \(0 failed, tha last at 20\d\d-")

    def test_an_ended_day_is_rewritten_a_grace_after_late_frames_the_current_one_each_interval(self):
        a = self.archive(self.inp, "--l2-tree", self.tree, "--l2-interval", "8", "--l2-grace", "2")
        self.feed.pub.wait_subscriber()
        # SSL only: one row a frame, so no file is caught between the rows of one raw frame.
        self.feed.frame("tha", 0, DAY0 + 100.0, 4.0, 16, systems=(0,), seq=1)
        p0, p1 = path_of(self.tree, "tha", DAY0), path_of(self.tree, "tha", DAY1)
        self.wait_file(p0, "tha_fgl_time", 16)  # a day's first frames: written at once
        self.feed.frame("tha", 0, DAY1 + 100.0, 4.0, 16, systems=(0,), seq=2)
        self.wait_file(p1, "tha_fgl_time", 16)
        first1 = time.time()
        m0, m1 = os.stat(p0).st_mtime_ns, os.stat(p1).st_mtime_ns
        self.feed.frame("tha", 0, DAY0 + 50.0, 4.0, 16, systems=(0,), seq=3)  # late, for the day that has ended
        self.feed.frame("tha", 0, DAY1 + 104.0, 4.0, 16, systems=(0,), seq=4)  # more of the current day
        time.sleep(1.5)
        self.assertEqual(os.stat(p0).st_mtime_ns, m0, "an ended day waits a grace (2 s) after its last frame")
        v0 = self.wait_file(p0, "tha_fgl_time", 32, timeout=5)  # the grace, not the interval (8 s)
        self.check_type(v0, "tha", "fgl", 0, DAY0)
        time.sleep(1.0)
        self.assertEqual(os.stat(p1).st_mtime_ns, m1, "the current day waits for its interval")
        v1 = self.wait_file(p1, "tha_fgl_time", 32, timeout=10)
        self.assertGreaterEqual(time.time() - first1, 7.0, "rewritten an interval after its last write")
        self.check_type(v1, "tha", "fgl", 0, DAY1)
        self.assertEqual(a.stop(), 0)

    def test_a_reader_never_sees_half_a_file_while_the_current_day_is_rewritten(self):
        self.start_archive()
        path = path_of(self.tree, "tha", DAY0)
        self.feed.frame("tha", 0, DAY0 + 10.0, 4.0, 64, seq=0)
        self.wait_file(path, "tha_fgl_time", 64)
        held = open(path, "rb")  # a reader that opened the old version
        held_rows = 64
        stop, seen, errors, reads = threading.Event(), set(), [], [0]

        def reader():
            while not stop.is_set():
                try:
                    with open(path, "rb") as f:
                        seen.add(os.fstat(f.fileno()).st_ino)
                        data = f.read()
                    tmp = os.path.join(self.tmp, "copy.cdf")
                    with open(tmp, "wb") as g:
                        g.write(data)
                    r = cdf_py.Reader(tmp)
                    n = len(r.values("tha_fgl_time"))
                    if n % 64 or len(r.values("tha_fgl_ssl")) != 3 * n:
                        errors.append(f"a file of {n} rows")
                    reads[0] += 1
                except Exception as e:  # noqa: BLE001 (any failure to parse is the finding)
                    errors.append(repr(e))

        th = threading.Thread(target=reader)
        th.start()
        try:
            for k in range(1, 12):  # a frame every 0.3 s: the file is rewritten every 0.5 s
                self.feed.frame("tha", 0, DAY0 + 10.0 + 16.0 * k, 4.0, 64, seq=k)
                time.sleep(0.3)
            self.wait_file(path, "tha_fgl_time", 64 * 12)
        finally:
            stop.set()
            th.join()
        self.assertEqual(errors, [])
        self.assertGreater(reads[0], 10)
        self.assertGreaterEqual(len(seen), 3, "the file was replaced several times while read")
        tmp = os.path.join(self.tmp, "held.cdf")
        with open(tmp, "wb") as g:
            g.write(held.read())
        held.close()
        self.assertEqual(len(cdf_py.Reader(tmp).values("tha_fgl_time")), held_rows, "the old version, whole")

    def test_a_restart_writes_only_what_was_left_and_a_bad_day_fails_alone(self):
        os.makedirs(os.path.join(self.tree, "thb"))
        with open(os.path.join(self.tree, "thb", "l2"), "w") as f:  # thb's files cannot be made
            f.write("in the way\n")
        a = self.start_archive()
        self.feed.frame("tha", 0, DAY0 + 5.0, 4.0, 16, seq=0)
        self.feed.frame("thb", 0, DAY0 + 5.0, 4.0, 16, systems=(0,), seq=0)  # one row: the mark must keep it
        pa = path_of(self.tree, "tha", DAY0)
        self.wait_file(pa, "tha_fgl_time", 16)
        deadline = time.time() + 10
        while time.time() < deadline and "L2 thb day 2019-03-20: not written" not in a.text():
            time.sleep(0.1)
        self.assertRegex(a.text(), r"L2 thb day 2019-03-20: not written \(tried again in 0.5 s\): .*thb.*")
        self.assertEqual(a.stop(), 0)
        self.assertRegex(a.text(), r"stopped: .*, 1 L2 files written \([1-9]\d* failed, tha last at")
        with open(os.path.join(self.tree, ".fgm-archive-l2")) as f:
            self.assertIn("row=", f.read())
        before = os.stat(pa).st_mtime_ns
        # Restarted on the same archive and tree: thb is still owed a file, tha is not.
        os.remove(os.path.join(self.tree, "thb", "l2"))
        self.feed.pub.close()
        self.feed = Feed(self.ctx, self.inp)
        b = self.start_archive(name="b", db=a.db)
        pb = path_of(self.tree, "thb", DAY0)
        self.wait_file(pb, "thb_fgl_time", 16)
        time.sleep(1.5)
        self.assertEqual(os.stat(pa).st_mtime_ns, before, "tha's day was written before the restart")
        self.assertEqual(b.stop(), 0)
        self.assertRegex(b.text(), r"stopped: .*, 1 L2 files written \(0 failed, thb last at")


if __name__ == "__main__":
    unittest.main()
