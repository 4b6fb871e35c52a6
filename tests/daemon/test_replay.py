#!/usr/bin/python3
"""Recording, replay and DSL end to end (issue 4), with the real binaries.

usage: FGMCAL_BUILD=build/release test_replay.py [TestClass.test_name]
"""
import math
import os
import signal
import struct
import subprocess
import sys
import time
import unittest
import zlib

sys.path.insert(0, os.path.dirname(__file__))
import fgmtest as ft  # noqa: E402
import zmq  # noqa: E402

CAL = ("2007-02-28T09:38:55.123Z 3.60605 10.99741 5.35274 0.08291 -0.0032 -0.99635 -0.00041 -1 0.00116 "
       "-0.99654 -0.00292 -0.08448 3\n")
B_DSL = (-18.25, 42.5, -27.125)


def read_recording(path):
    """Independent reader of the documented format (README / recording.h)."""
    with open(path, "rb") as f:
        data = f.read()
    assert data[:8] == b"FGMREC\r\n", data[:8]
    version, kind = struct.unpack_from("<II", data, 8)
    assert version == 1
    pos, frames, torn = 32, [], False
    while pos < len(data):
        if len(data) - pos < 18:
            torn = True
            break
        length, crc, t, tlen = struct.unpack_from("<IIdH", data, pos)
        end = pos + 18 + tlen + length
        if end > len(data):
            torn = True
            break
        topic = data[pos + 18:pos + 18 + tlen]
        payload = data[pos + 18 + tlen:end]
        if zlib.crc32(topic + payload) != crc:
            torn = True
            break
        frames.append((t, topic.decode(), payload))
        pos = end
    return kind, frames, torn


