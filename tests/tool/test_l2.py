#!/usr/bin/python3
"""The mission's daily L2 files (issue 36): `fgmcal l2` on one L1 day writes
ROOT/tha/l2/fgm/YYYY/tha_l2_fgm_YYYYMMDD_v01.cdf with every data type and the
FGL spin fits in one file, each variable bit for bit what `fgmcal apply --state
... --attitude ... --coordinates ssl,dsl,gse,gsm --spin-fits` writes (read back
by tests/support/cdf_py.py's reader, an implementation apart from fgmcal's),
ISTP attributes (Logical_file_id the stem, Parents the inputs,
COORDINATE_SYSTEM on every vector), and JCDF reads it.

usage: test_l2.py FGMCAL_BINARY SOURCE_DIR
"""
import math
import os
import random
import struct
import subprocess
import sys
import tempfile
import time
import unittest

FGMCAL = sys.argv[1] if len(sys.argv) > 1 else "build/release/src/fgmcal"
SRC = sys.argv[2] if len(sys.argv) > 2 else "."
sys.path.insert(0, os.path.join(SRC, "tests", "support"))
sys.path.insert(0, os.path.join(SRC, "tests", "tool"))
import cdf_py  # noqa: E402
import state_cdf  # noqa: E402
import test_cdf  # noqa: E402  (the L1 layout: packets of changing state, the writer)

JCDF = "/usr/share/java/jcdf.jar"
TYPES = ("fgl", "fgh", "fge")
VECTORS = ("ssl", "dsl", "gse", "gsm")


def run(*args):
    return subprocess.run([FGMCAL, *args], capture_output=True, text=True, timeout=300)


def bits(values):
    """Values as exact bit patterns (NaN equal to NaN)."""
    out = []
    for v in values:
        if isinstance(v, float):
            out.append(struct.pack("<d", v))
        elif isinstance(v, (list, tuple)):
            out.append(tuple(bits(v)))
        else:
            out.append(v)
    return out


def write_day(d, t0, name="tha_l1_fgm_20200101_v01.cdf", seed=23):
    """An L1 day (the FGL, FGH and FGE packets of test_cdf) and its state file."""
    rng = random.Random(seed)
    data = {dt: test_cdf.packets(dt, rng) for dt in TYPES}
    l1 = os.path.join(d, name)
    test_cdf.make_l1(l1, data)
    return l1


def write_state(path, t0, seed=4):
    syn = state_cdf.synth_segments(t0 - 3600.0 + 0.25, t0 + 7200.0, period=2.98, spin_down=0.01, seed=seed,
                                   gaps=[(t0 + 30.0, t0 + 41.0)])
    ras = [(t0 - 3600.0 + 60.0 * i, 20.0 + 0.003 * i) for i in range(200)]
    dec = [(t, 71.0 - 0.002 * i) for i, (t, _) in enumerate(ras)]
    ct = [t0 - 100.0, t0 + 500.0]
    state_cdf.write_state(path, "a", syn.segments, correction=list(zip(ct, (0.2, -0.3))), spinras=ras, spindec=dec,
                          spinras_correction=list(zip(ct, (0.05, 0.1))), spindec_correction=list(zip(ct, (0.0, -0.02))))
    return path


