#!/usr/bin/python3
"""`fgmcal apply --profile spedas` against an independent transcription of the
mission's default processing (tests/support/mission_ref.py, written from
MISSION_PROCESSING.md), and a simulated perigee pass with the hardware's DAC
jumps. Every row is compared: values (NaN where NaN), flags, cal_time, count.

usage: test_mission_profile.py FGMCAL_BINARY SOURCE_DIR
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
import mission_ref as ref  # noqa: E402
from fgm_csv import read_out, write_rows  # noqa: E402

E = 4  # probe index of "the"

# Probe E, 16-token records, the first after the data's start (backward drift),
# a record change across 2024-05-25 (Bz unusable from then on).
CAL_E = (
    "2024-05-24T23:55:00.000Z 1.5 -2.25 3.5 0.01 0.02 -1.001 0.003 -0.998 0.004 -1.002 0.005 -0.006 3.0 1.25 0.9\n"
    "2024-05-24T23:58:30Z -0.5 0.75 -1.25 0.0821 0.0041 -0.9961 0.0012 -0.9999 -0.0021 -0.9962 -0.0031 0.0849"
    " 2.97 -0.75 -0.6\n"
    "2024-05-25T00:00:10Z 0.1 0.2 0.3 0.02 -0.01 -1.0 0.001 -1.0 0.002 -1.0 0.003 -0.004 3.02 2.0 0.3\n"
)


def run(*args, stdin=None):
    return subprocess.run([FGMCAL, *args], capture_output=True, text=True, timeout=300, input=stdin)


def perigee_rows(t0, probe, blocks, seed=5):
    """Rows of several data types from one simulated perigee pass, in blocks
    (so every series runs across blocks of other types)."""
    rng = random.Random(seed)
    rows = []
    for (dt, rate, seconds, start, mode_p) in blocks:
        smooth, meas = ref.perigee_ticks(seconds, probe, t0=start)
        got = ref.sample(meas, dt, rate)
        truth = ref.sample(smooth, dt, rate)
        filt = 2 if dt != "fge" else 0
        for i in range(len(got[0])):
            mode = 1 if rng.random() < mode_p else 0
            rows.append(dict(time=t0 + start + i / rate, type=dt, rate=rate, range=8, mode=mode, filter=filt,
                             spin=0.0, b=[got[c][i] for c in range(3)], truth=[truth[c][i] for c in range(3)]))
    return rows


class Compare(unittest.TestCase):
    def assert_rows_equal(self, out_path, want, tol=1e-9):
        header, got = read_out(out_path)
        self.assertEqual(header[:6], ["time", "bx", "by", "bz", "flags", "cal_time"])
        self.assertEqual(len(got), len(want), "row count")
        worst = 0.0
        for k, (g, w) in enumerate(zip(got, want)):
            for c in range(3):
                gv, wv = float(g[1 + c]), w[c]
                if math.isnan(wv) or math.isnan(gv):
                    self.assertTrue(math.isnan(wv) and math.isnan(gv), f"row {k} comp {c}: {gv} vs {wv}")
                    continue
                err = abs(gv - wv)
                self.assertLessEqual(err, tol, f"row {k} comp {c}: {gv} vs {wv}")
                worst = max(worst, err)
            self.assertEqual(int(g[4]), w[3], f"row {k} flags")
            self.assertEqual(float(g[5]), w[4], f"row {k} cal_time")
        return worst


class DacNearThresholds(Compare):
    """Counts that hover about each component's DAC threshold with steps of the
    order of its jump: every start and end condition of the correction, FGL,
    FGH and FGE, is met at and around its limits (T +- S d), many times, and
    each row is compared with the independent transcription. A wrong sign or
    bound in any limit changes some rows by a jump (about 5 nT)."""

    def test_each_data_type_near_the_thresholds_equals_the_mission_algorithm(self):
        tmp = tempfile.TemporaryDirectory(prefix="fgmcal-dac-")
        cal = os.path.join(tmp.name, "tha_fgmcal.txt")
        with open(cal, "w") as f:
            f.write("2020-01-01T00:00:00Z 0 0 0 1 0 0 0 1 0 0 0 1 3.0\n")
        recs = ref.parse_cal(open(cal).read(), 0)
        rng = random.Random(29)
        rows = []
        for dt, rate, n in (("fgl", 16, 3000), ("fgh", 128, 3000), ("fge", 8, 3000)):
            t0 = 1.6e9 + len(rows)
            for i in range(n):
                b = []
                for c in range(3):
                    T, J = ref.THRESHOLD[c][0], ref.JUMP[c][0]
                    # About the threshold, a step of up to 1.5 jumps, now and then a jump's worth up.
                    b.append(int(T + rng.uniform(-1.5, 1.5) * J + (J if rng.random() < 0.3 else 0)))
                rows.append(dict(time=t0 + i / rate, type=dt, rate=rate, range=8, mode=0, filter=0, spin=0.0, b=b))
        raw = os.path.join(tmp.name, "raw.csv")
        write_rows(raw, rows)
        out = os.path.join(tmp.name, "out.csv")
        p = run("apply", "--cal", cal, "--in", raw, "--out", out, "--profile", "spedas")
        self.assertEqual(p.returncode, 0, p.stderr)
        want = ref.spedas_apply(recs, rows, 0)
        self.assert_rows_equal(out, want)
        corr = ref.dac_rows(rows, 0)
        for dt in ("fgl", "fgh", "fge"):  # the input exercises the correction in each type
            on = sum(1 for r, s in zip(rows, corr) if r["type"] == dt and any(s))
            self.assertGreater(on, 300, dt)
        tmp.cleanup()


class DacHeldRows(unittest.TestCase):
    """The DAC correction is one pass (DacStream): a row waits for its series'
    next sample, and where a series pauses while another goes on (an FGH burst
    ending in the corrected state, then FGL for longer than the rows it holds,
    2^18), it reads ahead for that next sample. The mixed input must give each
    row exactly what the type's rows alone give (no waiting there), and the
    burst's last row its correction when FGH resumes, 0 when it does not (the
    mission's last sample of a series)."""

    HELD = 1 << 18

    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="fgmcal-dac-held-")
        self.d = self.tmp.name
        self.cal = os.path.join(self.d, "tha_fgmcal.txt")
        with open(self.cal, "w") as f:
            f.write("2020-01-01T00:00:00Z 0 0 0 1 0 0 0 1 0 0 0 1 3.0\n")

    def tearDown(self):
        self.tmp.cleanup()

    def burst(self, t0, n=600):
        # b1 ramps through the threshold; the DAC adds its jump above it, so the
        # correction starts at the crossing and still holds at the burst's end.
        T, J = ref.THRESHOLD[0][0], ref.JUMP[0][0]
        rows = []
        for i in range(n):
            true = T - 3000 + 10 * i
            rows.append(dict(time=t0 + i / 128.0, type="fgh", rate=128, range=8, mode=0, filter=0, spin=0.0,
                             b=[true + (J if true >= T else 0), 5000, -7000]))
        return rows

    def fgl(self, t0, n):
        return [dict(time=t0 + i / 4.0, type="fgl", rate=4, range=8, mode=0, filter=0, spin=0.0,
                     b=[1000 + i % 50, -2000, 300]) for i in range(n)]

    def apply(self, name, rows):
        raw, out = os.path.join(self.d, name + ".csv"), os.path.join(self.d, name + "_out.csv")
        write_rows(raw, rows)
        p = run("apply", "--cal", self.cal, "--in", raw, "--out", out, "--profile", "spedas", "--spin-tone", "off")
        self.assertEqual(p.returncode, 0, p.stderr)
        return read_out(out)[1]

    def check(self, resume):
        t0 = 1.6e9
        first = self.burst(t0)
        fgl = self.fgl(t0 + 10, self.HELD + 50000)  # beyond the held rows by more than a read
        rows = first + fgl + (self.burst(t0 + 10 + len(fgl) / 4.0) if resume else [])
        mixed = self.apply("mixed", rows)
        fgh_rows = [r for r in rows if r["type"] == "fgh"]
        alone = {"fgh": self.apply("fgh", fgh_rows), "fgl": self.apply("fgl", fgl)}
        self.assertEqual(len(mixed), len(rows))
        at = {"fgh": 0, "fgl": 0}
        for k, r in enumerate(rows):
            want = alone[r["type"]][at[r["type"]]]
            at[r["type"]] += 1
            self.assertEqual(mixed[k], want, f"row {k} ({r['type']})")
        # The FGH rows alone against the mission's algorithm: the burst's last row.
        corr = ref.dac_rows(fgh_rows, 0)
        last = len(first) - 1
        self.assertEqual(corr[last][0] != 0, resume)
        self.assertEqual(bool(int(mixed[last][4]) & ref.FLAG_DAC), resume)
        self.assertGreater(sum(1 for c in corr if c[0] != 0), 200)

    def test_a_paused_series_resuming_later_gives_its_last_row_the_correction(self):
        self.check(resume=True)

    def test_a_series_that_never_resumes_gives_its_last_row_zero(self):
        self.check(resume=False)


