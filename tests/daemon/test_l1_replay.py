#!/usr/bin/python3
"""The mission's L1 FGM CDF replayed through fgmcald (issue 23 item 2): an L1
file written by the tests' own CDF writer (tests/support/cdf_py.py, the
mission's layout) is published by `fgm-replay FILE.cdf`, calibrated by the
daemon, recorded, and compared with `fgmcal apply --in FILE.cdf` on the same
file: every value bit for bit, every time within 1e-7 s, frames cut where the
header in force changes.

usage: FGMCAL_BUILD=build/release test_l1_replay.py [TestClass.test_name]
"""
import math
import os
import signal
import subprocess
import sys
import time
import unittest

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "support"))
import cdf_py  # noqa: E402
import fgmtest as ft  # noqa: E402
from test_replay import read_recording  # noqa: E402

CAL = ("2007-02-28T09:38:55.123Z 3.60605 10.99741 5.35274 0.08291 -0.0032 -0.99635 -0.00041 -1 0.00116 "
       "-0.99654 -0.00292 -0.08448 3\n")
T0 = 1172707200.0  # 2007-03-01T00:00:00Z


def l1_data(dt):
    """Packets of changing state, headers timed at each packet's first sample."""
    times, counts, heds, hed_times = [], [], [], []
    t = T0 + (0.0 if dt == "fgl" else 0.5)
    for k in range(30):
        code = (0, 2, 1)[k % 3] if dt == "fgl" else 0
        rate = 2.0 ** (2 + code) if dt == "fgl" else 128.0
        n = 24 if dt == "fgl" else 128
        h = [0] * 16
        h[0], h[1] = 0x04, 0x60 if dt == "fgl" else 0x61
        h[13] = (2 if k % 4 else 0) << 6 | (1 if k == 9 else 0) << 2
        h[14], h[15] = 0x88, 0x80 | code
        heds.append(h)
        hed_times.append(t)
        for i in range(n):
            ph = 2 * math.pi * (t + i / rate) / 3.0
            times.append(t + i / rate)
            counts.append([int(9000 * math.sin(ph + c) + 500 * c) for c in range(3)])
        t += n / rate
        if k == 14:
            t += 7.25  # a gap: the frame must be cut
    return times, counts, heds, hed_times


class L1Replay(ft.DaemonTestCase):
    PREFIX = "fgmcal-l1replay-"

    def start(self, *args):
        p = subprocess.Popen([*args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.procs.append(p)
        return p

    def stop(self, p):
        p.send_signal(signal.SIGTERM)
        self.assertEqual(p.wait(30), 0)

    def test_replayed_l1_equals_offline(self):
        cal = os.path.join(self.cal_dir, "tha_fgmcal.txt")
        with open(cal, "w") as f:
            f.write(CAL)
        l1 = os.path.join(self.tmp, "tha_l1_fgm_20070301_v01.cdf")
        w = cdf_py.Writer(cvvr_level=6, block_records=200)
        data = {dt: l1_data(dt) for dt in ("fgl", "fgh")}
        for dt, (times, counts, heds, hed_times) in data.items():
            w.var(f"tha_{dt}", cdf_py.CDF_INT4, [3], counts)
            w.var(f"tha_{dt}_time", cdf_py.CDF_DOUBLE, [], [[x] for x in times])
            w.var(f"tha_{dt}_hed", cdf_py.CDF_UINT1, [16], heds)
            w.var(f"tha_{dt}_hed_time", cdf_py.CDF_DOUBLE, [], [[x] for x in hed_times])
        w.write(l1)
        inp, out = f"ipc://{self.tmp}/in", f"ipc://{self.tmp}/out"
        d = self.start(ft.binary("fgmcald"), "--input", inp, "--input-bind", "--output", out, "--cal-dir",
                       self.cal_dir, "--stats-interval", "60")
        time.sleep(0.3)
        rec = os.path.join(self.tmp, "live.fgmrec")
        r = self.start(ft.binary("fgm-record"), "--input", out, "--out", rec, "--kind", "ssl")
        time.sleep(0.3)
        p = subprocess.run([ft.binary("fgm-replay"), l1, "--output", inp, "--connect", "--speed", "max"],
                           capture_output=True, text=True, timeout=60)
        self.assertEqual(p.returncode, 0, p.stderr)
        time.sleep(0.5)
        self.stop(d)
        time.sleep(0.3)
        self.stop(r)
        _, frames, torn = read_recording(rec)
        self.assertFalse(torn)
        live = {"fgl": [], "fgh": []}
        nframes = {"fgl": 0, "fgh": 0}
        for _, _, payload in frames:
            f = ft.fgm_pb2.SslFrame.FromString(payload)
            dt = ("fgl", "fgh", "fge")[f.datatype]
            nframes[dt] += 1
            for i in range(len(f.bx)):
                live[dt].append((f.start_time + i / f.sample_rate, f.bx[i], f.by[i], f.bz[i]))
        for dt in ("fgl", "fgh"):
            csv = os.path.join(self.tmp, f"off_{dt}.csv")
            q = subprocess.run([ft.binary("fgmcal"), "apply", "--cal", cal, "--in", l1, "--datatype", dt, "--out",
                                csv], capture_output=True, text=True, timeout=60)
            self.assertEqual(q.returncode, 0, q.stderr)
            with open(csv) as f:
                rows = [line.split(",") for line in f.read().splitlines()[1:]]
            self.assertEqual(len(live[dt]), len(rows), dt)
            for k, (row, got) in enumerate(zip(rows, live[dt])):
                self.assertLessEqual(abs(float(row[0]) - got[0]), 1e-7, f"{dt} row {k}: time")
                for c in range(3):
                    a, b = float(row[1 + c]), got[1 + c]
                    self.assertTrue(a == b or (math.isnan(a) and math.isnan(b)), f"{dt} row {k} comp {c}: {a} vs {b}")
        # FGH: one frame per header in force (30 runs of the rule over 30 packets) and one more at the gap.
        # FGL: where a packet's samples take the next header of another rate (the mission's rule),
        # its grid no longer fits them: more, shorter frames.
        self.assertEqual(nframes["fgh"], 31)
        self.assertGreater(nframes["fgl"], 31)


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0]] + sys.argv[1:], verbosity=2)