class L2Day(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="fgmcal-l2-")
        d = cls.dir = cls.tmp.name
        cls.cal = os.path.join(d, "tha_fgmcal.txt")
        with open(cls.cal, "w") as f:
            f.write(test_cdf.CAL)
        cls.l1 = write_day(d, test_cdf.T0)
        cls.state = write_state(os.path.join(d, "tha_l1_state_20200101.cdf"), test_cdf.T0)
        cls.root = os.path.join(d, "l2")
        p = run("l2", "--cal", cls.cal, "--in", cls.l1, "--state", cls.state, "--out-tree", cls.root)
        assert p.returncode == 0, p.stderr
        cls.out = os.path.join(cls.root, "tha", "l2", "fgm", "2020", "tha_l2_fgm_20200101_v01.cdf")
        assert p.stdout.strip() == cls.out, p.stdout
        cls.apply_out = os.path.join(d, "x.cdf")
        q = run("apply", "--cal", cls.cal, "--in", cls.l1, "--profile", "spedas", "--state", cls.state, "--attitude",
                cls.state, "--coordinates", "ssl,dsl,gse,gsm", "--spin-fits", os.path.join(d, "fgs.cdf"), "--out",
                cls.apply_out)
        assert q.returncode == 0, q.stderr

    def test_every_variable_equals_apply_bit_for_bit(self):
        r = cdf_py.Reader(self.out)
        for dt in TYPES:
            a = cdf_py.Reader(os.path.join(self.dir, f"x_{dt}.cdf"))
            names = [n for n in a.vars if n.startswith(f"tha_{dt}_")]
            for v in [f"tha_{dt}_{s}" for s in VECTORS + ("btotal", "time", "epoch", "flags", "cal_time")]:
                self.assertIn(v, names)
            for n in names:
                self.assertIn(n, r.vars, n)
                self.assertEqual(bits(r.values(n)), bits(a.values(n)), n)
        fits = cdf_py.Reader(os.path.join(self.dir, "fgs_fgl.cdf"))
        fgs = [n for n in fits.vars if n.startswith("tha_fgs_")]
        for v in ("tha_fgs_dsl", "tha_fgs_gse", "tha_fgs_gsm", "tha_fgs_btotal", "tha_fgs_sigma", "tha_fgs_npoints",
                  "tha_fgs_time", "tha_fgs_epoch"):
            self.assertIn(v, fgs)
        for n in fgs:
            self.assertIn(n, r.vars, n)
            self.assertEqual(bits(r.values(n)), bits(fits.values(n)), n)
        self.assertGreater(len(r.values("tha_fgs_time")), 10, "spin fits from the model")
        dsl = r.values("tha_fgl_dsl")
        self.assertFalse(any(math.isnan(x) for x in dsl[:30]), "DSL from the spin model")

    def test_istp_attributes_name_the_file_and_its_inputs(self):
        r = cdf_py.Reader(self.out)
        self.assertEqual(r.gattrs["Logical_file_id"][0], "tha_l2_fgm_20200101_v01")
        self.assertTrue(r.gattrs["Logical_file_id"][0].startswith(r.gattrs["Logical_source"][0]))
        # ISTP: a CDF parent as "CDF>" and its logical file id.
        self.assertEqual(list(r.gattrs["Parents"].values()), ["CDF>tha_l1_fgm_20200101_v01", "CDF>tha_l1_state_20200101"])
        for dt in TYPES + ("fgs",):
            for s in VECTORS:
                n = f"tha_{dt}_{s}"
                if n not in r.vars:
                    self.assertEqual((dt, s), ("fgs", "ssl"))
                    continue
                num = r.vars[n]["num"]
                self.assertEqual(r.vattrs["COORDINATE_SYSTEM"][num], s.upper(), n)
                self.assertEqual(r.vattrs["DEPEND_TIME"][num], f"tha_{dt}_time", n)
                self.assertEqual(r.vattrs["DEPEND_0"][num], f"tha_{dt}_epoch", n)
        self.assertFalse(os.path.exists(self.out + ".part"))

    def test_jcdf_reads_every_variable(self):
        p = subprocess.run(["java", "-cp", JCDF, "uk.ac.bristol.star.cdf.util.CdfList", self.out],
                           capture_output=True, text=True, timeout=120)
        self.assertEqual(p.returncode, 0, p.stderr)
        r = cdf_py.Reader(self.out)
        for n in r.vars:
            self.assertIn(n, p.stdout, n)

    def test_without_state_or_with_a_bad_name_nothing_is_written(self):
        p = run("l2", "--cal", self.cal, "--in", self.l1, "--out-tree", os.path.join(self.dir, "none"))
        self.assertEqual(p.returncode, 2, p.stderr)
        self.assertIn("--state", p.stderr)
        odd = os.path.join(self.dir, "day.cdf")
        with open(self.l1, "rb") as f, open(odd, "wb") as g:
            g.write(f.read())
        p = run("l2", "--cal", self.cal, "--in", odd, "--state", self.state, "--out-tree", os.path.join(self.dir, "no"))
        self.assertEqual(p.returncode, 1, p.stderr)
        self.assertIn("th?_l1_fgm_YYYYMMDD_v01.cdf", p.stderr)
        self.assertFalse(os.path.exists(os.path.join(self.dir, "no")))