class SpedasProfile(Compare):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="fgmcal-mission-")
        cls.d = cls.tmp.name
        cls.cal = os.path.join(cls.d, "the_fgmcal.txt")
        with open(cls.cal, "w") as f:
            f.write(CAL_E)
        cls.recs = ref.parse_cal(CAL_E, E)
        # 2024-05-24T23:53:00Z: two minutes before the first record, running past 2024-05-25.
        cls.t0 = ref.iso_to_unix("2024-05-24T23:53:00Z")
        cls.rows = perigee_rows(cls.t0, E, [
            ("fgl", 4, 60, 0.0, 0.0),
            ("fgh", 128, 12, 60.0, 0.0),
            ("fgl", 16, 45, 72.0, 0.05),
            ("fge", 8, 60, 117.0, 0.3),      # FGE mode field set: calibrated anyway
            ("fgl", 4, 60, 177.0, 0.0),      # continues the first fgl series (its f stays 4)
            ("fgh", 128, 10, 237.0, 0.0),
            ("fgl", 256, 3, 247.0, 0.0),     # filter 2 at 256 Hz: dfilt != 1
            ("fge", 8, 240, 250.0, 0.0),     # crosses 2024-05-25 00:00
            ("fgh", 128, 5, 490.0, 0.0),
        ])
        cls.raw = os.path.join(cls.d, "raw.csv")
        write_rows(cls.raw, cls.rows)
        cls.want = ref.spedas_apply(cls.recs, cls.rows, E)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_equals_the_mission_algorithm_row_by_row(self):
        out = os.path.join(self.d, "spedas.csv")
        p = run("apply", "--cal", self.cal, "--in", self.raw, "--out", out, "--profile", "spedas")
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn("profile spedas", p.stderr)
        self.assert_rows_equal(out, self.want)
        # The input exercises what it claims to.
        flags = [w[3] for w in self.want]
        self.assertGreater(sum(1 for f in flags if f & ref.FLAG_DAC), 200)
        self.assertGreater(sum(1 for f in flags if f & ref.FLAG_BZ_UNAVAILABLE), 500)
        self.assertGreater(sum(1 for f in flags if f & ref.FLAG_BEFORE), 100)
        self.assertTrue(any(r["type"] == "fge" and r["mode"] for r in self.rows))

    def test_stdin_input_equals_the_file(self):
        with open(self.raw) as f:
            text = f.read()
        out = os.path.join(self.d, "stdin.csv")
        p = run("apply", "--cal", self.cal, "--in", "-", "--out", out, "--profile", "spedas", stdin=text)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assert_rows_equal(out, self.want)

    def test_single_options_override_the_profile(self):
        out = os.path.join(self.d, "nodac.csv")
        p = run("apply", "--cal", self.cal, "--in", self.raw, "--out", out, "--profile", "spedas",
                "--dac-correction", "off")
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assert_rows_equal(out, ref.spedas_apply(self.recs, self.rows, E, dac=False))

    def test_help_says_what_each_profile_sets(self):
        p = run("apply", "--help")
        text = " ".join(p.stdout.split())
        for s in ["--profile", "spedas: the mission's default processing", "DAC correction on",
                  "--dac-correction", "kr fixed"]:
            self.assertIn(s, text)