class ReplayTest(ft.DaemonTestCase):
    PREFIX = "fgmcal-replay-"

    def setUp(self):
        super().setUp()
        with open(os.path.join(self.cal_dir, "tha_fgmcal.txt"), "w") as f:
            f.write(CAL)

    def start(self, *args, **kw):
        p = subprocess.Popen([*args], stdout=subprocess.DEVNULL, stderr=kw.get("stderr", subprocess.DEVNULL))
        self.procs.append(p)
        return p

    def daemon(self, name, inp, extra=()):  # overrides the fixture: explicit endpoints
        out = f"ipc://{self.tmp}/{name}_out"
        d = self.start(ft.binary("fgmcald"), "--input", inp, "--output", out, "--cal-dir", self.cal_dir,
                       "--stats-interval", "60", *extra)
        time.sleep(0.3)
        return d, out

    def record(self, inp, path, kind, *extra):
        r = self.start(ft.binary("fgm-record"), "--input", inp, "--out", path, "--kind", kind, *extra)
        time.sleep(0.3)
        return r

    def stop(self, p):
        p.send_signal(signal.SIGTERM)
        self.assertEqual(p.wait(30), 0)

    def test_live_replay_10x_max_and_offline_are_identical(self):
        sim_ep = f"ipc://{self.tmp}/sim"
        live_d, live_out = self.daemon("live", sim_ep)
        raw_rec = os.path.join(self.tmp, "raw.fgmrec")
        live_ssl = os.path.join(self.tmp, "live_ssl.fgmrec")
        r_raw = self.record(sim_ep, raw_rec, "raw")
        r_ssl = self.record(live_out, live_ssl, "ssl")
        # A live stream: 40 frames in real time x20 (4 Hz averaged FGL, 16 samples a frame).
        subprocess.run([ft.binary("fgm-sim"), "--output", sim_ep, "--cal-dir", self.cal_dir, "--subscribers", "2",
                        "--frames", "40", "--samples-per-frame", "16", "--speed", "20", "--quiet",
                        "--start", "2007-03-01T00:00:00Z"], check=True, timeout=60)
        time.sleep(0.5)
        for p in (r_raw, live_d):
            self.stop(p)
        time.sleep(0.3)
        self.stop(r_ssl)
        kind, raw_frames, torn = read_recording(raw_rec)
        self.assertEqual((kind, len(raw_frames), torn), (1, 40, False))
        _, live, _ = read_recording(live_ssl)
        self.assertEqual(len(live), 40)
        # Replays into a fresh daemon.
        for speed in ("10", "max"):
            rep_in = f"ipc://{self.tmp}/rep_{speed}"
            d, out = self.daemon(f"rep{speed}", rep_in, ("--input-bind",))
            rec_path = os.path.join(self.tmp, f"replay_{speed}.fgmrec")
            r = self.record(out, rec_path, "ssl")
            t0 = time.time()
            subprocess.run([ft.binary("fgm-replay"), raw_rec, "--output", rep_in, "--connect", "--speed", speed],
                           check=True, timeout=60, stderr=subprocess.DEVNULL)
            took = time.time() - t0
            time.sleep(0.5)
            self.stop(d)
            time.sleep(0.3)
            self.stop(r)
            _, rep, _ = read_recording(rec_path)
            self.assertEqual([p for _, _, p in rep], [p for _, _, p in live], f"replay at {speed} differs")
            self.assertEqual([t for _, t, _ in rep], ["tha"] * 40)
            if speed == "10":
                span = raw_frames[-1][0] - raw_frames[0][0]
                self.assertGreater(took, 0.8 * span / 10, "10x pacing not honoured")
        # Offline: the same recording through `fgmcal apply`.
        off = os.path.join(self.tmp, "offline.fgmrec")
        subprocess.run([ft.binary("fgmcal"), "apply", "--cal-dir", self.cal_dir, "--in", raw_rec, "--out", off],
                       check=True, capture_output=True)
        _, offline, _ = read_recording(off)
        self.assertEqual([p for _, _, p in offline], [p for _, _, p in live])
        # And as CSV, numbers equal to the live frames' values.
        csv = os.path.join(self.tmp, "offline.csv")
        subprocess.run([ft.binary("fgmcal"), "apply", "--cal-dir", self.cal_dir, "--in", raw_rec, "--out", csv],
                       check=True, capture_output=True)
        with open(csv) as f:
            rows = f.read().splitlines()
        self.assertEqual(rows[0], "time,bx,by,bz,flags,cal_time,probe,sequence")
        first = ft.fgm_pb2.SslFrame.FromString(live[0][2])
        self.assertEqual(float(rows[1].split(",")[1]), first.bx[0])
        self.assertEqual(len(rows) - 1, 40 * 16)

    def test_torn_recording_reads_up_to_the_tear(self):
        sim_ep = f"ipc://{self.tmp}/sim"
        raw_rec = os.path.join(self.tmp, "torn.fgmrec")
        r = self.record(sim_ep, raw_rec, "raw")
        sim = self.start(ft.binary("fgm-sim"), "--output", sim_ep, "--cal-dir", self.cal_dir, "--max",
                         "--frames", "1000000", "--samples-per-frame", "2048", "--quiet")
        time.sleep(1.0)
        r.send_signal(signal.SIGKILL)  # mid-stream
        r.wait()
        sim.kill()
        _, frames, _ = read_recording(raw_rec)  # kill -9 may itself have torn the last write
        self.assertGreater(len(frames), 10)
        # Tear the file inside its last COMPLETE frame, as a crash during write(2) would.
        end = 32 + sum(18 + len(t.encode()) + len(p) for _, t, p in frames)
        self.assertLessEqual(end, os.path.getsize(raw_rec))
        with open(raw_rec, "r+b") as f:
            f.truncate(end - 100)
        _, frames2, torn = read_recording(raw_rec)
        self.assertTrue(torn)
        self.assertEqual(len(frames2), len(frames) - 1)
        p = subprocess.run([ft.binary("fgmcal"), "apply", "--cal-dir", self.cal_dir, "--in", raw_rec, "--out",
                            os.path.join(self.tmp, "t.fgmrec")], capture_output=True, text=True)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn(f"{len(frames2)} frames", p.stderr)
        self.assertIn("torn tail at byte", p.stderr)

    def test_dsl_of_a_constant_field_is_constant(self):
        cfg = os.path.join(self.tmp, "dsl.toml")
        with open(cfg, "w") as f:
            f.write('[output]\ncoordinates = ["ssl", "dsl"]\n')
        ctx = zmq.Context()
        try:
            cases = [("fgl", 4, 2), ("fgl", 16, 2), ("fgl", 64, 2), ("fgl", 32, 0), ("fgh", 128, 0), ("fgh", 128, 2),
                     ("fge", 8, 0)]
            for i, (dt, rate, filt) in enumerate(cases):
                sim_ep = f"ipc://{self.tmp}/sim{i}"
                d, out = self.daemon(f"dsl{i}", sim_ep, ("--config", cfg, "--stats-file",
                                                         os.path.join(self.tmp, f"dsl{i}.json")))
                sub = ft.Subscriber(ctx, out, b"dsl/tha")
                subprocess.run([ft.binary("fgm-sim"), "--output", sim_ep, "--cal-dir", self.cal_dir, "--datatype", dt,
                                "--rate", str(rate), "--filter", str(filt), "--frames", "10",
                                "--samples-per-frame", str(max(16, rate)), "--max", "--quiet",
                                "--field", *map(str, B_DSL), "--spin-period", "3.0"], check=True, timeout=60)
                got = sub.recv(10)
                self.assertEqual(len(got), 10, (dt, rate, filt))
                worst = 0.0
                for topic, f in got:
                    self.assertEqual(topic, "dsl/tha")
                    self.assertEqual(f.coordinates, ft.fgm_pb2.DSL)
                    for k in range(len(f.bx)):
                        for err in (abs(f.bx[k] - B_DSL[0]), abs(f.by[k] - B_DSL[1]), abs(f.bz[k] - B_DSL[2])):
                            self.assertFalse(math.isnan(err), (dt, rate, filt, k))  # max() would drop a NaN
                            worst = err if err > worst else worst
                # quantisation: half a count (2.98e-3 nT) through Mfilter Mcal, ~0.003 nT
                self.assertLess(worst, 0.004, (dt, rate, filt, worst))
                sub.close()
                self.stop(d)
            # A frame without a phase reference gets no DSL, counted.
            d, out = self.daemon("nophase", f"ipc://{self.tmp}/np", ("--input-bind", "--config", cfg, "--stats-file",
                                                                      os.path.join(self.tmp, "np.json")))
            sub_ssl = ft.Subscriber(ctx, out, b"tha")
            # The DSL topic needs its own subscription: "tha" does not prefix "dsl/tha".
            sub_dsl = ft.Subscriber(ctx, out, b"dsl/tha")
            pub = ft.Publisher(ctx, f"ipc://{self.tmp}/np")
            pub.send(ft.raw_frame("tha", 0, 1.7e9), topic="tha")
            got = sub_ssl.recv(1)
            self.assertEqual(got[0][0], "tha")
            self.assertEqual(sub_ssl.recv(1, timeout=0.5), [])
            self.assertEqual(sub_dsl.recv(1, timeout=0.5), [], "a DSL frame without a phase reference")
            sub_dsl.close()
            self.stop(d)
            import json
            with open(os.path.join(self.tmp, "np.json")) as f:
                c = json.load(f)
            self.assertEqual((c["dsl_no_phase"], c["dsl_frames_out"], c["frames_out"]), (1, 0, 1))
        finally:
            ctx.destroy(linger=0)


if __name__ == "__main__":
    import warnings
    warnings.simplefilter("ignore", ResourceWarning)
    unittest.main(argv=[sys.argv[0], "-v", *sys.argv[1:]], warnings="ignore")