def l1_day(path, t0, seed):
    """One day of FGL (4/16 Hz packets) and FGH from t0 + 600 s, in the L1 layout."""
    rng = random.Random(seed)
    data = {}
    for dt, rate, n in (("fgl", 4.0, 40), ("fgh", 128.0, 128)):
        times, counts, heds, hed_times = [], [], [], []
        t = t0 + 600.0
        for k in range(20):
            code = 0 if dt == "fgh" else (0, 2)[k % 2]
            r = rate if dt == "fgh" else 2.0 ** (2 + code)
            heds.append(test_cdf.header(dt, code, 2, 0, (8, 8, 8)))
            hed_times.append(t)
            for i in range(n):
                ph = 2 * math.pi * (t + i / r) / 2.98
                times.append(t + i / r)
                counts.append([int(132000 + 60000 * math.sin(ph + c) + rng.choice((0, 0, 1600))) for c in range(3)])
            t += n / r
        data[dt] = (times, counts, heds, hed_times)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    test_cdf.make_l1(path, data)


DAY0 = 1577836800.0  # 2020-01-01


def make_tree(d):
    """The mission's L1 tree under d/in: three days of probe A (2020-01-01..03), its cal file, the state files
    of those days and their neighbours. Returns (tree, L1 files, state files)."""
    tree = os.path.join(d, "in")
    cal_dir = os.path.join(tree, "tha", "l1", "fgm", "0000")
    os.makedirs(cal_dir)
    with open(os.path.join(cal_dir, "tha_fgmcal.txt"), "w") as f:
        f.write(test_cdf.CAL)
    l1 = []
    for k in range(3):
        p = os.path.join(tree, "tha", "l1", "fgm", "2020", "tha_l1_fgm_202001%02d_v01.cdf" % (k + 1))
        l1_day(p, DAY0 + 86400.0 * k, seed=k)
        l1.append(p)
    syn = state_cdf.synth_segments(DAY0 - 86400.0 + 0.3, DAY0 + 4 * 86400.0 - 0.3, period=2.98, spin_down=0.01,
                                   seed=9, day_files=True)
    ras = [(DAY0 - 86400.0 + 600.0 * i, 20.0 + 0.003 * i) for i in range(5 * 144)]
    dec = [(t, 71.0 - 0.002 * i) for i, (t, _) in enumerate(ras)]
    return tree, l1, state_cdf.write_days(tree, "a", syn, spinras=ras, spindec=dec)