class PerigeePass(Compare):
    """A field of ~3500 nT spinning through the +390 nT DAC threshold twice a spin."""

    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="fgmcal-perigee-")
        self.d = self.tmp.name
        # Probe C, identity-like matrix (SSL = -FS axes), no offset: truth is checkable by eye.
        self.cal = os.path.join(self.d, "thc_fgmcal.txt")
        with open(self.cal, "w") as f:
            f.write("2020-01-01T00:00:00Z 0 0 0 1 0 0 0 1 0 0 0 1 3.0\n")
        with open(self.cal) as f:
            self.recs = ref.parse_cal(f.read(), 2)

    def tearDown(self):
        self.tmp.cleanup()

    def errors(self, dt, rate, seconds=30):
        rows = perigee_rows(1.7e9, 2, [(dt, rate, seconds, 0.0, 0.0)])
        for r in rows:
            r["filter"] = 0  # compare counts to the smooth field without the filter factor
        raw = os.path.join(self.d, f"{dt}{rate}.csv")
        write_rows(raw, rows)
        res = {}
        for dac in ("on", "off"):
            out = os.path.join(self.d, f"{dt}{rate}_{dac}.csv")
            p = run("apply", "--cal", self.cal, "--in", raw, "--out", out, "--profile", "spedas",
                    "--dac-correction", dac)
            self.assertEqual(p.returncode, 0, p.stderr)
            _, got = read_out(out)
            self.assertEqual(len(got), len(rows))
            res[dac] = max(abs(float(g[1 + c]) - r["truth"][c] * ref.KR) for g, r in zip(got, rows) for c in range(3))
            if dac == "on":
                self.assert_rows_equal(out, ref.spedas_apply(self.recs, rows, 2))
        return res

    def test_fgh_recovers_the_smooth_field(self):
        e = self.errors("fgh", 128, 12)
        self.assertGreater(e["off"], 4.0)   # the ~5 nT steps are there without the correction
        self.assertLess(e["on"], 0.01)      # and gone with it: quantisation only (0.0015 nT)
        print(f"\nFGH max |B - smooth|: {e['off']:.3f} nT uncorrected, {e['on']:.4f} nT corrected", file=sys.stderr)

    def test_fge_recovers_the_smooth_field(self):
        e = self.errors("fge", 8, 60)
        self.assertGreater(e["off"], 4.0)
        self.assertLess(e["on"], 0.01)
        print(f"\nFGE max |B - smooth|: {e['off']:.3f} nT uncorrected, {e['on']:.4f} nT corrected", file=sys.stderr)

    def test_fgl_reproduces_the_mission_interpolation(self):
        for rate in (4, 16):
            e = self.errors("fgl", rate, 60)
            self.assertGreater(e["off"], 4.0)
            # The mission interpolates the crossing sample; a few nT may stay there (reproduced, not improved).
            self.assertLess(e["on"], e["off"])
            print(f"\nFGL {rate} Hz max |B - smooth|: {e['off']:.3f} nT uncorrected, {e['on']:.3f} nT corrected "
                  "(the mission's own residual at crossing samples)", file=sys.stderr)


