#!/usr/bin/python3
"""The mission's spin model (issue 35): `fgmcal spin-model` and `fgmcal apply
--state` against tests/support/spinmodel_ref.py, an independent transcription
of SPEDAS's thm_spinmodel (spedas/bleeding_edge 5156bfd), on state CDFs
written by tests/support/state_cdf.py (cdf_py's writer, the mission's layout):
the model inside segments, at seams, across bridged gaps, before the first and
after the last segment, in eclipse, with and without the V03 correction, at
eclipse-correction levels 0/1/2 (phase within 1e-7 deg, period 1e-9 s, last
pulse 1e-7 s); several daily files merged; bad files; and on an L1 day with
its state file: DSL within 1e-6 nT of the reference's despin of the same SSL,
the spedas SSL with the model's period per sample within 1e-9 nT.

usage: test_spin_model.py FGMCAL_BINARY SOURCE_DIR
"""
import math
import os
import random
import subprocess
import sys
import tempfile
import unittest

FGMCAL = sys.argv[1] if len(sys.argv) > 1 else "build/release/src/fgmcal"
SRC = sys.argv[2] if len(sys.argv) > 2 else "."
sys.path.insert(0, os.path.join(SRC, "tests", "support"))
sys.path.insert(0, os.path.join(SRC, "tests", "tool"))
import mission_ref  # noqa: E402
import spinmodel_ref as ref  # noqa: E402
import state_cdf  # noqa: E402
from fgm_csv import read_out  # noqa: E402

HEADER = "time,spin_phase,spin_period,last_sun_pulse,spin_count,segflags,eclipse_delta_phi"


def run(*args):
    return subprocess.run([FGMCAL, *args], capture_output=True, text=True, timeout=300)


def angdiff(a, b):
    d = (a - b) % 360.0
    return min(d, 360.0 - d)


def model_rows(stdout):
    lines = stdout.strip().split("\n")
    assert lines[0] == HEADER, lines[0]
    return [[float(v) for v in line.split(",")] for line in lines[1:]]