class L2Tree(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="fgmcal-l2tree-")
        cls.tree, cls.l1, cls.states = make_tree(cls.tmp.name)
        cls.out = os.path.join(cls.tmp.name, "out")

    def l2(self, *extra):
        return run("l2", "--tree", self.tree, "--out-tree", self.out, "--probes", "a", "--from", "2020-01-01", "--to",
                   "2020-01-03", "-j", "2", *extra)

    def out_of(self, k):
        return os.path.join(self.out, "tha", "l2", "fgm", "2020", "tha_l2_fgm_202001%02d_v01.cdf" % (k + 1))

    def test_a_tree_of_three_days_then_up_to_date_then_one_changed_then_one_broken(self):
        p = self.l2()
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn("3 written, 0 up to date, 0 failed, 0 without L1", p.stderr)
        self.assertIn("no spin-harmonic tables", p.stderr)
        for k in range(3):
            self.assertTrue(os.path.exists(self.out_of(k)), k)
        # The middle day equals the one-day command on the same inputs, bit for bit.
        one = os.path.join(self.tmp.name, "one")
        day_states = [s for s in self.states if any(x in s for x in ("20200101", "20200102", "20200103"))]
        q = run("l2", "--cal", os.path.join(self.tree, "tha", "l1", "fgm", "0000", "tha_fgmcal.txt"), "--in",
                self.l1[1], "--state", ",".join(day_states), "--out-tree", one)
        self.assertEqual(q.returncode, 0, q.stderr)
        a, b = cdf_py.Reader(self.out_of(1)), cdf_py.Reader(q.stdout.strip())
        self.assertEqual(sorted(a.vars), sorted(b.vars))
        self.assertEqual(list(a.gattrs["Parents"].values()), ["CDF>tha_l1_fgm_20200102_v01", "CDF>tha_l1_state_20200101",
                                                            "CDF>tha_l1_state_20200102", "CDF>tha_l1_state_20200103"])
        for n in a.vars:
            self.assertEqual(bits(a.values(n)), bits(b.values(n)), n)
        self.assertGreater(len(a.values("tha_fgs_time")), 10)
        # A second run writes nothing.
        before = [os.stat(self.out_of(k)).st_mtime_ns for k in range(3)]
        p = self.l2()
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn("0 written, 3 up to date, 0 failed", p.stderr)
        self.assertEqual([os.stat(self.out_of(k)).st_mtime_ns for k in range(3)], before)
        # One changed input (the last day's state file is the middle day's neighbour too).
        os.utime(self.l1[0])  # now: newer than its output
        p = self.l2()
        self.assertIn("1 written, 2 up to date, 0 failed", p.stderr)
        self.assertNotEqual(os.stat(self.out_of(0)).st_mtime_ns, before[0])
        # One broken L1 day fails alone, named with its reason; the others are written.
        with open(self.l1[2], "r+b") as f:
            f.truncate(300)
        p = self.l2("--force")
        self.assertEqual(p.returncode, 1, p.stderr)
        self.assertIn("2 written, 0 up to date, 1 failed", p.stderr)
        self.assertIn("tha 2020-01-03 failed (" + self.l1[2] + ")", p.stderr)
        self.assertFalse(os.path.exists(self.out_of(2) + ".part"))
        # A day without L1 is counted, not failed.
        p = run("l2", "--tree", self.tree, "--out-tree", self.out, "--probes", "a,b", "--from", "2020-01-01", "--to",
                "2020-01-02")
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn("0 written, 2 up to date, 0 failed, 2 without L1", p.stderr)

    def test_each_days_process_gets_its_cpu_share_and_huge_pages_in_its_environment(self):
        # The day's process is caught while it waits on its cal file, a FIFO here, and its
        # environment read from /proc; then the cal text is written and the day completes.
        d = tempfile.mkdtemp(dir=self.tmp.name)
        tree, _, _ = make_tree(d)
        cal = os.path.join(tree, "tha", "l1", "fgm", "0000", "tha_fgmcal.txt")
        os.remove(cal)
        os.mkfifo(cal)
        env = dict(os.environ, GLIBC_TUNABLES="glibc.malloc.arena_max=3")
        env.pop("FGMCAL_THREADS", None)
        p = subprocess.Popen([FGMCAL, "l2", "--tree", tree, "--out-tree", os.path.join(d, "out"), "--probes", "a",
                              "--from", "2020-01-02", "--to", "2020-01-02", "-j", "2"], env=env,
                             stderr=subprocess.PIPE, text=True)
        child_env = None
        deadline = time.monotonic() + 60
        while child_env is None and time.monotonic() < deadline and p.poll() is None:
            for pid in os.listdir("/proc"):
                try:
                    with open(f"/proc/{pid}/cmdline", "rb") as f:
                        argv = f.read().split(b"\0")
                    # This test's day only: other tests running at once start `--in` processes too.
                    if b"--in" in argv and tree.encode() in b" ".join(argv) and int(pid) != p.pid:
                        with open(f"/proc/{pid}/environ", "rb") as f:
                            child_env = f.read()
                except (OSError, ValueError):
                    continue
            time.sleep(0.01)
        # The cal text lets the day go on, seen or not. Opened without blocking, so a
        # day that never reads its cal file fails this test instead of hanging it.
        fd = -1
        while fd < 0 and time.monotonic() < deadline and p.poll() is None:
            try:
                fd = os.open(cal, os.O_WRONLY | os.O_NONBLOCK)
            except OSError:  # ENXIO: no reader yet
                time.sleep(0.01)
        if fd >= 0:
            os.set_blocking(fd, True)
            os.write(fd, test_cdf.CAL.encode())
            os.close(fd)
        else:
            p.kill()
        _, err = p.communicate(timeout=120)
        self.assertEqual(p.returncode, 0, err)
        self.assertIn("1 written", err)
        self.assertIsNotNone(child_env, "no day process seen")
        share = min(max(len(os.sched_getaffinity(0)) // 2, 1), 4)
        self.assertIn(b"\0FGMCAL_THREADS=%d\0" % share, child_env)
        # glibc parses its tunables in place, writing a NUL over each ':', so the
        # process's own view of its environment shows the two as separate strings.
        self.assertIn(b"\0GLIBC_TUNABLES=glibc.malloc.arena_max=3\0glibc.malloc.hugetlb=1\0", child_env)
        self.assertEqual(child_env.count(b"GLIBC_TUNABLES="), 1)


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1])
