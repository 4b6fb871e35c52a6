#!/usr/bin/python3
"""fgmcald's products end to end (README "Spin fits and GSE/GSM"): DSL, GSE,
GSM frames and spin fits published live equal, bit for bit, `fgmcal apply
--coordinates dsl,gse,gsm --spin-fits` on the raw recording of the same
frames; a field known in GSE comes out; frames without a phase reference or
outside the attitude get none, counted by reason; the attitude file is
hot-reloaded, and a bad one keeps the previous (file:line logged, counted).

usage: FGMCAL_BUILD=build/release test_products.py [TestClass.test_name]
"""
import math
import os
import subprocess
import sys
import time
import unittest

import numpy as np
import zmq

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "support"))
import cdf_py  # noqa: E402
import fgmtest as ft  # noqa: E402
import products_ref as ref  # noqa: E402
from test_mission import write_recording  # noqa: E402

KR = 25000.0 / 2 ** 23
# An identity record (SSL = kr counts with --kr fixed --filter-model none).
CAL = "2019-01-01T00:00:00Z 0 0 0 1 0 0 0 1 0 0 0 1 3.0\n"
T0 = 1553040000.0  # 2019-03-20T00:00:00Z
SPIN = 3.0
PULSE0 = T0 - 1.3
B_GSE = np.array([-15.0, 8.0, 25.0])
RATE, PER_FRAME, SECONDS = 16.0, 40, 60


def attitude(ra0):
    return [(T0 - 60 + 60 * k, ra0 + 0.05 * k, 63.0 - 0.02 * k) for k in range(4)]  # T0-60 .. T0+120


def write_attitude(path, rows, bad_line=None):
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.write("time,spinras,spindec\n")
        for t, ra, dec in rows:
            f.write(f"{t!r},{ra!r},{dec!r}\n")
        if bad_line:
            f.write(bad_line)
    os.replace(tmp, path)


def write_state_cdf(path, rows):
    """The mission's L1 state CDF layout for the attitude: tha_spinras, tha_spindec and their DEPEND_TIME."""
    w = cdf_py.Writer(big_endian=True)
    w.var("tha_state_time", cdf_py.CDF_DOUBLE, [], [[t] for t, _, _ in rows])
    ras = w.var("tha_spinras", 44, [], [[ra] for _, ra, _ in rows])
    dec = w.var("tha_spindec", 44, [], [[d] for _, _, d in rows])
    for v in (ras, dec):
        w.vattr("DEPEND_TIME", v, cdf_py.CDF_CHAR, "tha_state_time")
    w.write(path)


