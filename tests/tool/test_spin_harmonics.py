#!/usr/bin/python3
"""`fgmcal apply --spin-harmonics` against an independent transcription of
the mission's spin-harmonic removal (MISSION_PROCESSING.md section 6):
offsets S(phi) from the mission's monthly tables, chosen per UTC month with
the default table as fallback, interpolated linearly in phase without
wrap-around (extrapolated past the table's ends), subtracted from the
sensor-axis values kr (raw + dac) before the cal matrix, then dfilt; the
spin tone fitted on the corrected data. Every row is compared to 1e-6 nT.

usage: test_spin_harmonics.py FGMCAL_BINARY SOURCE_DIR
"""
import math
import os
import subprocess
import sys
import tempfile
import unittest

import numpy as np

FGMCAL = sys.argv[1] if len(sys.argv) > 1 else "build/release/src/fgmcal"
SRC = sys.argv[2] if len(sys.argv) > 2 else "."
sys.path.insert(0, os.path.join(SRC, "tests", "support"))
import mission_ref as ref  # noqa: E402
import spintone_ref as st  # noqa: E402
from fgm_csv import iso_to_unix  # noqa: E402

KR = ref.KR
CAL = "2019-01-01T00:00:00Z 0.5 -0.25 1.0 0.0821 0.0041 -0.9961 0.0012 -0.9999 -0.0021 -0.9962 -0.0031 0.0849 3.0\n"
FLAG_HARMONICS, FLAG_NO_PHASE = 1 << 10, 1 << 11


def run(*args):
    return subprocess.run([FGMCAL, *args], capture_output=True, text=True, timeout=300)


def table_rows(scale, step=5.0, last=355.0):
    """DEGREE 0..last and offsets of a few harmonics of the spin (nT, sensor axes)."""
    out = []
    d = 0.0
    while d <= last + 1e-9:
        r = math.radians(d)
        out.append((d, scale * (0.8 * math.cos(r) + 0.3 * math.sin(2 * r)), scale * (0.5 * math.sin(r) - 0.2),
                    scale * 0.1 * math.cos(3 * r)))
        d += step
    return out


def write_table(path, rows):
    # The mission's format: no header, runs of blanks, leading blanks, extra tokens, blank lines.
    with open(path, "w") as f:
        for i, (d, x, y, z) in enumerate(rows):
            f.write(f"  {d!r}\t{x!r}   {y!r} {z!r}" + ("  extra tokens" if i == 3 else "") + "\n")
            if i == 10:
                f.write("\n")


def interp(rows, phi):
    deg = [r[0] for r in rows]
    s = int(np.searchsorted(deg, phi, side="right")) - 1
    s = min(max(s, 0), len(rows) - 2)
    a, b = rows[s], rows[s + 1]
    return np.array([(phi - a[0]) * (b[c] - a[c]) / (b[0] - a[0]) + a[c] for c in (1, 2, 3)])


def expected(recs, rows, tables_for):
    """(bx, by, bz, flags) per row, spedas profile without the spin tone, written from the spec."""
    corr = ref.dac_rows(rows, 0)
    out = []
    for row, dac in zip(rows, corr):
        rec = recs[0]
        c = np.array([row["b"][k] + dac[k] for k in range(3)], dtype=float)
        flags = ref.FLAG_DAC if any(dac) else 0
        y = KR * c
        if row["sun"] is not None:
            phi = 360.0 * (((row["time"] - row["sun"]) / row["spin"]) % 1.0)
            y = y - interp(tables_for(row["time"]), phi)
            flags |= FLAG_HARMONICS
        else:
            flags |= FLAG_NO_PHASE
        b = rec["M"] @ y - rec["O"]
        if row["filter"] == 2:
            fs, T = row["rate"], row["spin"]
            k = 128.0 / fs * math.sin(math.pi / 128.0 / T) / math.sin(math.pi / fs / T)
            b = np.array([b[0] * k, b[1] * k, b[2]])
            flags |= ref.FLAG_FILTER
        out.append((b[0], b[1], b[2], flags))
    return out


