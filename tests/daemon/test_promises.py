"""README promises that no other test exercised (issue 14 item 6), each against
the real fgmcald: the calibration options reach a running daemon, SIGINT, the
once-per-5-s reject log, output.nodrop = false, and one cal version per frame
while the file is reloaded under multi-sample frames.
"""
import math
import os
import random
import signal
import sys
import threading
import time
import unittest

sys.path.insert(0, os.path.dirname(__file__))
import fgmtest as ft  # noqa: E402
import zmq  # noqa: E402

T0 = 1704067200.0  # 2024-01-01T00:00:00Z
CAL = [("2024-01-01T00:00:00.000Z", (3.61, 11.0, 5.35),
        [0.08291, -0.0032, -0.99635, -0.00041, -1, 0.00116, -0.99654, -0.00292, -0.08448], 3.02, "")]


class PromisesTest(ft.DaemonTestCase):
    def frames_and_rows(self):
        """Frames of every kind the options act on (FGL averaged with filter 2 and 3,
        range 6 where kr header != kr fixed, FGH, FGE), and the same samples as raw CSV rows."""
        rng = random.Random(11)
        frames, rows, t = [], [], T0 + 1.0
        kinds = [(0, 4.0, 2, 6), (0, 16.0, 3, 9), (0, 4.0, 0, 6), (1, 128.0, 0, 6), (2, 8.0, 0, 7)] * 4
        for seq, (dt, rate, filt, rg) in enumerate(kinds):
            n = 32
            counts = [tuple(rng.randint(-4_000_000, 4_000_000) for _ in range(3)) for _ in range(n)]
            frames.append(ft.raw_frame("tha", seq, t, rate if dt == 0 else 0.0, datatype=dt, rng=rg, filt=filt,
                                       counts=counts))
            typ = ["fgl", "fgh", "fge"][dt]
            eff_filt = 0 if dt == 2 else filt
            for i, c in enumerate(counts):
                rows.append(f"{t + i / rate!r},{c[0]},{c[1]},{c[2]},{typ},{rate!r},{rg},0,{eff_filt},\n")
            t += n / rate
        return frames, rows

    def live(self, frames, *flags, config=None):
        extra = list(flags) + (["--config", config] if config else [])
        d = self.daemon(*extra, name="d" + str(len(self.servers)))
        sub = ft.Subscriber(self.ctx, d.out)
        pub = ft.Publisher(self.ctx, d.inp)
        for f in frames:
            pub.send(f, topic="tha")
        got = sub.recv(len(frames))
        self.assertEqual(len(got), len(frames), flags)
        self.assertEqual(d.stop(), 0)
        pub.close()
        sub.close()
        return [(f.start_time + i / f.sample_rate, f.bx[i], f.by[i], f.bz[i]) for _, f in got for i in range(len(f.bx))]

    def offline(self, rows, *flags):
        return ft.apply_offline(self.tmp, os.path.join(self.cal_dir, "tha_fgmcal.txt"), rows, *flags)

    def assert_bit_equal(self, live, offline, what):
        self.assertEqual(len(live), len(offline), what)
        for k, ((t, x, y, z), o) in enumerate(zip(live, offline)):
            self.assertEqual(t, float(o[0]), (what, k))
            for a, b in ((x, o[1]), (y, o[2]), (z, o[3])):
                if b == "nan":
                    self.assertTrue(math.isnan(a), (what, k))
                else:
                    self.assertEqual(a, float(b), (what, k))

    def test_daemon_honours_kr_filter_model_and_averaging_mode(self):
        ft.write_cal(os.path.join(self.cal_dir, "tha_fgmcal.txt"), CAL)
        frames, rows = self.frames_and_rows()
        base = self.live(frames)
        self.assert_bit_equal(base, self.offline(rows), "default")
        cfg = os.path.join(self.tmp, "avg.toml")
        with open(cfg, "w") as fh:
            fh.write("[calibration]\naveraging_mode = 3\n")
        variants = [(("--kr", "fixed"), ("--kr", "fixed"), None), (("--filter-model", "none"), ("--filter-model", "none"), None),
                    (("--filter-model", "spedas"), ("--filter-model", "spedas"), None),
                    ((), ("--averaging-mode", "3"), cfg)]
        for daemon_flags, apply_flags, config in variants:
            got = self.live(frames, *daemon_flags, config=config)
            what = " ".join(apply_flags)
            self.assert_bit_equal(got, self.offline(rows, *apply_flags), what)
            # and the option changed something: it reached the daemon
            differs = sum(1 for a, b in zip(got, base) if a[1:] != b[1:])
            self.assertGreater(differs, 0, f"{what}: same output as the default")

    def test_per_axis_header_ranges_give_per_axis_kr(self):
        # M = [[0,0,-1],[0,-1,0],[-1,0,0]], O = 0: bx = -kr_z b3, by = -kr_y b2, bz = -kr_x b1,
        # each kr = 50000 / 2^(16 + that axis's header range).
        ft.write_cal(os.path.join(self.cal_dir, "tha_fgmcal.txt"), [("2020-01-01T00:00:00Z", (0, 0, 0), None, 3.0, "")])
        d = self.daemon()
        sub = ft.Subscriber(self.ctx, d.out)
        pub = ft.Publisher(self.ctx, d.inp)
        rx, ry, rz = 6, 9, 12
        header = bytearray(16)
        header[0], header[1] = 0x04, 0x60
        header[14] = (rx << 4) | ry
        header[15] = (rz << 4) | 0  # rate code 0: 4 Hz
        counts = [(1000 + i, -2000 - 3 * i, 3000 + 7 * i) for i in range(8)]
        pub.send(ft.raw_frame("tha", 0, T0, 0.0, datatype=0, rng=3, counts=counts, header=bytes(header)))
        (_, f), = sub.recv(1)
        self.assertEqual((f.range, f.sample_rate), (rx, 4.0))
        kr = [50000.0 / 2 ** (16 + r) for r in (rx, ry, rz)]
        for i, (b1, b2, b3) in enumerate(counts):
            self.assertEqual((f.bx[i], f.by[i], f.bz[i]), (-kr[2] * b3, -kr[1] * b2, -kr[0] * b1), i)

    def test_sigint_stops_the_daemon_cleanly(self):
        ft.write_cal(os.path.join(self.cal_dir, "tha_fgmcal.txt"), CAL)
        d = self.daemon()
        sub = ft.Subscriber(self.ctx, d.out)
        pub = ft.Publisher(self.ctx, d.inp)
        for i in range(20):
            pub.send(ft.raw_frame("tha", i, T0 + 4 * i))
        self.assertEqual(len(sub.recv(20)), 20)
        d.proc.send_signal(signal.SIGINT)
        self.assertEqual(d.proc.wait(20), 0)
        text = d.text()
        self.assertIn("SIGINT received", text)
        self.assertIn("stopped cleanly", text)

    def test_reject_log_is_one_line_per_reason_per_5_s(self):
        ft.write_cal(os.path.join(self.cal_dir, "tha_fgmcal.txt"), CAL)
        d = self.daemon()
        pub = ft.Publisher(self.ctx, d.inp)
        for i in range(50):
            pub.send(ft.raw_frame("thx", i, T0))  # unknown probe
        d.wait_counter("reject_unknown_probe", 50, timeout=10)
        time.sleep(0.3)
        self.assertEqual(d.text().count("input rejected (unknown_probe)"), 1)
        time.sleep(5.2)
        pub.send(ft.raw_frame("thx", 99, T0))
        d.wait_counter("reject_unknown_probe", 51, timeout=10)
        time.sleep(0.3)
        text = d.text()
        self.assertEqual(text.count("input rejected (unknown_probe)"), 2)
        self.assertIn("(49 more like this suppressed)", text)

    def test_output_nodrop_false_never_waits_for_a_stalled_subscriber(self):
        ft.write_cal(os.path.join(self.cal_dir, "tha_fgmcal.txt"), CAL)
        for nodrop in ("false", "true"):
            cfg = os.path.join(self.tmp, f"nodrop_{nodrop}.toml")
            with open(cfg, "w") as fh:
                fh.write(f"[output]\nnodrop = {nodrop}\nhwm = 10\n")
            d = self.daemon("--config", cfg, name=f"nodrop_{nodrop}")
            slow = self.ctx.socket(zmq.SUB)  # subscribed, never reading
            slow.setsockopt(zmq.RCVHWM, 5)
            slow.setsockopt(zmq.RCVBUF, 4096)
            slow.setsockopt(zmq.SUBSCRIBE, b"")
            slow.connect(d.out)
            time.sleep(0.3)
            pub = ft.Publisher(self.ctx, d.inp)
            n = 400 if nodrop == "false" else 60
            for i in range(n):
                pub.send(ft.raw_frame("tha", i, T0 + i, n=2000, rate=128.0, datatype=1))
            if nodrop == "false":
                # ZeroMQ drops what the subscriber cannot take; the daemon never waits
                c = d.wait_counter("frames_out", n, timeout=30)
                self.assertEqual((c["frames_in"], c["output_waits"], c["dropped_newest"], c["dropped_oldest"]),
                                 (n, 0, 0, 0))
                got = 0
                while slow.poll(300):
                    slow.recv_multipart()
                    got += 1
                self.assertLess(got, n / 2, "the stalled subscriber got nearly everything: nothing was dropped")
            else:
                # the control: with nodrop the same subscriber holds the daemon back
                c = d.wait_counter("output_waits", 1, timeout=10)
                time.sleep(1.0)
                self.assertLess(d.counters()["frames_out"], n)
            slow.close(linger=0)
            pub.close()
            d.stop(timeout=30)

    def test_healthz_stays_ok_while_a_subscriber_back_pressures(self):
        import re
        import urllib.error
        import urllib.request
        ft.write_cal(os.path.join(self.cal_dir, "tha_fgmcal.txt"), CAL)
        cfg = os.path.join(self.tmp, "hwm1.toml")
        with open(cfg, "w") as fh:
            fh.write("[output]\nhwm = 1\n")
        d = self.daemon("--config", cfg, "--metrics", "127.0.0.1:0")
        port = None
        for _ in range(50):
            m = re.search(r"metrics on http://127\.0\.0\.1:(\d+)/metrics", d.text())
            if m:
                port = int(m.group(1))
                break
            time.sleep(0.1)
        self.assertIsNotNone(port)
        slow = self.ctx.socket(zmq.SUB)  # subscribed, never reading: the worker waits (nodrop)
        slow.setsockopt(zmq.RCVHWM, 1)
        slow.setsockopt(zmq.RCVBUF, 4096)
        slow.setsockopt(zmq.SUBSCRIBE, b"")
        slow.connect(d.out)
        time.sleep(0.3)
        pub = ft.Publisher(self.ctx, d.inp)
        for i in range(40):
            pub.send(ft.raw_frame("tha", i, T0 + i, n=2000, rate=128.0, datatype=1))
        d.wait_counter("output_waits", 1, timeout=10)

        def healthz():
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/healthz", timeout=5) as r:
                    return r.status, r.read()
            except urllib.error.HTTPError as e:
                return e.code, e.read()

        # /healthz notes the heartbeat at each call; a worker whose heartbeat
        # stood still for 2 s between two calls is reported wedged.
        self.assertEqual(healthz(), (200, b"ok\n"))
        time.sleep(3.0)
        self.assertGreater(d.counters()["output_waits"], 1000)
        self.assertEqual(healthz(), (200, b"ok\n"))
        slow.close(linger=0)
        pub.close()

    def test_frames_spanning_a_reload_use_one_cal_version_each(self):
        path = os.path.join(self.cal_dir, "tha_fgmcal.txt")

        def cal(v):  # version v of the file: Ocal = (10 v, 0, 0), so bx = -10 v for zero counts
            ft.write_cal(path, [("2020-01-01T00:00:00Z", (10.0 * v, 0, 0), None, 3.0, "")])

        cal(1)
        d = self.daemon("--stats-interval", "0.1")
        sub = ft.Subscriber(self.ctx, d.out)
        pub = ft.Publisher(self.ctx, d.inp)
        zero = [(0, 0, 0)] * 4000
        frame = ft.raw_frame("tha", 0, T0, rate=128.0, datatype=1, counts=zero).SerializeToString()
        stop = threading.Event()
        sent = [0]

        def feed():
            while not stop.is_set():
                pub.send(frame)
                sent[0] += 1
                time.sleep(0.002)

        th = threading.Thread(target=feed)
        th.start()
        try:
            for v in range(2, 7):
                time.sleep(0.15)
                cal(v)
                d.wait_counter("reloads_ok", v - 1, timeout=5)
            time.sleep(0.15)
        finally:
            stop.set()
            th.join()
        got = sub.drain(quiet=1.0)
        self.assertEqual(len(got), sent[0])
        versions = set()
        for _, f in got:
            v = f.cal_version
            versions.add(v)
            self.assertEqual(len(f.bx), 4000)
            bad = [x for x in f.bx if x != -10.0 * v]
            self.assertEqual(bad, [], f"a frame of version {v} has samples of another version")
        self.assertGreaterEqual(len(versions), 4, versions)
        pub.close()
        sub.close()


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1] + sys.argv[1:])