def frames(att_rows, t0=T0, seconds=SECONDS, seq0=0, phase=True):
    """RawFrames of B_GSE carried through the attitude and spin phase (the test's own inverse)."""
    out = []
    n = int(seconds * RATE)
    for off in range(0, n, PER_FRAME):
        start = t0 + off / RATE
        # The last sun pulse at or before the frame's start, as a telemetry source gives it.
        sun = PULSE0 + math.floor((start - PULSE0) / SPIN) * SPIN
        counts = []
        for i in range(off, min(n, off + PER_FRAME)):
            t = t0 + i / RATE
            dsl = ref.gse_to_dsl(t, B_GSE, att_rows)
            phi = 2 * math.pi / SPIN * (t - sun)
            c, s = math.cos(phi), math.sin(phi)
            ssl = (c * dsl[0] + s * dsl[1], -s * dsl[0] + c * dsl[1], dsl[2])
            counts.append(tuple(round(v / KR) for v in ssl))
        fr = ft.raw_frame(probe="tha", seq=seq0 + off // PER_FRAME, t0=start, rate=RATE, counts=counts, spin=SPIN)
        if phase:
            fr.sun_pulse_time = sun
        out.append(("tha", fr))
    return out


def collect(sock, quiet=1.0, timeout=30):
    got, deadline, last = [], time.time() + timeout, time.time()
    while time.time() < deadline and time.time() - last < quiet:
        if sock.poll(50):
            topic, payload = sock.recv_multipart()
            got.append((topic.decode(), payload))
            last = time.time()
    return got


def fvals(text):
    return [float(v) for v in text.split(",")]


def same(a, b):
    return (math.isnan(a) and math.isnan(b)) or a == b


class ProductsDaemonTest(ft.DaemonTestCase):
    PREFIX = "fgmcal-products-"

    def setUp(self):
        super().setUp()
        with open(os.path.join(self.cal_dir, "tha_fgmcal.txt"), "w") as f:
            f.write(CAL)
        self.att = os.path.join(self.tmp, "att.csv")
        self.att_rows = attitude(40.0)
        write_attitude(self.att, self.att_rows)
        self.config = os.path.join(self.tmp, "products.toml")
        with open(self.config, "w") as f:
            f.write('[output]\ncoordinates = ["ssl", "dsl", "gse", "gsm"]\nspin_fits = true\n'
                    f'[attitude]\nfile = "{self.att}"\n[calibration]\nkr = "fixed"\nfilter_model = "none"\n'
                    'reload_poll_ms = 50\n')

    def start(self):
        d = self.daemon("--config", self.config)
        sub = self.ctx.socket(zmq.SUB)
        sub.setsockopt(zmq.RCVHWM, 1000000)
        sub.setsockopt(zmq.SUBSCRIBE, b"")
        sub.connect(d.out)
        time.sleep(0.3)
        pub = ft.Publisher(self.ctx, d.inp)
        return d, sub, pub

    def test_live_products_equal_offline_bit_for_bit_and_the_known_field(self):
        d, sub, pub = self.start()
        sub_csv = os.path.join(self.tmp, "live_fgs.csv")
        fgm_sub = self.track(subprocess.Popen([ft.binary("fgm-sub"), "--input", d.out, "--topic", "fgs/tha", "--csv",
                                               sub_csv, "--idle-exit", "1.5", "--quiet"], stderr=subprocess.PIPE))
        time.sleep(0.3)
        fr = frames(self.att_rows)
        for topic, f in fr:
            pub.send(f, topic)
        got = collect(sub)
        fgm_sub.wait(30)
        pub.close()
        sub.close()
        self.assertEqual(d.stop(), 0)
        by_topic = {}
        for topic, payload in got:
            by_topic.setdefault(topic, []).append(payload)
        self.assertEqual(len(by_topic["tha"]), len(fr))
        for t in ("dsl/tha", "gse/tha", "gsm/tha"):
            self.assertEqual(len(by_topic[t]), len(fr), t)
        live = {}
        for t in ("dsl/tha", "gse/tha", "gsm/tha"):
            rows = []
            for payload in by_topic[t]:
                f = ft.fgm_pb2.SslFrame()
                f.ParseFromString(payload)
                self.assertEqual(ft.fgm_pb2.Coordinates.Name(f.coordinates), t[:3].upper())
                rows += list(zip(f.bx, f.by, f.bz))
            live[t] = rows
        fits = []
        for payload in by_topic["fgs/tha"]:
            m = ft.fgm_pb2.SpinFit()
            m.ParseFromString(payload)
            fits.append(m)
        # The known field, in the waveform and in every fitted spin (quantisation: sqrt(3) kr/2).
        self.assertLess(np.max(np.abs(np.array(live["gse/tha"]) - B_GSE)), 2.6e-3)
        fitted = [m for m in fits if m.npoints > 5]
        self.assertGreaterEqual(len(fitted), SECONDS / SPIN - 2)
        for m in fitted:
            np.testing.assert_allclose(list(m.gse), B_GSE, atol=2.6e-3)
        # Offline on the raw recording of the same frames: the same values, bit for bit.
        raw = os.path.join(self.tmp, "raw.fgmrec")
        write_recording(raw, fr)
        out, fgs = os.path.join(self.tmp, "off.csv"), os.path.join(self.tmp, "fgs.csv")
        p = subprocess.run([ft.binary("fgmcal"), "apply", "--cal-dir", self.cal_dir, "--in", raw, "--out", out,
                            "--kr", "fixed", "--filter-model", "none", "--coordinates", "dsl,gse,gsm", "--attitude",
                            self.att, "--spin-fits", fgs], capture_output=True, text=True, timeout=60)
        self.assertEqual(p.returncode, 0, p.stderr)
        with open(out) as f:
            header = f.readline().strip().split(",")
            rows = [line.strip().split(",") for line in f]
        k = header.index("bx_dsl")
        self.assertEqual(len(rows), len(live["dsl/tha"]))
        for i, r in enumerate(rows):
            for j, t in enumerate(("dsl/tha", "gse/tha", "gsm/tha")):
                for c in range(3):
                    self.assertTrue(same(float(r[k + 3 * j + c]), live[t][i][c]), (i, t, c, r, live[t][i]))
        with open(fgs) as f:
            self.assertEqual(f.readline().strip(), "time,bx,by,bz,a,sigma,npoints,bx_gse,by_gse,bz_gse,bx_gsm,by_gsm,"
                                                   "bz_gsm")
            off_fits = [fvals(line) for line in f]
        self.assertEqual(len(off_fits), len(fits))
        for o, m in zip(off_fits, fits):
            want = [m.time, m.bx, m.by, m.bz, m.a, m.sigma, m.npoints] + list(m.gse) + list(m.gsm)
            self.assertEqual(len(o), len(want))
            for a, b in zip(o, want):
                self.assertTrue(same(a, b), (o, want))
        # fgm-sub on the topic writes the offline file byte for byte.
        with open(sub_csv) as a, open(fgs) as b:
            self.assertEqual(a.read(), b.read())
        c = d.counters()
        self.assertEqual(c["tha_spin_fits_out"], len(fits))
        self.assertEqual(c["tha_gse_frames_out"], len(fr))

    def test_frames_without_phase_or_outside_the_attitude_get_none_counted(self):
        d, sub, pub = self.start()
        inside = frames(self.att_rows, seconds=5)
        no_phase = frames(self.att_rows, t0=T0 + 10, seconds=5, seq0=100, phase=False)
        outside = frames(self.att_rows, t0=T0 + 200, seconds=5, seq0=200)
        for topic, f in inside + no_phase + outside:
            pub.send(f, topic)
        got = collect(sub)
        self.assertEqual(d.stop(), 0)
        count = lambda t: sum(1 for topic, _ in got if topic == t)  # noqa: E731
        self.assertEqual(count("tha"), len(inside) + len(no_phase) + len(outside))
        self.assertEqual(count("dsl/tha"), len(inside) + len(outside))
        self.assertEqual(count("gse/tha"), len(inside))
        c = d.counters()
        self.assertEqual(c["dsl_no_phase"], len(no_phase))
        self.assertEqual(c["geo_outside_attitude"], len(outside))
        pub.close()
        sub.close()

    def test_the_attitude_file_is_reloaded_and_a_bad_one_keeps_the_previous(self):
        d, sub, pub = self.start()
        for topic, f in frames(self.att_rows, seconds=3):
            pub.send(f, topic)
        first = [p for t, p in collect(sub) if t == "gse/tha"]
        self.assertTrue(first)
        # A bad file: the previous attitude stays in service, the error names file:line.
        write_attitude(self.att, self.att_rows, bad_line="1553040200,12,nope\n")
        d.wait_counter("attitude_reloads_failed", 1)
        self.assertIn("att.csv:6: spindec", d.text())
        for topic, f in frames(self.att_rows, seconds=3, seq0=10):
            pub.send(f, topic)
        again = [p for t, p in collect(sub) if t == "gse/tha"]
        self.assertEqual(len(again), len(first))
        # A new attitude (the spin axis 20 degrees away): taken, and GSE follows it.
        new_rows = attitude(60.0)
        write_attitude(self.att, new_rows)
        d.wait_counter("attitude_reloads_ok", 1)
        for topic, f in frames(self.att_rows, seconds=3, seq0=20):
            pub.send(f, topic)
        moved = [p for t, p in collect(sub) if t == "gse/tha"]
        f = ft.fgm_pb2.SslFrame()
        f.ParseFromString(moved[0])
        # The frames were built for the old attitude: under the new one GSE is no longer B_GSE.
        self.assertGreater(abs(f.bx[0] - B_GSE[0]) + abs(f.by[0] - B_GSE[1]) + abs(f.bz[0] - B_GSE[2]), 1.0)
        self.assertEqual(d.counters()["attitude_version"], 2)
        pub.close()
        sub.close()
        self.assertEqual(d.stop(), 0)


    def test_a_state_cdf_attitude_gives_the_known_field(self):
        """attitude.file may be the mission's state CDF (float spinras/spindec, as the state files hold them)."""
        rows = [(t, float(np.float32(ra)), float(np.float32(dec))) for t, ra, dec in self.att_rows]
        state = os.path.join(self.tmp, "tha_l1_state_20190320_v01.cdf")
        write_state_cdf(state, rows)
        with open(self.config, "w") as f:
            f.write('[output]\ncoordinates = ["ssl", "gse"]\n'
                    f'[attitude]\nfile = "{state}"\n[calibration]\nkr = "fixed"\nfilter_model = "none"\n')
        d, sub, pub = self.start()
        fr = frames(rows, seconds=6)
        for topic, f in fr:
            pub.send(f, topic)
        gse = [p for t, p in collect(sub) if t == "gse/tha"]
        self.assertEqual(len(gse), len(fr))
        vals = []
        for payload in gse:
            f = ft.fgm_pb2.SslFrame.FromString(payload)
            vals += list(zip(f.bx, f.by, f.bz))
        self.assertLess(np.max(np.abs(np.array(vals) - B_GSE)), 2.6e-3)
        self.assertIn("attitude version 1 in service, 4 rows", d.text())
        pub.close()
        sub.close()
        self.assertEqual(d.stop(), 0)


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0]] + sys.argv[1:], verbosity=2)