class Conventions(unittest.TestCase):
    """Section 1 of MISSION_PROCESSING.md, one by one, spedas vs seed."""

    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="fgmcal-conv-")
        self.d = self.tmp.name

    def tearDown(self):
        self.tmp.cleanup()

    def apply(self, cal_name, cal_text, rows_csv, *opts):
        cal = os.path.join(self.d, cal_name)
        with open(cal, "w") as f:
            f.write(cal_text)
        raw = os.path.join(self.d, "in.csv")
        with open(raw, "w") as f:
            f.write("time,b1,b2,b3,datatype,rate_hz,mode,filter\n" + rows_csv)
        out = os.path.join(self.d, "out.csv")
        p = run("apply", "--cal", cal, "--in", raw, "--out", out, *opts)
        return p, (read_out(out)[1] if p.returncode == 0 else None)

    REC = "2020-01-01T00:00:00Z 0 0 0 1 0 0 0 1 0 0 0 1 3.0"

    def test_fge_is_calibrated_whatever_its_mode(self):
        row = "1.6e9,1000,2000,3000,fge,8,2,0\n"
        _, spedas = self.apply("tha_fgmcal.txt", self.REC + "\n", row, "--profile", "spedas")
        self.assertAlmostEqual(float(spedas[0][1]), 1000 * ref.KR, places=12)
        self.assertEqual(int(spedas[0][4]), 0)
        _, seed = self.apply("tha_fgmcal.txt", self.REC + "\n", row, "--profile", "seed")
        self.assertTrue(math.isnan(float(seed[0][1])))
        self.assertEqual(int(seed[0][4]), 1)

    def test_dfilt_at_every_rate_when_filter_is_2(self):
        row = "1.6e9,100000,100000,100000,fgl,256,0,2\n"
        k = 128 / 256 * math.sin(math.pi / 128 / 3.0) / math.sin(math.pi / 256 / 3.0)
        self.assertNotAlmostEqual(k, 1.0, places=6)
        _, spedas = self.apply("tha_fgmcal.txt", self.REC + "\n", row, "--profile", "spedas")
        self.assertAlmostEqual(float(spedas[0][1]), 100000 * ref.KR * k, places=10)
        self.assertEqual(int(spedas[0][4]), ref.FLAG_FILTER)
        _, seed = self.apply("tha_fgmcal.txt", self.REC + "\n", row, "--profile", "seed", "--kr", "fixed")
        self.assertAlmostEqual(float(seed[0][1]), 100000 * ref.KR, places=10)  # the document's f_s < 128 limit
        self.assertEqual(int(seed[0][4]), 0)

    def test_rates_are_those_of_the_instrument(self):
        for row, what in (("1.6e9,1,2,3,fgh,64,0,0\n", "fgh is always 128 Hz"),
                          ("1.6e9,1,2,3,fge,4,0,0\n", "fge is always 8 Hz"),
                          ("1.6e9,1,2,3,fgl,10,0,0\n", "fgl is 4..512 Hz in powers of two"),
                          ("1.6e9,1,2,3,fgl,1e-300,0,0\n", "fgl is 4..512 Hz in powers of two")):
            for prof in ("spedas", "seed"):
                p, _ = self.apply("tha_fgmcal.txt", self.REC + "\n", row, "--profile", prof)
                self.assertNotEqual(p.returncode, 0)
                self.assertIn("in.csv:2: column 'rate_hz': " + what, p.stderr)

    def test_bz_tokens_for_probe_e_only(self):
        rec16 = self.REC + " 5.0 0.0\n"
        row = "1.6e9,0,0,0,fgl,4,0,0\n"
        _, a = self.apply("tha_fgmcal.txt", rec16, row, "--profile", "spedas")
        self.assertEqual(float(a[0][3]), 0.0)  # a 14-token record for probe A
        self.assertEqual(int(a[0][4]), 0)
        _, e = self.apply("the_fgmcal.txt", rec16, row, "--profile", "spedas")
        self.assertEqual(float(e[0][3]), 5.0)  # Bz = 0 - (Oz - 5)
        self.assertEqual(int(e[0][4]), ref.FLAG_BZ_DRIFT)
        p, _ = self.apply("cal.txt", rec16, row, "--profile", "spedas")
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("cal.txt:1: 16-token record (probe-E Bz drift) in a cal file of unknown probe", p.stderr)
        p, e2 = self.apply("cal.txt", rec16, row, "--profile", "spedas", "--probe", "the")
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertEqual(float(e2[0][3]), 5.0)
        _, seed = self.apply("tha_fgmcal.txt", rec16, row, "--profile", "seed")
        self.assertEqual(float(seed[0][3]), 5.0)  # the document's reading: any probe

    def test_probe_e_drift_is_extrapolated_backwards_in_both_profiles(self):
        rec = "2020-01-01T02:00:00Z 0 0 0 1 0 0 0 1 0 0 0 1 3.0 1.0 0.5\n"
        t = ref.iso_to_unix("2020-01-01T00:00:00Z")  # two hours before the first record
        for prof in ("seed", "spedas"):
            _, out = self.apply("the_fgmcal.txt", rec, f"{t!r},0,0,0,fgl,4,0,0\n", "--profile", prof)
            self.assertAlmostEqual(float(out[0][3]), 1.0 + 0.5 * -2.0, places=12)
            self.assertEqual(int(out[0][4]), ref.FLAG_BEFORE | ref.FLAG_BZ_DRIFT)

    def test_probe_e_bz_before_and_after_2024_05_25(self):
        rec = "2024-05-01T00:00:00Z 0 0 0 1 0 0 0 1 0 0 0 1 3.0\n"
        t = ref.BZ_UNUSABLE_FROM
        rows = f"{t - 0.25!r},100,200,300,fgl,4,0,0\n{t!r},100,200,300,fgl,4,0,0\n"
        _, e = self.apply("the_fgmcal.txt", rec, rows, "--profile", "spedas")
        self.assertAlmostEqual(float(e[0][3]), 300 * ref.KR, places=12)
        self.assertTrue(math.isnan(float(e[1][3])))
        self.assertAlmostEqual(float(e[1][1]), 100 * ref.KR, places=12)  # Bx, By calibrated as usual
        self.assertEqual(int(e[1][4]), ref.FLAG_BZ_UNAVAILABLE)
        _, a = self.apply("tha_fgmcal.txt", rec, rows, "--profile", "spedas")
        self.assertFalse(math.isnan(float(a[1][3])))  # other probes untouched
        _, seed = self.apply("the_fgmcal.txt", rec, rows, "--profile", "seed")
        self.assertFalse(math.isnan(float(seed[1][3])))

    def test_time_going_backwards_is_warned_and_counted(self):
        rows = "1.6e9,1,2,3,fgl,4,0,0\n1.6e9,1,2,3,fgl,4,0,0\n1599999999.5,1,2,3,fgl,4,0,0\n"
        p, out = self.apply("tha_fgmcal.txt", self.REC + "\n", rows, "--profile", "seed")
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertEqual(len(out), 3)  # calibrated all the same
        self.assertIn("warning: 1 rows are earlier than the previous row of their data type", p.stderr)

    def test_dac_needs_a_probe(self):
        p, _ = self.apply("cal.txt", self.REC + "\n", "1.6e9,0,0,0,fgl,4,0,0\n", "--profile", "spedas")
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("the DAC correction needs the probe", p.stderr)

    def test_a_bad_dac_table_is_refused_with_file_and_line(self):
        bad = os.path.join(self.d, "dac.txt")
        with open(bad, "w") as f:
            f.write("# tables\ntha b1 132000 1600\n")
        p, _ = self.apply("tha_fgmcal.txt", self.REC + "\n", "1.6e9,0,0,0,fgl,4,0,0\n", "--profile", "spedas",
                          "--dac-table", bad)
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("dac.txt:2: expected 5 tokens", p.stderr)


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0], "-v"])
