#!/usr/bin/python3
"""`fgmcal apply --coordinates ... --attitude ... --spin-fits` against an
independent transcription of the mission's spin fit and coordinate
transforms (tests/support/products_ref.py, written from
MISSION_PROCESSING.md sections 4 and 5), on the tool's own SSL output: every
DSL/GSE/GSM value and every spin to 1e-6 nT, the time tags to 1e-6 s; and a
field known in GSE, carried by the test through attitude and spin phase into
counts, must come out (to the counts' quantisation).

usage: test_products.py FGMCAL_BINARY SOURCE_DIR
"""
import math
import os
import random
import subprocess
import sys
import tempfile
import unittest

import numpy as np

FGMCAL = sys.argv[1] if len(sys.argv) > 1 else "build/release/src/fgmcal"
SRC = sys.argv[2] if len(sys.argv) > 2 else "."
sys.path.insert(0, os.path.join(SRC, "tests", "support"))
import products_ref as ref  # noqa: E402

KR = 25000.0 / 2 ** 23
# An identity cal record: SSL = kr counts (kr fixed, no filter correction).
CAL = "2000-01-01T00:00:00Z 0 0 0 1 0 0 0 1 0 0 0 1 3.0\n"
ARGS = ("--profile", "seed", "--kr", "fixed", "--filter-model", "none")


def run(*args):
    return subprocess.run([FGMCAL, *args], capture_output=True, text=True, timeout=300)


def read_csv(path):
    with open(path) as f:
        header = f.readline().strip().split(",")
        rows = [[float(v) for v in line.strip().split(",")] for line in f if line.strip()]
    return header, np.array(rows) if rows else np.zeros((0, len(header)))


def attitude_rows(t0, seconds, ra0, dec0):
    """1-min attitude, a slow precession that crosses RA 360 -> 0."""
    rows = []
    for k in range(int(seconds / 60) + 3):
        t = t0 - 60 + 60 * k
        rows.append((t, (ra0 + 0.02 * k) % 360.0, dec0 - 0.01 * k))
    return rows


