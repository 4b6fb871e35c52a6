#!/usr/bin/python3
"""fgmcald with calibration.spin_harmonics, end to end: frames equal `fgmcal
apply --spin-harmonics` on the raw recording of the same frames bit for bit;
a month without a table is published uncorrected, flagged (bit 11), counted
and logged; the tables are hot-reloaded (a new default file takes effect, a
bad table keeps the set in service).

usage: FGMCAL_BUILD=build/release test_harmonics.py [TestClass.test_name]
"""
import math
import os
import subprocess
import sys
import time
import unittest

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "support"))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tool"))
import fgmtest as ft  # noqa: E402
from fgm_csv import iso_to_unix  # noqa: E402
from test_mission import read_recording, write_recording  # noqa: E402
from test_spin_harmonics import table_rows, write_table  # noqa: E402

CAL = "2019-01-01T00:00:00Z 0.5 -0.25 1.0 0.0821 0.0041 -0.9961 0.0012 -0.9999 -0.0021 -0.9962 -0.0031 0.0849 3.0\n"
KR = 25000.0 / 2 ** 23
FLAG_HARMONICS, FLAG_NO_TABLE = 1 << 10, 1 << 11


def frames(t0, n_frames, seq0=0, per=32, rate=16.0, spin=3.0):
    out = []
    for k in range(n_frames):
        start = t0 + k * per / rate
        sun = t0 - 0.4 + spin * math.floor((start - t0 + 0.4) / spin)
        counts = [(int(3300 * math.cos(2 * math.pi * (start + i / rate - sun) / spin) / KR),
                   int(3300 * math.sin(2 * math.pi * (start + i / rate - sun) / spin) / KR), int(800 / KR))
                  for i in range(per)]
        fr = ft.raw_frame(probe="tha", seq=seq0 + k, t0=start, rate=rate, counts=counts, spin=spin)
        fr.sun_pulse_time = sun
        out.append(("tha", fr))
    return out


class HarmonicsDaemonTest(ft.DaemonTestCase):
    PREFIX = "fgmcal-harmonics-"

    def setUp(self):
        super().setUp()
        with open(os.path.join(self.cal_dir, "tha_fgmcal.txt"), "w") as f:
            f.write(CAL)
        self.tables = os.path.join(self.tmp, "spin_cal")
        os.makedirs(self.tables)
        write_table(os.path.join(self.tables, "tha_20190201_20190228_avgdist.txt"), table_rows(1.0))
        self.cfg = os.path.join(self.tmp, "h.toml")
        with open(self.cfg, "w") as f:
            f.write(f'[calibration]\nprofile = "spedas"\nspin_tone = false\nspin_harmonics = "{self.tables}"\n'
                    'reload_poll_ms = 50\n')

    def send(self, d, fr):
        sub = ft.Subscriber(self.ctx, d.out)
        pub = ft.Publisher(self.ctx, d.inp)
        for topic, f in fr:
            pub.send(f, topic)
        got = sub.recv(len(fr), timeout=30)
        pub.close()
        sub.close()
        return got

    def test_live_equals_offline_and_a_month_without_a_table_is_flagged_then_reloaded(self):
        d = self.daemon("--config", self.cfg)
        self.assertIn(f"spin harmonics from {self.tables}", d.text())
        feb = frames(iso_to_unix("2019-02-20T10:00:00Z"), 10)
        mar = frames(iso_to_unix("2019-03-02T10:00:00Z"), 5, seq0=100)
        got = self.send(d, feb + mar)
        self.assertEqual(len(got), 15)
        for _, f in got[:10]:
            self.assertTrue(f.flags & FLAG_HARMONICS)
        for _, f in got[10:]:
            self.assertTrue(f.flags & FLAG_NO_TABLE)
            self.assertFalse(f.flags & FLAG_HARMONICS)
        c = d.wait_counter("harmonics_no_table", 5 * 32)
        self.assertEqual(c["tha_harmonics_corrected"], 10 * 32)
        self.assertEqual(c["harmonics_no_table"], 5 * 32)
        self.assertIn("no table for tha in 2019-03", d.text())
        # Offline on the raw recording of February's frames: the same bytes.
        raw = os.path.join(self.tmp, "feb.fgmrec")
        write_recording(raw, feb)
        off = os.path.join(self.tmp, "off.fgmrec")
        p = subprocess.run([ft.binary("fgmcal"), "apply", "--cal-dir", self.cal_dir, "--in", raw, "--out", off,
                            "--profile", "spedas", "--spin-tone", "off", "--spin-harmonics", self.tables],
                           capture_output=True, text=True, timeout=60)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertEqual(read_recording(off)[1], [f.SerializeToString() for _, f in got[:10]])
        # Offline, March is an error naming the month (the daemon published it uncorrected).
        raw_mar = os.path.join(self.tmp, "mar.fgmrec")
        write_recording(raw_mar, mar)
        p = subprocess.run([ft.binary("fgmcal"), "apply", "--cal-dir", self.cal_dir, "--in", raw_mar, "--out",
                            os.path.join(self.tmp, "m.csv"), "--profile", "spedas", "--spin-harmonics", self.tables],
                           capture_output=True, text=True, timeout=60)
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("no table for tha in 2019-03", p.stderr)
        # A bad table: the set in service stays (counted); then a default file: March is corrected.
        with open(os.path.join(self.tables, "tha_20190401_20190430_avgdist.txt"), "w") as f:
            f.write("0 1 2 3\n10 1 2 3\n5 1 2 3\n")
        d.wait_counter("harmonics_reloads_failed", 1)
        self.assertIn("tha_20190401_20190430_avgdist.txt:3: DEGREE does not increase", d.text())
        os.remove(os.path.join(self.tables, "tha_20190401_20190430_avgdist.txt"))
        write_table(os.path.join(self.tables, "tha_default_avgdist.txt"), table_rows(-0.5))
        d.wait_counter("harmonics_reloads_ok", 1)
        again = self.send(d, frames(iso_to_unix("2019-03-02T11:00:00Z"), 3, seq0=200))
        for _, f in again:
            self.assertTrue(f.flags & FLAG_HARMONICS)
        self.assertEqual(d.stop(), 0)

    def test_a_bad_table_at_start_stops_the_daemon_naming_it(self):
        with open(os.path.join(self.tables, "tha_default_avgdist.txt"), "w") as f:
            f.write("0 1 2 3\n")
        p = subprocess.run([ft.binary("fgmcald"), "--config", self.cfg, "--cal-dir", self.cal_dir, "--input",
                            f"ipc://{self.tmp}/x_in", "--output", f"ipc://{self.tmp}/x_out"],
                           capture_output=True, text=True, timeout=30)
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("tha_default_avgdist.txt: fewer than two rows", p.stdout + p.stderr)


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0], "-v", *sys.argv[1:]], warnings="ignore")