class SpinModelTool(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="fgmcal-spinmodel-")
        d = cls.dir = cls.tmp.name
        t0 = cls.t0 = 1205107200.0 + 0.123  # 2008-03-10
        gaps = [(t0 + 3600.0, t0 + 3647.0), (t0 + 9000.0, t0 + 9400.0)]
        ecl = [(t0 + 14000.0, t0 + 16000.0)]
        cls.syn = state_cdf.synth_segments(t0, t0 + 6 * 3600.0, period=3.05, spin_down=0.02, gaps=gaps, eclipse=ecl,
                                           seed=7)
        corr = [(t0 + 1000.0, 0.25), (t0 + 12000.0, -0.4), (t0 + 20000.0, -0.1)]
        fgm = [(cls.syn.eclipse_times[0][0] - 1.0, cls.syn.eclipse_times[0][1] + 1.0, 1.75)]
        cls.state = os.path.join(d, "tha_l1_state_20080310.cdf")
        state_cdf.write_state(cls.state, "a", cls.syn.segments, ecl_segments=cls.syn.ecl_segments, correction=corr,
                              ecl_fgm_corr=fgm)
        rng = random.Random(5)
        times = []
        segs = cls.syn.segments + cls.syn.ecl_segments
        for s in segs:  # the start (a seam), inside, the end
            times += [s["t1"], s["tend"], s["t1"] + rng.random() * (s["tend"] - s["t1"])]
        for a, b in gaps:  # inside the bridged gaps
            times += [a + (b - a) * f for f in (0.01, 0.37, 0.5, 0.93)]
        first, last = cls.syn.segments[0]["t1"], max(s["tend"] for s in segs)
        times += [first - 0.5, first - 100.3, first - 7300.0, last + 0.5, last + 250.7, last + 7300.0]
        times += [t0 + rng.random() * 6 * 3600.0 for _ in range(300)]
        cls.times = sorted(times)
        cls.times_csv = os.path.join(d, "times.csv")
        with open(cls.times_csv, "w") as f:
            f.write("probe,time\n" + "".join("a,%r\n" % t for t in cls.times))

    def compare(self, level, correction, files=None, probe_files=None):
        args = ["spin-model", "--state", ",".join(files or [self.state]), "--times", self.times_csv,
                "--eclipse-corrections", str(level)]
        if not correction:
            args.append("--no-phase-correction")
        p = run(*args)
        self.assertEqual(p.returncode, 0, p.stderr)
        got = model_rows(p.stdout)
        m = ref.load_state(probe_files or [self.state], "a", level=level)
        want = m.interp_t(self.times, use_spinphase_correction=correction)
        self.assertEqual(len(got), len(self.times))
        worst = [0.0] * 4
        for i, row in enumerate(got):
            self.assertEqual(row[0], self.times[i])
            e = [angdiff(row[1], want.spinphase[i]), abs(row[2] - want.spinper[i]), abs(row[3] - want.t_last[i]),
                 abs(row[6] - want.eclipse_delta_phi[i])]
            worst = [max(a, b) for a, b in zip(worst, e)]
            self.assertLess(e[0], 1e-7, "phase at %r" % self.times[i])
            self.assertLess(e[1], 1e-9, "period at %r" % self.times[i])
            self.assertLess(e[2], 1e-7, "last pulse at %r" % self.times[i])
            self.assertLess(e[3], 1e-7, "eclipse delta phi at %r" % self.times[i])
            self.assertEqual(row[4], want.spincount[i], "spin count at %r" % self.times[i])
            self.assertEqual(int(row[5]), want.segflag[i], "segflags at %r" % self.times[i])
            self.assertTrue(0.0 <= row[1] < 360.0 or not correction)
        print("\nlevel %d, V03 %s: worst phase %.3g deg, period %.3g s, last pulse %.3g s, delta phi %.3g deg" %
              (level, "on" if correction else "off", *worst), file=sys.stderr)
        return got, worst

    def test_each_level_with_and_without_the_v03_correction_equals_the_transcription(self):
        for level in (0, 1, 2):
            for corr in (True, False):
                with self.subTest(level=level, correction=corr):
                    self.compare(level, corr)

    def test_the_correction_and_the_levels_change_what_they_should(self):
        with_c, _ = self.compare(0, True)
        without, _ = self.compare(0, False)
        self.assertTrue(any(angdiff(a[1], b[1]) > 0.1 for a, b in zip(with_c, without)), "V03 correction applied")
        self.assertEqual([r[3] for r in with_c], [r[3] for r in without], "the correction moves the phase only")
        l1, _ = self.compare(1, True)
        l2, _ = self.compare(2, True)
        self.assertTrue(any(a[6] != b[6] for a, b in zip(l1, l2)), "level 2 adds the FGM offsets to delta phi")
        self.assertTrue(any(r[6] != 0.0 for r in l1), "eclipse delta phi in the eclipse model")

    def test_daily_files_merge_and_a_segment_in_two_files_counts_once(self):
        t0 = 1205107200.0
        syn = state_cdf.synth_segments(t0 - 86400.0 + 0.5, t0 + 2 * 86400.0 - 0.5, period=3.0, spin_down=0.01,
                                       seed=3, day_files=True)
        root = os.path.join(self.dir, "tree")
        paths = state_cdf.write_days(root, "a", syn)
        self.assertEqual(len(paths), 3)
        # The same middle day again under a _v02 name: its segments are in two files.
        dup = os.path.join(root, "tha_l1_state_20080310_v02.cdf")
        with open(paths[1], "rb") as f, open(dup, "wb") as g:
            g.write(f.read())
        times = [t0 - 10.0, t0 - 0.001, t0, t0 + 0.001, t0 + 1.5, t0 + 43200.3, t0 + 86400.0 - 0.7, t0 + 86400.0 + 2.2]
        with open(self.times_csv + ".days", "w") as f:
            f.write("time\n" + "".join("%r\n" % t for t in times))
        want = ref.load_state(paths, "a", level=0).interp_t(times)
        for files in (paths, [paths[2], dup, paths[0], paths[1]]):
            p = run("spin-model", "--state", files[0], "--state", ",".join(files[1:]), "--times",
                    self.times_csv + ".days")
            self.assertEqual(p.returncode, 0, p.stderr)
            got = model_rows(p.stdout)
            for i, row in enumerate(got):
                self.assertLess(angdiff(row[1], want.spinphase[i]), 1e-7, times[i])
                self.assertLess(abs(row[3] - want.t_last[i]), 1e-7, times[i])
                self.assertEqual(row[4], want.spincount[i], times[i])

    def test_jcdf_reads_the_tests_state_files_as_meant(self):
        """state_cdf.py writes the state files: JCDF, an independent reader, must read them as meant."""
        import re
        p = subprocess.run(["java", "-cp", "/usr/share/java/jcdf.jar", "uk.ac.bristol.star.cdf.util.CdfList", "-data",
                            self.state], capture_output=True, text=True, timeout=120)
        self.assertEqual(p.returncode, 0, p.stderr)
        for var, key in (("tha_spin_tend", "tend"), ("tha_spin_spinper", "spinper"), ("tha_spin_c", "c"),
                         ("tha_spin_nspins", "nspins"), ("tha_spin_segflags", "segflags")):
            block = p.stdout.split("Variable " + var + ":")[1].split("Variable ")[0] if ("Variable " + var + ":") in \
                p.stdout else p.stdout.split(var + " ")[1].split("Variable ")[0]
            self.assertIn("DEPEND_TIME:\ttha_spin_time", block, var)
            vals = [float(v) for _, v in re.findall(r"^\s*(\d+):\t(.*)$", block, re.M)]
            want = [float(s_[key]) for s_ in self.syn.segments]
            self.assertEqual(len(vals), len(want), var)
            for a, b in zip(vals, want):
                self.assertLessEqual(abs(a - b), 2 * math.ulp(b) if b else 0.0, var)

    def test_at_takes_unix_and_iso_times_and_far_times_are_said_once(self):
        p = run("spin-model", "--state", self.state, "--at", repr(self.t0 + 100.0), "--at", "2008-03-10T01:00:00Z",
                "--at", repr(self.t0 - 10 * 3600.0), "--at", repr(self.t0 - 9 * 3600.0))
        self.assertEqual(p.returncode, 0, p.stderr)
        rows = model_rows(p.stdout)
        self.assertEqual(rows[1][0], 1205110800.0)
        self.assertEqual(p.stderr.count("more than 1 h outside the model"), 1, p.stderr)
        self.assertIn("2 of 4 times", p.stderr)

    def test_bad_state_files_name_the_file_and_the_variable(self):
        cases = {"missing_spin": "tha_spin_tend", "backwards": "out of order", "zero_spinper": "tha_spin_spinper",
                 "mismatched_counts": "records"}
        for bad, words in cases.items():
            with self.subTest(bad=bad):
                path = os.path.join(self.dir, "tha_l1_state_bad_%s.cdf" % bad)
                state_cdf.write_state(path, "a", self.syn.segments, bad=bad)
                p = run("spin-model", "--state", path, "--at", repr(self.t0))
                self.assertEqual(p.returncode, 1, p.stderr)
                self.assertEqual(p.stdout, "", "nothing written")
                self.assertEqual(len(p.stderr.strip().split("\n")), 1, p.stderr)
                self.assertIn(path, p.stderr)
                self.assertIn(words, p.stderr.replace("th?_", "tha_"))
        p = run("spin-model", "--state", self.state, "--at", "yesterday")
        self.assertEqual(p.returncode, 2, p.stderr)
        self.assertIn("--at", p.stderr)


