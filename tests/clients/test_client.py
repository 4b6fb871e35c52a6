#!/usr/bin/python3
"""Tests of the Python client package, converter and quicklook against a
running fgmcald (real processes, ipc:// sockets).

usage: FGMCAL_BUILD=build/release test_client.py
"""
import os
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "clients", "python"))
sys.path.insert(0, os.path.join(ROOT, "tests", "daemon"))
import numpy as np  # noqa: E402

import fgmtest as ft  # noqa: E402
from fgmclient import Subscriber, read_recording  # noqa: E402

CAL = ("2007-02-28T09:38:55.123Z 3.60605 10.99741 5.35274 0.08291 -0.0032 -0.99635 -0.00041 -1 0.00116 "
       "-0.99654 -0.00292 -0.08448 3\n")
B = np.array([-18.25, 42.5, -27.125])


def png_size(path):
    with open(path, "rb") as f:
        head = f.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n", head[:8]
    return struct.unpack(">II", head[16:24])


class ClientTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmpdir = tempfile.TemporaryDirectory(prefix="fgmclient-")
        cls.tmp = cls.tmpdir.name
        cal_dir = os.path.join(cls.tmp, "cal")
        os.makedirs(cal_dir)
        with open(os.path.join(cal_dir, "tha_fgmcal.txt"), "w") as f:
            f.write(CAL)
        cfg = os.path.join(cls.tmp, "d.toml")
        with open(cfg, "w") as f:
            f.write('[output]\ncoordinates = ["ssl", "dsl"]\nspin_fits = true\n')
        cls.sim = f"ipc://{cls.tmp}/sim"
        cls.out = f"ipc://{cls.tmp}/out"
        cls.daemon = subprocess.Popen([ft.binary("fgmcald"), "--config", cfg, "--input", cls.sim, "--output", cls.out,
                                       "--cal-dir", cal_dir], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(0.3)
        cls.rec = os.path.join(cls.tmp, "ssl.fgmrec")
        recorder = subprocess.Popen([ft.binary("fgm-record"), "--input", cls.out, "--out", cls.rec, "--kind", "ssl"],
                                    stderr=subprocess.DEVNULL)
        cls.frames = []
        sub = Subscriber(cls.out, probes=["tha", "dsl/tha", "fgs/tha"], timeout=3.0)
        th = threading.Thread(target=lambda: cls.frames.extend(sub))
        th.start()
        time.sleep(0.5)
        subprocess.run([ft.binary("fgm-sim"), "--output", cls.sim, "--cal-dir", cal_dir, "--frames", "30",
                        "--samples-per-frame", "32", "--rate", "16", "--filter", "2", "--max", "--quiet",
                        "--field", *map(str, B)], check=True, timeout=60)
        th.join(30)
        sub.close()
        time.sleep(0.3)
        recorder.send_signal(signal.SIGTERM)
        recorder.wait(10)
        cls.gaps = sub.gaps
        cls.fits = [f for f in cls.frames if f.topic.startswith("fgs/")]
        cls.frames = [f for f in cls.frames if not f.topic.startswith("fgs/")]

    @classmethod
    def tearDownClass(cls):
        cls.daemon.send_signal(signal.SIGTERM)
        cls.daemon.wait(30)
        cls.tmpdir.cleanup()

    def test_subscriber_yields_spin_fits_of_the_constant_field(self):
        # 30 frames of 2 s at 16 Hz: a 60 s constant field, spin fits every 3 s (fgm-sim sets the phase).
        self.assertGreater(len(self.fits), 10)
        for f in self.fits:
            self.assertEqual((f.probe, f.datatype), ("tha", "fgl"))
            self.assertGreater(f.npoints, 5)
        # A constant field: every fit's |B| is the field's |B| (the rotation into DSL keeps it).
        for f in self.fits:
            self.assertAlmostEqual(float(np.linalg.norm(f.b_dsl)), float(np.linalg.norm(B)), delta=0.01)

    def test_subscriber_counts_sequence_gaps_per_topic(self):
        got = []
        sub = Subscriber(self.out, probes=["tha", "dsl/tha"], timeout=3.0)
        th = threading.Thread(target=lambda: got.extend(sub))
        th.start()
        time.sleep(0.5)
        cal_dir = os.path.join(self.tmp, "cal")
        for first in ("100", "110"):  # sequences 100-102, then 110-112: 7 missing per topic
            subprocess.run([ft.binary("fgm-sim"), "--output", self.sim, "--cal-dir", cal_dir, "--frames", "3",
                            "--first-sequence", first, "--samples-per-frame", "8", "--rate", "16", "--max",
                            "--quiet"], check=True, timeout=60)
        th.join(30)
        sub.close()
        self.assertEqual(len(got), 12)
        self.assertEqual(sub.gaps, {"tha": 7, "dsl/tha": 7})

    def test_subscriber_yields_numpy_frames_with_times(self):
        ssl = [f for f in self.frames if f.coordinates == "ssl"]
        dsl = [f for f in self.frames if f.coordinates == "dsl"]
        self.assertEqual(len(ssl), 30)
        self.assertEqual(len(dsl), 30)
        self.assertEqual(self.gaps, {})
        f = ssl[0]
        self.assertEqual((f.probe, f.topic, f.datatype, f.sample_rate), ("tha", "tha", "fgl", 16.0))
        self.assertEqual(f.b.shape, (32, 3))
        np.testing.assert_allclose(np.diff(f.t), 1 / 16.0, rtol=0, atol=1e-6)
        self.assertEqual(ssl[1].t[0], f.t[0] + 2.0)  # 32 samples at 16 Hz
        mags = np.concatenate([np.linalg.norm(x.b, axis=1) for x in ssl])
        self.assertLess(np.abs(mags - np.linalg.norm(B)).max(), 0.005)
        d = np.concatenate([x.b for x in dsl])
        self.assertLess(np.abs(d - B).max(), 0.005)  # DSL of a constant field is constant

    def test_recording_reader_matches_the_live_stream(self):
        rec = read_recording(self.rec)
        live = [f for f in self.frames]
        self.assertEqual(len(rec), len(live))
        for a, b in zip(rec, live):
            self.assertEqual((a.topic, a.sequence), (b.topic, b.sequence))
            np.testing.assert_array_equal(a.b, b.b)
            np.testing.assert_array_equal(a.t, b.t)

    def test_converter_round_trip(self):
        csv = os.path.join(self.tmp, "conv.csv")
        back = os.path.join(self.tmp, "back.fgmrec")
        conv = os.path.join(ROOT, "clients", "python", "fgm_convert.py")
        subprocess.run([sys.executable, conv, self.rec, csv], check=True, capture_output=True)
        with open(csv) as f:
            lines = f.read().splitlines()
        self.assertEqual(lines[0], "time,bx,by,bz,flags,cal_time,probe,sequence,topic")
        self.assertEqual(len(lines) - 1, 60 * 32)
        subprocess.run([sys.executable, conv, csv, back], check=True, capture_output=True)
        a = [f for f in read_recording(self.rec) if f.topic == "tha"]
        b = [f for f in read_recording(back) if f.topic == "tha"]
        self.assertEqual(len(b), 30)
        for x, y in zip(a, b):
            self.assertEqual(x.sequence, y.sequence)
            np.testing.assert_array_equal(x.b, y.b)
            np.testing.assert_allclose(x.t, y.t, rtol=0, atol=1e-6)
        self.assertEqual(len([f for f in read_recording(back) if f.coordinates == "dsl"]), 30)

    def test_converter_refuses_a_raw_recording_in_one_line(self):
        import struct
        raw = os.path.join(self.tmp, "raw.fgmrec")
        with open(raw, "wb") as f:  # a header of kind 1 (raw frames), as recording.h documents it
            f.write(b"FGMREC\r\n" + struct.pack("<IId", 1, 1, 0.0) + b"\0" * 8)
        conv = os.path.join(ROOT, "clients", "python", "fgm_convert.py")
        p = subprocess.run([sys.executable, conv, raw, os.path.join(self.tmp, "raw.csv")], capture_output=True,
                           text=True)
        self.assertNotEqual(p.returncode, 0)
        self.assertNotIn("Traceback", p.stderr)
        self.assertEqual(len(p.stderr.strip().splitlines()), 1, p.stderr)
        self.assertIn("is a recording of raw frames (counts), not SSL", p.stderr)

    def test_quicklook_png_from_recording_and_csv(self):
        ql = os.path.join(ROOT, "clients", "python", "fgm_quicklook.py")
        png = os.path.join(self.tmp, "ql.png")
        p = subprocess.run([sys.executable, ql, "--recording", self.rec, "--probe", "tha", "--out", png,
                            "--width", "1000", "--height", "700"], capture_output=True, text=True, timeout=120)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertGreater(os.path.getsize(png), 10000)
        self.assertEqual(png_size(png), (1000, 700))
        png2 = os.path.join(self.tmp, "ql_dsl.png")
        p = subprocess.run([sys.executable, ql, "--recording", self.rec, "--coordinates", "dsl", "--out", png2],
                           capture_output=True, text=True, timeout=120)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertEqual(png_size(png2), (1200, 800))
        csv = os.path.join(self.tmp, "ql.csv")
        subprocess.run([sys.executable, os.path.join(ROOT, "clients", "python", "fgm_convert.py"), self.rec, csv],
                       check=True, capture_output=True)
        png3 = os.path.join(self.tmp, "ql_csv.png")
        p = subprocess.run([sys.executable, ql, "--csv", csv, "--out", png3], capture_output=True, text=True, timeout=120)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertEqual(png_size(png3), (1200, 800))
        p = subprocess.run([sys.executable, ql, "--recording", self.rec, "--probe", "thb", "--out", png3],
                           capture_output=True, text=True, timeout=120)
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("no ssl frames for thb", p.stderr)

    def test_quicklook_titles_every_data_type_and_envelopes_millions_of_samples(self):
        import resource
        from fgmclient._proto import pb
        from fgmclient.recording import RecordingWriter
        rec = os.path.join(self.tmp, "mixed.fgmrec")
        w = RecordingWriter(rec)
        t0 = 1.7e9
        n_fgh = 0
        for k in range(500):  # FGH 128 Hz, 4096-sample frames: 2 048 000 samples
            f = pb.SslFrame(probe="tha", datatype=1, sequence=k, start_time=t0 + k * 32.0, sample_rate=128.0,
                            cal_time=t0 - 100)
            x = np.full(4096, 53.62)
            f.bx.extend(x)
            f.by.extend(x)
            f.bz.extend(x)
            w.append(0.0, "tha", f.SerializeToString())
            n_fgh += 4096
        for k in range(10):  # and FGL 4 Hz
            f = pb.SslFrame(probe="tha", datatype=0, sequence=1000 + k, start_time=t0 + k * 16.0, sample_rate=4.0,
                            cal_time=t0 - 100)
            f.bx.extend(np.full(64, 1.0))
            f.by.extend(np.full(64, 2.0))
            f.bz.extend(np.full(64, 3.0))
            w.append(0.0, "tha", f.SerializeToString())
        w.close()
        ql = os.path.join(ROOT, "clients", "python", "fgm_quicklook.py")
        png = os.path.join(self.tmp, "mixed.png")
        before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        t = time.time()
        p = subprocess.run([sys.executable, ql, "--recording", rec, "--out", png], capture_output=True, text=True,
                           timeout=120)
        took = time.time() - t
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertEqual(png_size(png), (1200, 800))
        self.assertIn(f"{n_fgh + 640} samples (1200 min/max columns)", p.stderr)
        self.assertIn("THA FGM FGH 128 Hz + FGL 4 Hz, SSL, cal record", p.stderr)
        rss_mb = max(before, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss) / 1024
        print(f"\nquicklook of {n_fgh + 640} samples: {took:.1f} s, max RSS {rss_mb:.0f} MB", file=sys.stderr)
        self.assertLess(took, 60)


if __name__ == "__main__":
    import warnings
    warnings.simplefilter("ignore", ResourceWarning)
    unittest.main(argv=[sys.argv[0], "-v", *sys.argv[1:]], warnings="ignore")