class Products(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="fgmcal-products-")
        cls.d = cls.tmp.name
        cls.cal = os.path.join(cls.d, "tha_fgmcal.txt")
        with open(cls.cal, "w") as f:
            f.write(CAL)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def write_raw(self, name, rows):
        path = os.path.join(self.d, name + ".csv")
        with open(path, "w") as f:
            f.write("time,b1,b2,b3,datatype,rate_hz,spin_period,sun_pulse_time\n")
            for r in rows:
                sp = "" if r["sun"] is None else repr(r["sun"])
                b = ["nan" if v is None else str(v) for v in r["b"]]
                f.write(f"{r['t']!r},{b[0]},{b[1]},{b[2]},{r['type']},{r['rate']!r},{r['spin']!r},{sp}\n")
        return path

    def write_attitude(self, name, rows):
        path = os.path.join(self.d, name + "_att.csv")
        with open(path, "w") as f:
            f.write("time,spinras,spindec\n")
            for t, ra, dec in rows:
                f.write(f"{t!r},{ra!r},{dec!r}\n")
        return path

    def apply(self, name, raw, att, coords="dsl,gse,gsm"):
        out = os.path.join(self.d, name + "_out.csv")
        fgs = os.path.join(self.d, name + "_fgs.csv")
        args = ["apply", "--cal", self.cal, "--in", raw, "--out", out, *ARGS, "--coordinates", coords,
                "--spin-fits", fgs]
        if att:
            args += ["--attitude", att]
        p = run(*args)
        self.assertEqual(p.returncode, 0, p.stderr)
        return read_csv(out), read_csv(fgs), p.stderr

    def series(self, t0, seconds, rate, spin, sun, field, dtype="fgl", seed=1):
        """Rows of a field given in SSL by field(t) -> (x, y, z), as counts."""
        rng = random.Random(seed)
        rows = []
        for i in range(int(seconds * rate)):
            t = t0 + i / rate
            b = field(t, rng)
            rows.append(dict(t=t, b=[None if v is None else round(v / KR) for v in b], type=dtype, rate=float(rate),
                             spin=spin, sun=sun))
        return rows

    def check_against_reference(self, rows, out, fgs, att_rows):
        (h, w), (fh, f) = out, fgs
        self.assertEqual(h, ["time", "bx", "by", "bz", "flags", "cal_time", "bx_dsl", "by_dsl", "bz_dsl", "bx_gse",
                             "by_gse", "bz_gse", "bx_gsm", "by_gsm", "bz_gsm"])
        self.assertEqual(len(w), len(rows))
        worst = 0.0
        for r, o in zip(rows, w):
            if r["sun"] is None:
                self.assertTrue(np.all(np.isnan(o[6:15])), o)
                continue
            dsl = ref.ssl_to_dsl(o[0], o[1:4], r["sun"], r["spin"])
            gse, gsm = ref.gse_gsm(o[0], dsl, att_rows)
            want = np.concatenate([dsl, gse, gsm])
            nan = np.isnan(want)
            np.testing.assert_array_equal(np.isnan(o[6:15]), nan)
            if not nan.all():
                worst = max(worst, float(np.max(np.abs(o[6:15][~nan] - want[~nan]))))
        self.assertLess(worst, 1e-6)
        # Spin fits on the tool's SSL, one phase reference for the series.
        self.assertEqual(fh, ["time", "bx", "by", "bz", "a", "sigma", "npoints", "bx_gse", "by_gse", "bz_gse",
                              "bx_gsm", "by_gsm", "bz_gsm"])
        sun = rows[0]["sun"]
        have = [i for i, r in enumerate(rows) if r["sun"] is not None]
        want = ref.spin_fits(w[have, 0], w[have, 1], w[have, 3], sun, rows[0]["spin"])
        self.assertEqual(len(f), len(want))
        for got, exp in zip(f, want):
            self.assertAlmostEqual(got[0], exp[0], delta=1e-6)
            self.assertEqual(int(got[6]), exp[6], (got, exp))
            for k in range(1, 6):
                if math.isnan(exp[k]):
                    self.assertTrue(math.isnan(got[k]), (k, got, exp))
                else:
                    self.assertAlmostEqual(got[k], exp[k], delta=1e-6, msg=(k, got, exp))
            if not math.isnan(exp[1]):
                gse, gsm = ref.gse_gsm(exp[0], np.array(exp[1:4]), att_rows)
                np.testing.assert_allclose(got[7:10], gse, atol=1e-6)
                np.testing.assert_allclose(got[10:13], gsm, atol=1e-6)
        return f

    def test_a_field_known_in_gse_comes_out_in_waveform_and_spin_fits(self):
        # 2019-03-20, FGL 16 Hz, 2 min: the test puts B_gse = (12, -7, 30) through
        # its own inverse attitude and phase into counts.
        t0, spin, sun = 1553040000.0, 3.03, 1553040000.0 - 1.1
        att = attitude_rows(t0, 120, 359.5, 62.0)
        b_gse = np.array([12.0, -7.0, 30.0])

        def field(t, rng):
            dsl = ref.gse_to_dsl(t, b_gse, att)
            phi = 2 * math.pi / spin * (t - sun)
            c, s = math.cos(phi), math.sin(phi)
            return (c * dsl[0] + s * dsl[1], -s * dsl[0] + c * dsl[1], dsl[2])

        rows = self.series(t0, 120, 16, spin, sun, field)
        out, fgs, _ = self.apply("known", self.write_raw("known", rows), self.write_attitude("known", att))
        w = out[1]
        # Quantisation: kr/2 per SSL component, sqrt(3) kr/2 = 2.6e-3 nT rotated.
        self.assertLess(np.max(np.abs(w[:, 9:12] - b_gse)), 2.6e-3)
        f = self.check_against_reference(rows, out, fgs, att)
        fitted = f[~np.isnan(f[:, 7])]
        self.assertGreater(len(fitted), 30)
        self.assertLess(np.max(np.abs(fitted[:, 7:10] - b_gse)), 2.6e-3)

    def test_varying_field_spikes_nan_segment_and_gap_fgh_2008(self):
        t0, spin, sun = 1204329600.0 + 3600 * 7.3, 2.98, 1204329600.0 + 3600 * 7.3 - 0.4  # 2008-03-01
        att = attitude_rows(t0, 90, 123.0, -15.0)
        spikes = {int(128 * 10.0) + 3, int(128 * 22.5)}

        def field(t, rng):
            ph = 2 * math.pi * (t - sun) / spin
            x = 40 * math.cos(ph) + 3 * math.sin(2 * math.pi * (t - t0) / 40) + rng.gauss(0, 0.05)
            y = 40 * math.sin(ph) + 1.0
            z = -20 + 0.1 * (t - t0)
            return (x, y, z)

        rows = self.series(t0, 60, 128, spin, sun, field, dtype="fgh", seed=3)
        for i in spikes:
            rows[i]["b"][0] += round(500 / KR)
        for r in rows[128 * 30:128 * 31]:  # a NaN segment
            r["b"] = [None, None, None]
        rows = rows[:128 * 40] + rows[128 * 47:]  # a gap of two spins and more
        out, fgs, _ = self.apply("vary", self.write_raw("vary", rows), self.write_attitude("vary", att))
        f = self.check_against_reference(rows, out, fgs, att)
        self.assertTrue(np.any(f[:, 6] == 0))  # the NaN spin and the gap's empty spins
        spiky = [s for s in f if s[6] > 5 and any(abs(s[0] - rows[i]["t"]) < spin / 2 for i in spikes)]
        self.assertTrue(spiky)
        for s in spiky:  # clipped: the fit does not see the 500 nT spike
            self.assertLess(abs(s[1]) + abs(s[2]), 100)

    def test_gsm_is_exact_across_ut_midnight(self):
        """issue 37: the dipole is one value per UT day (cdipdir), stepping at 00:00; no geometry cell spans it."""
        for name, midnight in (("leap", 1204329600.0), ("newyear", 1577836800.0)):  # 2008-03-01, 2020-01-01
            t0, spin, sun = midnight - 20.0, 3.0, midnight - 21.3
            att = attitude_rows(t0, 60, 300.0, 40.0)

            def field(t, rng):
                ph = 2 * math.pi * (t - sun) / spin
                return (4000 * math.cos(ph), 4000 * math.sin(ph), -3000.0)

            rows = self.series(t0, 40, 16, spin, sun, field)
            (h, w), _, _ = self.apply("midnight_" + name, self.write_raw("midnight_" + name, rows),
                                      self.write_attitude("midnight_" + name, att))
            self.assertIn(midnight - 1 / 16, list(w[:, 0]))
            self.assertIn(midnight, list(w[:, 0]))
            worst = 0.0
            for r, o in zip(rows, w):
                dsl = ref.ssl_to_dsl(o[0], o[1:4], r["sun"], r["spin"])
                _, gsm = ref.gse_gsm(o[0], dsl, att)
                worst = max(worst, float(np.max(np.abs(o[12:15] - gsm))))
            print(f"\n{name}: worst |GSM - ref| across midnight {worst:.3g} nT", file=sys.stderr)
            self.assertLess(worst, 1e-6, name)

    def test_fgl_4_hz_2026_rows_without_phase_and_few_points(self):
        t0, spin, sun = 1767225600.0 + 86400 * 40, 3.0, 1767225600.0 + 86400 * 40 - 0.2  # 2026-02-10
        att = attitude_rows(t0, 60, 10.0, 89.0)
        rows = self.series(t0, 45, 4, spin, sun,
                           lambda t, rng: (20 * math.cos(2 * math.pi * (t - sun) / spin),
                                           20 * math.sin(2 * math.pi * (t - sun) / spin), 5.0))
        rows = rows[:63] + rows[72:]  # spin 5 (samples 60..71) keeps 3
        for r in rows[-20:]:
            r["sun"] = None  # no phase reference: NaN coordinates, no spin
        out, fgs, err = self.apply("fgl4", self.write_raw("fgl4", rows), self.write_attitude("fgl4", att))
        self.assertIn("20 rows without a phase reference", err)
        f = self.check_against_reference(rows, out, fgs, att)
        self.assertTrue(np.any((f[:, 6] == 0) & ~np.isnan(f[:, 0])))

    def test_a_sample_on_a_pulse_ends_the_earlier_spin(self):
        t0, spin = 1600000000.0, 2.5  # 16 Hz: every 40th sample is on a pulse
        rows = self.series(t0, 20, 16, spin, t0, lambda t, rng: (7.0 + rng.gauss(0, 1), 0.0, 1.0))
        out, fgs, _ = self.apply("onpulse", self.write_raw("onpulse", rows), None, coords="dsl")
        _, f = fgs
        # Pulses t0, t0 + 2.5, ...: the first sample is on a pulse, so every spin is whole.
        self.assertEqual(len(f), 7)
        np.testing.assert_allclose(f[:, 0], t0 + spin * (np.arange(7) + 0.5), atol=1e-6)
        want = ref.spin_fits(out[1][:, 0], out[1][:, 1], out[1][:, 3], t0, spin)
        np.testing.assert_array_equal(f[:, 6], [w[6] for w in want])

    def test_errors_name_the_place(self):
        raw = self.write_raw("err", self.series(1.6e9, 5, 4, 3.0, 1.6e9, lambda t, r: (1, 2, 3)))
        bad = os.path.join(self.d, "bad_att.csv")
        with open(bad, "w") as f:
            f.write("time,spinras,spindec\n1600000000,10,20\n1599999999,10,20\n")
        p = run("apply", "--cal", self.cal, "--in", raw, "--out", os.path.join(self.d, "e.csv"), "--coordinates",
                "gse", "--attitude", bad)
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("bad_att.csv:3: time does not increase", p.stderr)
        p = run("apply", "--cal", self.cal, "--in", raw, "--out", os.path.join(self.d, "e.csv"), "--coordinates", "gsm")
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("needs --attitude", p.stderr)
        p = run("apply", "--cal", self.cal, "--in", raw, "--out", os.path.join(self.d, "e.csv"), "--coordinates",
                "dsl,geo")
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("'geo' is not one of ssl,dsl,gse,gsm", p.stderr)


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0]] + sys.argv[3:], verbosity=2)