CAL = "2008-01-01T00:00:00Z 1.5 -2.25 3.5 0.0821 0.0041 -0.9961 0.0012 -0.9999 -0.0021 -0.9962 -0.0031 0.0849 3.0\n"


class L1WithState(unittest.TestCase):
    """An L1 day and its state file through `fgmcal apply --state`."""

    @classmethod
    def setUpClass(cls):
        import test_cdf  # the L1 layout helpers (header bytes, the mission's header rule, the writer)
        cls.tmp = tempfile.TemporaryDirectory(prefix="fgmcal-l1state-")
        d = cls.tmp.name
        t0 = 1205107200.0 + 0.123
        cls.syn = state_cdf.synth_segments(t0, t0 + 6 * 3600.0, period=3.05, spin_down=0.02,
                                           gaps=[(t0 + 13500.0, t0 + 13547.0)], eclipse=[(t0 + 14000.0, t0 + 16000.0)],
                                           seed=11)
        cls.state = os.path.join(d, "tha_l1_state_20080310.cdf")
        state_cdf.write_state(cls.state, "a", cls.syn.segments, ecl_segments=cls.syn.ecl_segments,
                              correction=[(t0 + 1000.0, 0.25), (t0 + 20000.0, -0.4)])
        cls.cal = os.path.join(d, "tha_fgmcal.txt")
        with open(cls.cal, "w") as f:
            f.write(CAL)
        # FGL at 4 Hz, averaged on board (filter 2: Mfilter takes the spin period), across a gap and an eclipse.
        times, counts, heds, hed_times = [], [], [], []
        t = t0 + 13400.0
        for k in range(45):
            heds.append(test_cdf.header("fgl", 0, 2, 0, (8, 8, 8)))
            hed_times.append(t)
            for i in range(256):
                ph = 2 * math.pi * (t + i / 4.0) / 3.05
                counts.append([int(132000 + 60000 * math.sin(ph + c)) for c in range(3)])
                times.append(t + i / 4.0)
            t += 64.0
        cls.rows = test_cdf.mission_rows("fgl", times, counts, heds, hed_times)
        cls.counts = counts
        cls.l1 = os.path.join(d, "tha_l1_fgm_20080310_v01.cdf")
        test_cdf.make_l1(cls.l1, {"fgl": (times, counts, heds, hed_times)})
        cls.dir = d

    def apply(self, *extra):
        out = os.path.join(self.dir, "out_%d.csv" % len(extra))
        p = run("apply", "--cal", self.cal, "--in", self.l1, "--datatype", "fgl", "--profile", "spedas",
                "--spin-tone", "off", "--dac-correction", "off", "--coordinates", "ssl,dsl", "--out", out, *extra)
        self.assertEqual(p.returncode, 0, p.stderr)
        header, rows = read_out(out)
        return (header, [[float(v) for v in r] for r in rows]), p.stderr

    def test_ssl_takes_the_models_period_and_dsl_its_phase(self):
        (header, rows), err = self.apply("--state", self.state)
        self.assertIn("spin model of " + self.state, err)
        col = {n: i for i, n in enumerate(header)}
        model = ref.load_state([self.state], "a", level=0)
        m = model.interp_t([r["time"] for r in self.rows])
        recs = mission_ref.parse_cal(CAL, 0)
        worst_ssl = worst_dsl = 0.0
        for i, (row, out) in enumerate(zip(self.rows, rows)):
            self.assertEqual(out[col["time"]], row["time"])
            want = mission_ref.calibrate(recs, dict(row, spin=m.spinper[i]), 0, self.counts[i])
            x, y, z = out[col["bx"]], out[col["by"]], out[col["bz"]]
            worst_ssl = max(worst_ssl, abs(x - want[0]), abs(y - want[1]), abs(z - want[2]))
            phi = m.spinphase[i] * math.pi / 180.0
            dx, dy = x * math.cos(phi) - y * math.sin(phi), x * math.sin(phi) + y * math.cos(phi)
            worst_dsl = max(worst_dsl, abs(out[col["bx_dsl"]] - dx), abs(out[col["by_dsl"]] - dy),
                            abs(out[col["bz_dsl"]] - z))
        print("\nL1 + state: worst |SSL - ref| %.3g nT, |DSL - ref despin| %.3g nT" % (worst_ssl, worst_dsl),
              file=sys.stderr)
        self.assertLess(worst_ssl, 1e-9)
        self.assertLess(worst_dsl, 1e-6)
        # The model's period (3.05 s) is not the cal record's (3.0 s): without it SSL differs.
        (_, plain), err = self.apply()
        self.assertGreater(max(abs(a[col["bx"]] - b[col["bx"]]) for a, b in zip(rows, plain)), 1e-4)
        self.assertTrue(all(math.isnan(r[col["bx_dsl"]]) for r in plain))
        self.assertIn("an L1 file carries no phase and no --state was given", err)
        self.assertIn("Mfilter took the cal file's spin period", err)

    def test_spin_fits_are_bounded_by_the_models_pulses(self):
        fits = os.path.join(self.dir, "fgs.csv")
        _, err = self.apply("--state", self.state, "--spin-fits", fits)
        with open(fits) as f:
            head = f.readline().strip().split(",")
            fit_rows = [[float(v) for v in line.split(",")] for line in f if line.strip()]
        self.assertGreater(len(fit_rows), 500, err)
        model = ref.load_state([self.state], "a", level=0)
        # Each spin's time is the middle of two of the model's sun pulses.
        t = [r[head.index("time")] for r in fit_rows]
        m = model.interp_t(t)
        for i, ti in enumerate(t):
            half = ti - m.t_last[i]
            self.assertLess(abs(half - m.spinper[i] / 2.0), 2e-3, "spin %d at %r" % (i, ti))

    def test_spin_harmonics_take_the_models_phase_and_its_eclipses_as_shadows(self):
        import numpy as np
        import test_spin_harmonics as sh
        tables = os.path.join(self.dir, "spin_cal")
        os.makedirs(tables, exist_ok=True)
        table = sh.table_rows(40.0)
        sh.write_table(os.path.join(tables, "tha_default_avgdist.txt"), table)
        (header, rows), err = self.apply("--state", self.state, "--spin-harmonics", tables)
        col = {n: i for i, n in enumerate(header)}
        model = ref.load_state([self.state], "a", level=0)
        m = model.interp_t([r["time"] for r in self.rows])
        shadows = model.shadows()
        self.assertTrue(shadows)
        recs = mission_ref.parse_cal(CAL, 0)
        M = recs[0]["M"]
        corrected = in_shadow = 0
        worst = 0.0
        for i, (row, out) in enumerate(zip(self.rows, rows)):
            want = np.array(mission_ref.calibrate(recs, dict(row, spin=m.spinper[i]), 0, self.counts[i])[:3])
            shadow = any(a <= row["time"] < b for a, b in shadows)
            flags = int(out[col["flags"]])
            if shadow:
                in_shadow += 1
                self.assertFalse(flags & sh.FLAG_HARMONICS, row["time"])
            else:
                corrected += 1
                self.assertTrue(flags & sh.FLAG_HARMONICS, row["time"])
                T = m.spinper[i]
                k = 128.0 / 4.0 * math.sin(math.pi / 128.0 / T) / math.sin(math.pi / 4.0 / T)
                want = want - np.array([k, k, 1.0]) * (M @ sh.interp(table, m.spinphase[i]))
            got = np.array([out[col["bx"]], out[col["by"]], out[col["bz"]]])
            worst = max(worst, float(np.max(np.abs(got - want))))
        self.assertGreater(corrected, 1000)
        self.assertGreater(in_shadow, 1000)
        self.assertLess(worst, 1e-9)
        self.assertIn("in shadow", err)

    def test_attitude_from_a_state_cdf_applies_its_spin_axis_corrections(self):
        t0 = self.rows[0]["time"] - 600.0
        ras = [(t0 + 60.0 * i, 280.0 + 0.001 * i) for i in range(80)]
        dec = [(t, -60.0 - 0.0005 * i) for i, (t, _) in enumerate(ras)]
        # One time variable for the phase and spin-axis corrections (the mission's layout).
        ct = [t0 + 300.0, t0 + 2000.0, t0 + 3500.0]
        rc = list(zip(ct, (0.1, 0.35, -0.2)))
        dc = list(zip(ct, (-0.2, 0.15, 0.05)))
        state = os.path.join(self.dir, "tha_l1_state_att.cdf")
        state_cdf.write_state(state, "a", self.syn.segments, correction=list(zip(ct, (0.0, 0.0, 0.0))), spinras=ras,
                              spindec=dec, spinras_correction=rc, spindec_correction=dc)
        times = [t for t, _ in ras]
        cra = ref.apply_spinaxis_correction(times, [v for _, v in ras], [t for t, _ in rc], [v for _, v in rc])
        cdec = ref.apply_spinaxis_correction(times, [v for _, v in dec], [t for t, _ in dc], [v for _, v in dc])
        corrected = os.path.join(self.dir, "att_corrected.csv")
        raw = os.path.join(self.dir, "att_raw.csv")
        for path, (r_, d_) in ((corrected, (cra, cdec)), (raw, ([v for _, v in ras], [v for _, v in dec]))):
            with open(path, "w") as f:
                f.write("time,spinras,spindec\n" + "".join("%r,%r,%r\n" % x for x in zip(times, r_, d_)))
        outs = {}
        for name, att in (("state", state), ("corrected", corrected), ("raw", raw)):
            out = os.path.join(self.dir, "att_%s.csv" % name)
            p = run("apply", "--cal", self.cal, "--in", self.l1, "--datatype", "fgl", "--state", self.state,
                    "--coordinates", "gse,gsm", "--attitude", att, "--out", out)
            self.assertEqual(p.returncode, 0, p.stderr)
            with open(out) as f:
                outs[name] = f.read()
        self.assertEqual(outs["state"], outs["corrected"])
        self.assertNotEqual(outs["state"], outs["raw"])


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1])