def rows_for(t0, seconds, dt, rate, sun, spin=3.0, no_phase=()):
    out = []
    for i in range(int(seconds * rate)):
        t = t0 + i / rate
        ph = 2 * math.pi * (t - sun) / spin
        # A perigee-like field crossing the DAC thresholds now and then, spinning.
        b = [(3300 * math.cos(ph) + 600) / KR, (3300 * math.sin(ph) - 100) / KR, 800 / KR]
        out.append(dict(time=t, type=dt, rate=rate, range=8, mode=0, filter=2 if dt == "fgl" else 0, spin=spin,
                        b=[int(round(v)) for v in b], sun=None if i in no_phase else sun))
    return out


def write_raw(path, rows):
    with open(path, "w") as f:
        f.write("time,b1,b2,b3,datatype,rate_hz,range,mode,filter,spin_period,sun_pulse_time\n")
        for r in rows:
            sun = "" if r["sun"] is None else repr(r["sun"])
            f.write(f"{r['time']!r},{r['b'][0]},{r['b'][1]},{r['b'][2]},{r['type']},{r['rate']!r},8,0,"
                    f"{r['filter']},{r['spin']!r},{sun}\n")


class SpinHarmonics(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="fgmcal-harmonics-")
        cls.d = cls.tmp.name
        cls.cal = os.path.join(cls.d, "tha_fgmcal.txt")
        with open(cls.cal, "w") as f:
            f.write(CAL)
        cls.recs = ref.parse_cal(CAL, 0)
        # February 2019 has its table, March falls back to the default, April has its own in the mission's layout.
        cls.dir = os.path.join(cls.d, "spin_cal")
        os.makedirs(os.path.join(cls.dir, "tha", "l1", "fgm", "0000", "spin_cal"))
        cls.feb, cls.default, cls.apr = table_rows(1.0), table_rows(-0.6, step=10.0, last=350.0), table_rows(2.5)
        write_table(os.path.join(cls.dir, "tha_20190201_20190228_avgdist.txt"), cls.feb)
        write_table(os.path.join(cls.dir, "tha_default_avgdist.txt"), cls.default)
        write_table(os.path.join(cls.dir, "tha", "l1", "fgm", "0000", "spin_cal", "tha_20190401_20190430_avgdist.txt"),
                    cls.apr)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def table_for(self, t):
        if t < iso_to_unix("2019-03-01T00:00:00Z"):
            return self.feb
        if t < iso_to_unix("2019-04-01T00:00:00Z"):
            return self.default
        return self.apr

    def apply(self, name, rows, *extra):
        raw = os.path.join(self.d, name + ".csv")
        write_raw(raw, rows)
        out = os.path.join(self.d, name + "_out.csv")
        p = run("apply", "--cal", self.cal, "--in", raw, "--out", out, "--profile", "spedas", *extra)
        return p, out

    def read(self, out):
        with open(out) as f:
            header = f.readline().strip().split(",")
            return header, [[float(v) for v in line.split(",")] for line in f]

    def compare(self, got, want):
        self.assertEqual(len(got), len(want))
        worst = 0.0
        for i, (g, w) in enumerate(zip(got, want)):
            for c in range(3):
                worst = max(worst, abs(g[1 + c] - w[c]))
                self.assertAlmostEqual(g[1 + c], w[c], delta=1e-6, msg=f"row {i} comp {c}")
            self.assertEqual(int(g[4]), w[3], f"row {i} flags")
        return worst

    def test_month_boundary_fallback_and_the_missions_layout_fgl_and_fgh(self):
        feb_end = iso_to_unix("2019-02-28T23:59:00Z")
        rows = rows_for(feb_end, 120, "fgl", 4.0, feb_end - 0.7, no_phase={17, 18})  # across 2019-03-01
        rows += rows_for(iso_to_unix("2019-04-10T12:00:00Z"), 20, "fgh", 128.0, iso_to_unix("2019-04-10T11:59:59Z"))
        p, out = self.apply("months", rows, "--spin-tone", "off", "--spin-harmonics", self.dir)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn("2 without a phase reference", p.stderr)
        _, got = self.read(out)
        worst = self.compare(got, expected(self.recs, rows, self.table_for))
        # It did something: against the same run without the step.
        p2, out2 = self.apply("months_off", rows, "--spin-tone", "off")
        self.assertIn("spin harmonics off (no --spin-harmonics PATH)", p2.stderr)
        _, plain = self.read(out2)
        self.assertGreater(max(abs(a[1] - b[1]) for a, b in zip(got, plain)), 0.1)
        print(f"\nmax |fgmcal - reference| {worst:.2e} nT", file=sys.stderr)

    def test_one_table_for_every_month_extrapolates_past_its_ends(self):
        one = os.path.join(self.d, "one_table.txt")
        short = [r for r in table_rows(1.5) if 20.0 <= r[0] <= 300.0]  # phases below 20 and above 300 extrapolate
        write_table(one, short)
        t0 = iso_to_unix("2019-06-01T00:00:00Z")
        rows = rows_for(t0, 30, "fgl", 16.0, t0 - 0.2)
        p, out = self.apply("one", rows, "--spin-tone", "off", "--spin-harmonics", one)
        self.assertEqual(p.returncode, 0, p.stderr)
        _, got = self.read(out)
        self.compare(got, expected(self.recs, rows, lambda t: short))

    def test_the_spin_tone_is_fitted_on_the_corrected_data(self):
        t0 = iso_to_unix("2019-02-10T00:00:00Z")
        rows = rows_for(t0, 1500, "fgl", 4.0, t0 - 1.1)  # 25 min: the spin tone's batch needs minutes
        p, out = self.apply("tone", rows, "--spin-harmonics", self.dir)
        self.assertEqual(p.returncode, 0, p.stderr)
        _, got = self.read(out)
        want = expected(self.recs, rows, self.table_for)
        times = [r["time"] for r in rows]
        xy = np.array([[w[0], w[1]] for w in want])
        tone, off, mask = st.remove(times, xy, "fgl", [self.recs[0]["t"]])
        self.assertGreater(sum(mask), len(rows) // 2)
        for i, g in enumerate(got):
            for c in range(2):
                self.assertAlmostEqual(g[1 + c], tone[i][c], delta=1e-6, msg=f"row {i} comp {c}")
            self.assertAlmostEqual(g[3], want[i][2], delta=1e-6)

    def test_errors_name_the_month_the_files_and_the_bad_line(self):
        t0 = iso_to_unix("2019-02-10T00:00:00Z")
        rows = rows_for(t0, 5, "fgl", 4.0, t0)
        empty = os.path.join(self.d, "empty_dir")
        os.makedirs(empty, exist_ok=True)
        p, _ = self.apply("err1", rows, "--spin-harmonics", empty)
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("no table for tha in 2019-02", p.stderr)
        self.assertIn("tha_20190201_20190228_avgdist.txt", p.stderr)
        self.assertIn("tha_default_avgdist.txt", p.stderr)
        bad = os.path.join(self.d, "bad_table.txt")
        with open(bad, "w") as f:
            f.write("0 1 2 3\n10 1 2 3\n5 1 2 3\n")
        p, _ = self.apply("err2", rows, "--spin-harmonics", bad)
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("bad_table.txt:3: DEGREE does not increase", p.stderr)

    def test_shadows_leave_their_samples_uncorrected(self):
        t0 = iso_to_unix("2019-02-10T00:00:00Z")
        rows = rows_for(t0, 20, "fgl", 4.0, t0 - 0.4)
        shadows = os.path.join(self.d, "shadows.csv")
        with open(shadows, "w") as f:
            f.write(f"start,stop\n{t0 + 5!r},{t0 + 8!r}\n")
        p, out = self.apply("shadow", rows, "--spin-tone", "off", "--spin-harmonics", self.dir, "--shadows", shadows)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn("12 in shadow", p.stderr)  # 3 s at 4 Hz
        _, got = self.read(out)
        want = expected(self.recs, rows, self.table_for)
        plain = expected(self.recs, [dict(r, sun=None) for r in rows], self.table_for)
        for i, (g, r) in enumerate(zip(got, rows)):
            in_shadow = t0 + 5 <= r["time"] < t0 + 8
            w = plain[i] if in_shadow else want[i]
            for c in range(3):
                self.assertAlmostEqual(g[1 + c], w[c], delta=1e-6, msg=f"row {i}")
            self.assertEqual(bool(int(g[4]) & FLAG_HARMONICS), not in_shadow, f"row {i}")


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0]] + sys.argv[3:], verbosity=2)
