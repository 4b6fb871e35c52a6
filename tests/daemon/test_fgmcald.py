#!/usr/bin/python3
"""End-to-end tests of fgmcald: real daemon process, real ZeroMQ sockets
(ipc:// in a temp dir), real files, and the offline `fgmcal apply` as oracle.

usage: FGMCAL_BUILD=build/release test_fgmcald.py
"""
import math
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
import unittest

sys.path.insert(0, os.path.dirname(__file__))
import fgmtest as ft  # noqa: E402
import zmq  # noqa: E402

T0 = 1704067200.0  # 2024-01-01T00:00:00Z

MIXED_CAL = [
    ("2024-01-01T00:00:00.000Z", (3.61, 11.0, 5.35),
     [0.08291, -0.0032, -0.99635, -0.00041, -1, 0.00116, -0.99654, -0.00292, -0.08448], 3.02, "0.5 0.2"),
    ("2024-01-01T00:00:30.125Z", (-1.5, 2.5, -3.25),
     [-0.0821, 0.0041, -0.9961, 0.0012, -0.9999, -0.0021, -0.9962, -0.0031, 0.0849], 2.97, "0.75 -0.6"),
    ("2024-01-01T00:01:10Z", (0.1, 0.2, 0.3), [0.01, 0.02, -1.001, 0.003, -0.998, 0.004, -1.002, 0.005, -0.006],
     3.1, "1.25 0.9"),
]


def header_bytes(filt, mode, rng, rate_code):
    b = bytearray(16)
    b[0], b[1] = 0x04, 0x60
    b[13] = (filt << 6) | (mode << 2)
    b[14] = (rng << 4) | rng
    b[15] = (rng << 4) | rate_code
    return bytes(b)


class DaemonTest(ft.DaemonTestCase):
    # ------------------------------------------------------------------
    def test_output_equals_offline_apply_bit_for_bit(self):
        ft.write_cal(os.path.join(self.cal_dir, "the_fgmcal.txt"), MIXED_CAL)
        d = self.daemon()
        sub = ft.Subscriber(self.ctx, d.out)
        pub = ft.Publisher(self.ctx, d.inp)
        rng = random.Random(5)
        frames, t = [], T0 - 4.0
        rows = []
        sent = {}  # sequence -> (t0, rate, n, mode, filter, data type) as the daemon must read them
        for seq in range(120):
            kind = rng.choice(["fgl", "fgl", "fgh", "fge", "hdr"])
            mode = rng.choice([0, 0, 0, 1])
            filt = rng.choice([0, 2, 2, 3])
            rg = rng.choice([6, 7, 8, 9])
            spin = rng.choice([0.0, 0.0, 2.95])
            n = rng.choice([1, 7, 64, 200])
            counts = [tuple(rng.randint(-8_000_000, 8_000_000) for _ in range(3)) for _ in range(n)]
            if kind == "hdr":  # header fields win over the frame's
                code = rng.choice([0, 1, 2, 3, 4])
                rate = 2.0 ** (2 + code)
                f = ft.raw_frame("the", seq, t, 0.0, datatype=0, rng=3, mode=0, filt=0, spin=spin, counts=counts,
                                 header=header_bytes(filt, mode, rg, code))
                typ = "fgl"
            else:
                typ = kind
                rate = {"fgl": rng.choice([4.0, 8.0, 16.0, 32.0, 64.0]), "fgh": 128.0, "fge": 8.0}[kind]
                f = ft.raw_frame("the", seq, t, rate if kind == "fgl" else 0.0, datatype=["fgl", "fgh", "fge"].index(kind),
                                 rng=rg, mode=mode, filt=filt, spin=spin, counts=counts)
            frames.append(f)
            eff_filt = 0 if typ == "fge" else filt
            sent[seq] = (t, rate, n, mode, eff_filt, typ)
            for i, c in enumerate(counts):
                rows.append(f"{t + i / rate!r},{c[0]},{c[1]},{c[2]},{typ},{rate!r},{rg},{mode},{eff_filt},"
                            f"{'' if spin == 0 else repr(spin)}\n")
            t += n / rate + rng.choice([0.0, 0.5])
        for f in frames:
            pub.send(f, topic="the")
        got = sub.recv(len(frames))
        self.assertEqual(len(got), len(frames))
        offline = ft.apply_offline(self.tmp, os.path.join(self.cal_dir, "the_fgmcal.txt"), rows)
        live = []
        for topic, f in got:
            self.assertEqual(topic, "the")
            for i in range(len(f.bx)):
                live.append((f.start_time + i / f.sample_rate, f.bx[i], f.by[i], f.bz[i]))
        self.assertEqual(len(live), len(offline))
        nan = 0
        for (tt, x, y, z), o in zip(live, offline):
            self.assertEqual(tt, float(o[0]))
            for a, b in ((x, o[1]), (y, o[2]), (z, o[3])):
                if b == "nan":
                    self.assertTrue(math.isnan(a))
                    nan += 1
                else:
                    self.assertEqual(a, float(b))  # bit-identical
        self.assertGreater(nan, 0)
        self.assertEqual({f.sequence for _, f in got}, set(range(120)))
        self.assertEqual({f.cal_file for _, f in got}, {"the_fgmcal.txt"})
        self.assertTrue(any(f.records_used > 1 for _, f in got), "no frame spanned a record change")
        # Each frame's metadata from the test's own reading of MIXED_CAL and of
        # README's flag rules (seed profile: Mfilter for header filter 2 below
        # 128 Hz and not FGE; every record here has a Bz drift term).
        rec_t = [T0, T0 + 30.125, T0 + 70.0]

        def in_force(tt):
            return max([k for k, r in enumerate(rec_t) if r <= tt], default=0)

        kinds = set()
        for _, f in got:
            t0, rate, n, mode, filt, typ = sent[f.sequence]
            flags = 4 if t0 < rec_t[0] else 0
            if mode != 0:
                flags |= 1
                used = 1
            else:
                used = len({in_force(t0 + i / rate) for i in range(n)})
                flags |= 16 | (8 if used > 1 else 0)
                if filt == 2 and rate < 128 and typ != "fge":
                    flags |= 2
            self.assertEqual((f.flags, f.cal_time, f.records_used), (flags, rec_t[in_force(t0)], used),
                             f"frame {f.sequence}")
            kinds.add(flags)
        self.assertTrue({1, 2 | 16, 16, 4 | 16} <= {k & ~8 for k in kinds}, kinds)
        self.assertEqual(d.stop(), 0)

    def test_topic_filtering_per_probe(self):
        for p in ("tha", "thb"):
            ft.write_cal(os.path.join(self.cal_dir, f"{p}_fgmcal.txt"), [("2020-01-01T00:00:00Z", (0, 0, 0), None, 3.0, "")])
        d = self.daemon()
        only_b = ft.Subscriber(self.ctx, d.out, b"thb")
        everything = ft.Subscriber(self.ctx, d.out)
        pub = ft.Publisher(self.ctx, d.inp)
        for i in range(10):
            pub.send(ft.raw_frame("tha", i, T0 + i * 4))
            pub.send(ft.raw_frame("thb", i, T0 + i * 4))
        b = only_b.recv(10)
        self.assertEqual([t for t, _ in b], ["thb"] * 10)
        self.assertEqual([f.probe for _, f in b], ["thb"] * 10)
        self.assertEqual(len(everything.recv(20)), 20)
        self.assertEqual(only_b.recv(1, timeout=0.5), [])

    def test_hot_reload(self):
        path = os.path.join(self.cal_dir, "tha_fgmcal.txt")
        ft.write_cal(path, [("2020-01-01T00:00:00Z", (0, 0, 0), None, 3.0, "")])
        d = self.daemon("--stats-interval", "0.1")
        sub = ft.Subscriber(self.ctx, d.out)
        pub = ft.Publisher(self.ctx, d.inp)
        frame = ft.raw_frame("tha", 0, T0, counts=[(0, 0, 0)])
        pub.send(frame)
        (_, f1), = sub.recv(1)
        self.assertEqual((f1.bx[0], f1.cal_version), (0.0, 1))
        # New content: Ocal = (100, 0, 0) -> bx = -100.
        ft.write_cal(path, [("2020-01-01T00:00:00Z", (100, 0, 0), None, 3.0, "")])
        t_change = time.time()
        c = d.wait_counter("reloads_ok", 1, timeout=5)
        self.assertLess(time.time() - t_change, 1.0, "reload took more than 1 s")
        pub.send(ft.raw_frame("tha", 1, T0, counts=[(0, 0, 0)]))
        (_, f2), = sub.recv(1)
        self.assertEqual((f2.bx[0], f2.cal_version), (-100.0, 2))
        # Broken (not a number), empty, half-written and deleted files keep version 2.
        failed = c["reloads_failed"]
        for content in ("2021-01-01T00:00:00Z 1 2 x 0 0 -1 0 -1 0 -1 0 0 3\n", "",
                        "2021-01-01T00:00:00Z 1 2 3 0 0 -1 0 -1 0"):
            with open(path, "w") as fh:
                fh.write(content)
            failed += 1
            d.wait_counter("reloads_failed", failed, timeout=5)
            pub.send(ft.raw_frame("tha", 2, T0, counts=[(0, 0, 0)]))
            (_, f3), = sub.recv(1)
            self.assertEqual((f3.bx[0], f3.cal_version), (-100.0, 2), content)
        os.remove(path)
        d.wait_counter("reloads_failed", failed + 1, timeout=5)
        pub.send(ft.raw_frame("tha", 3, T0, counts=[(0, 0, 0)]))
        (_, f4), = sub.recv(1)
        self.assertEqual(f4.cal_version, 2)
        # Replaced by rename: picked up.
        ft.write_cal(path, [("2020-01-01T00:00:00Z", (7, 0, 0), None, 3.0, "")])
        d.wait_counter("reloads_ok", 2, timeout=5)
        pub.send(ft.raw_frame("tha", 4, T0, counts=[(0, 0, 0)]))
        (_, f5), = sub.recv(1)
        self.assertEqual((f5.bx[0], f5.cal_version), (-7.0, 3))
        # A new probe's file appears: its frames go from rejected to calibrated.
        pub.send(ft.raw_frame("thc", 0, T0, counts=[(0, 0, 0)]))
        d.wait_counter("reject_no_cal", 1, timeout=5)
        ft.write_cal(os.path.join(self.cal_dir, "thc_fgmcal.txt"), [("2020-01-01T00:00:00Z", (0, 5, 0), None, 3.0, "")])
        d.wait_counter("thc_cal_version", 1, timeout=5)
        pub.send(ft.raw_frame("thc", 1, T0, counts=[(0, 0, 0)]))
        (_, f6), = sub.recv(1)
        self.assertEqual((f6.probe, f6.by[0]), ("thc", -5.0))
        self.assertIn("keeping version 2 in service", d.text())
        self.assertIn("deleted", d.text())

    def test_a_cal_file_written_slowly_in_place_is_taken_only_once_complete(self):
        # Each state a slow writer passes through is a valid cal file (whole lines), so only the
        # stability window (calibration.reload_poll_ms, here 600 ms) keeps it from being taken: each
        # state stands for 400 ms, longer than the 300 ms between polls while a change is pending.
        path = os.path.join(self.cal_dir, "tha_fgmcal.txt")
        rec = "2020-01-0{}T00:00:00Z {} 0 0 0 0 -1 0 -1 0 -1 0 0 3.0\n"
        ft.write_cal(path, [("2020-01-01T00:00:00Z", (0, 0, 0), None, 3.0, "")])
        with open(os.path.join(self.cal_dir, "thb_fgmcal.txt"), "w") as fh:
            fh.write("not a cal file\n")
        cfg = os.path.join(self.tmp, "slow.toml")
        with open(cfg, "w") as f:
            f.write("[calibration]\nreload_poll_ms = 600\n")
        d = self.daemon("--config", cfg, "--stats-interval", "0.1")
        with open(path, "w") as fh:  # in place: truncated, then a line every 400 ms
            for k in range(1, 6):
                fh.write(rec.format(k, 10 * k))
                fh.flush()
                time.sleep(0.4)
        c = d.wait_counter("reloads_ok", 1, timeout=5)
        time.sleep(1.5)
        c = d.counters()
        self.assertEqual((c["reloads_ok"], c["reloads_failed"], c["tha_cal_version"]), (1, 0, 2), d.text()[-2000:])
        self.assertIn("version 2 in service, 5 records", d.text())
        # A bad file at start-up is logged, not a reload (docs/CONFIG.md "Reload").
        self.assertEqual(c["thb_reloads_failed"], 0)
        self.assertIn("thb_fgmcal.txt", d.text())

    def test_bad_input_is_counted_and_good_frames_flow(self):
        ft.write_cal(os.path.join(self.cal_dir, "tha_fgmcal.txt"), [("2020-01-01T00:00:00Z", (0, 0, 0), None, 3.0, "")])
        d = self.daemon("--max-samples", "1000")
        sub = ft.Subscriber(self.ctx, d.out)
        pub = ft.Publisher(self.ctx, d.inp)
        good = lambda s: ft.raw_frame("tha", s, T0 + s)
        bad = {
            "malformed": b"\xff\xff\xff not a protobuf",
            "unknown_probe": ft.raw_frame("thz", 0, T0),
            "no_cal": ft.raw_frame("thd", 0, T0),
            "length_mismatch": ft.raw_frame("tha", 0, T0, counts=[]),
            "empty": ft.raw_frame("tha", 0, T0, counts=[]),
            "bad_time": ft.raw_frame("tha", 0, float("nan")),
            "bad_rate": ft.raw_frame("tha", 0, T0, rate=-4.0),
            "bad_header": ft.raw_frame("tha", 0, T0, header=b"\x01\x02\x03"),
            "bad_field": ft.raw_frame("tha", 0, T0, rng=16),
            "oversized": ft.raw_frame("tha", 0, T0, n=1001),
        }
        bad["length_mismatch"].b1.extend([1, 2])
        bad["length_mismatch"].b2.extend([1])
        bad["length_mismatch"].b3.extend([1, 2])
        bad["bad_rate_fgl"] = ft.raw_frame("tha", 0, T0, rate=0.0)
        seq = 0
        for kind, payload in bad.items():
            pub.send(good(seq), topic="tha")
            seq += 1
            pub.send(payload)
        pub.send(good(seq), topic="tha", parts=[b"tha", good(seq).SerializeToString(), b"extra"])
        pub.send(good(seq))
        seq += 1
        got = sub.recv(seq)
        self.assertEqual(sorted(f.sequence for _, f in got), list(range(seq)))
        c = d.wait_counter("rejected", len(bad) + 1)
        for kind in ("malformed", "unknown_probe", "no_cal", "length_mismatch", "empty", "bad_time", "bad_header",
                     "bad_field", "oversized"):
            self.assertEqual(c["reject_" + kind], 1, kind)
        self.assertEqual(c["reject_bad_rate"], 2)
        self.assertEqual(c["reject_too_many_parts"], 1)
        self.assertEqual(c["frames_out"], seq)
        self.assertIn("input rejected (malformed)", d.text())
        # Above ZMQ_MAXMSGSIZE (twice the largest valid frame) libzmq drops the sending
        # peer; the daemon counts it, the publisher reconnects, later frames flow.
        huge = ft.raw_frame("tha", 999, T0, n=20000).SerializeToString()
        pub.s.send_multipart([b"tha", huge])
        c = d.wait_counter("peer_disconnects", 1)
        time.sleep(0.5)
        pub.send(good(seq), topic="tha")
        self.assertEqual([f.sequence for _, f in sub.recv(1)], [seq])
        self.assertIn("input peer disconnected", d.text())
        self.assertEqual(d.stop(), 0)
        # The README's identities, with every frame rejected in one place (the receiver).
        c = d.counters()
        self.assertEqual(c["messages_in"], c["frames_in"] + c["rejected"] + c["dropped_newest"], c)
        self.assertEqual(c["frames_in"], c["frames_out"] + c["dropped_oldest"], c)

    def test_block_loses_nothing_under_a_burst_far_larger_than_the_ring(self):
        ft.write_cal(os.path.join(self.cal_dir, "tha_fgmcal.txt"), [("2020-01-01T00:00:00Z", (0, 0, 0), None, 3.0, "")])
        d = self.daemon("--ring-slots", "4", "--policy", "block")
        sub = ft.Subscriber(self.ctx, d.out)
        pub = ft.Publisher(self.ctx, d.inp, hwm=10)
        n = 3000
        for i in range(n):
            pub.send(ft.raw_frame("tha", i, T0 + i * 256 / 128.0, rate=128.0, n=256, datatype=1))
        got = sub.recv(n, timeout=60)
        self.assertEqual([f.sequence for _, f in got], list(range(n)))
        c = d.wait_counter("frames_out", n)
        self.assertEqual(c["dropped_oldest"] + c["dropped_newest"], 0)
        self.assertEqual(c["tha_seq_gaps"], 0)
        self.assertEqual(d.stop(), 0)

    def test_sigterm_under_load_publishes_everything_received(self):
        ft.write_cal(os.path.join(self.cal_dir, "tha_fgmcal.txt"), [("2020-01-01T00:00:00Z", (0, 0, 0), None, 3.0, "")])
        d = self.daemon("--ring-slots", "256")
        sub = ft.Subscriber(self.ctx, d.out)
        sim = subprocess.Popen([ft.binary("fgm-sim"), "--output", f"ipc://{self.tmp}/sim", "--cal-dir", self.cal_dir,
                                "--max", "--frames", "100000", "--samples-per-frame", "512", "--quiet",
                                "--wait-subscribers", "10"], stderr=subprocess.DEVNULL)
        # Both the simulator and this test's daemon bind, so relay the simulator's frames
        # into the daemon's input from here, then SIGTERM the daemon while the relay runs.
        relay_in = self.ctx.socket(zmq.SUB)
        relay_in.setsockopt(zmq.SUBSCRIBE, b"")
        relay_in.connect(f"ipc://{self.tmp}/sim")
        relay_out = ft.Publisher(self.ctx, d.inp, hwm=100)
        deadline = time.time() + 1.5
        forwarded = 0
        while time.time() < deadline:
            if relay_in.poll(100):
                relay_out.send(relay_in.recv_multipart()[-1], topic="tha")
                forwarded += 1
        d.proc.send_signal(signal.SIGTERM)  # under load
        for _ in range(200):  # keep the load on while it stops
            if relay_in.poll(10):
                try:
                    relay_out.s.send_multipart([b"tha", relay_in.recv_multipart()[-1]], flags=zmq.NOBLOCK)
                except zmq.Again:
                    pass
        self.assertEqual(d.proc.wait(30), 0)
        sim.kill()
        sim.wait()
        c = d.counters()
        got = sub.drain(quiet=1.0)
        self.assertGreater(c["frames_in"], 50)
        self.assertEqual(c["frames_out"], c["frames_in"])
        self.assertEqual(len(got), c["frames_in"])
        self.assertIn("stopped cleanly", d.text())
        relay_in.close()
        relay_out.close()

    def test_drop_policies_count_exactly(self):
        ft.write_cal(os.path.join(self.cal_dir, "tha_fgmcal.txt"), [("2020-01-01T00:00:00Z", (0, 0, 0), None, 3.0, "")])
        # output.hwm = 1: the worker blocks on the stalled subscriber after a few
        # frames and stays blocked, so the end of the feed meets a full ring.
        cfg = os.path.join(self.tmp, "hwm1.toml")
        with open(cfg, "w") as fh:
            fh.write("[output]\nhwm = 1\n")
        for policy in ("drop-newest", "drop-oldest"):
            d = self.daemon("--config", cfg, "--ring-slots", "2", "--policy", policy, name=policy)
            # A subscriber that does not read: the output (nodrop) fills, the worker waits, the ring fills.
            slow = self.ctx.socket(zmq.SUB)
            slow.setsockopt(zmq.RCVHWM, 5)
            slow.setsockopt(zmq.RCVBUF, 4096)
            slow.setsockopt(zmq.SUBSCRIBE, b"")
            slow.connect(d.out)
            time.sleep(0.3)
            pub = ft.Publisher(self.ctx, d.inp)
            n = 400
            for i in range(n):
                pub.send(ft.raw_frame("tha", i, T0 + i, n=2000, rate=128.0, datatype=1))
            c = d.wait_counter("messages_in", n, timeout=30)
            dropped = c["dropped_newest"] + c["dropped_oldest"]
            self.assertGreater(dropped, 0, policy)
            # Now read everything that is left, then stop.
            got = []
            deadline = time.time() + 30
            while time.time() < deadline:
                c = d.counters()
                if slow.poll(200):
                    got.append(slow.recv_multipart())
                elif c["frames_out"] + c["dropped_oldest"] == c["frames_in"] and len(got) == c["frames_out"]:
                    break
            self.assertEqual(d.stop(), 0)
            c = d.counters()
            self.assertEqual(c["messages_in"], c["frames_in"] + c["dropped_newest"], policy)
            self.assertEqual(c["frames_in"], c["frames_out"] + c["dropped_oldest"], policy)
            self.assertEqual(len(got), c["frames_out"], policy)
            # Which frames each policy keeps: the whole feed arrived while the
            # output stayed stalled, so the last frames met a full ring.
            seqs = [ft.fgm_pb2.SslFrame.FromString(m[-1]).sequence for m in got]
            self.assertEqual(seqs, sorted(seqs), policy)
            if policy == "drop-newest":
                self.assertEqual(c["dropped_oldest"], 0)
                # the early frames went out; the newest were the ones dropped
                self.assertLess(seqs[-1], n // 4, policy)
            else:
                self.assertEqual(c["dropped_newest"], 0)
                # the newest frames always go out (the ring's last two); older ones made room
                self.assertEqual(seqs[-2:], [n - 2, n - 1], policy)
            # The same drops by probe (only tha sent).
            for key in ("dropped_newest", "dropped_oldest"):
                self.assertEqual(c[f"tha_{key}"], c[key], policy)
                self.assertEqual(c[f"thb_{key}"], 0, policy)
            slow.close()
            pub.close()

    def test_an_oversized_message_does_not_kill_a_connecting_input(self):
        ft.write_cal(os.path.join(self.cal_dir, "tha_fgmcal.txt"), [("2020-01-01T00:00:00Z", (0, 0, 0), None, 3.0, "")])
        ep = f"ipc://{self.tmp}/upstream"
        up = self.ctx.socket(zmq.PUB)  # the upstream binds; the daemon connects (the default mode)
        up.setsockopt(zmq.XPUB_NODROP, 1)
        up.bind(ep)
        d = self.daemon(inp=ep, bind_input=False, name="conn")
        sub = ft.Subscriber(self.ctx, d.out)
        time.sleep(0.5)
        up.send_multipart([b"tha", ft.raw_frame("tha", 1, T0).SerializeToString()])
        self.assertEqual([f.sequence for _, f in sub.recv(1)], [1])
        up.send_multipart([b"tha", ft.raw_frame("tha", 2, T0, n=40000).SerializeToString()])  # > ZMQ_MAXMSGSIZE
        d.wait_counter("peer_disconnects", 1)
        t0 = time.time()
        got = []
        seq = 3
        while not got and time.time() - t0 < 5:  # good frames, until one comes through
            up.send_multipart([b"tha", ft.raw_frame("tha", seq, T0).SerializeToString()])
            seq += 1
            got = sub.recv(1, timeout=0.1)
        self.assertTrue(got, "the input never recovered")
        self.assertLess(time.time() - t0, 1.5, "recovered within about 1 s")
        c = d.wait_counter("input_reconnects", 1)
        self.assertGreaterEqual(c["peer_disconnects"], 1)
        up.close()
        self.assertEqual(d.stop(), 0)

    def test_sigterm_with_a_stalled_subscriber_and_an_endless_feed_is_bounded(self):
        ft.write_cal(os.path.join(self.cal_dir, "tha_fgmcal.txt"), [("2020-01-01T00:00:00Z", (0, 0, 0), None, 3.0, "")])
        cfg = os.path.join(self.tmp, "shutdown.toml")
        with open(cfg, "w") as f:
            f.write("[shutdown]\ntimeout_s = 2\n[output]\nhwm = 1\n")  # a tiny output queue: stalls at once
        d = self.daemon("--config", cfg, "--ring-slots", "64")
        stalled = self.ctx.socket(zmq.SUB)  # subscribes, never reads
        stalled.setsockopt(zmq.RCVHWM, 1)
        stalled.setsockopt(zmq.RCVBUF, 4096)
        stalled.setsockopt(zmq.SUBSCRIBE, b"")
        stalled.connect(d.out)
        time.sleep(0.3)
        pub = ft.Publisher(self.ctx, d.inp, hwm=10)
        frame = ft.raw_frame("tha", 0, T0, n=2000, rate=128.0, datatype=1)
        stop_at = None
        seq = 0
        started = time.time()
        while True:  # a feed that does not stop, also after SIGTERM
            frame.sequence = seq
            try:
                pub.s.send_multipart([b"tha", frame.SerializeToString()], flags=zmq.NOBLOCK)
                seq += 1
            except zmq.Again:
                time.sleep(0.001)
            if stop_at is None:
                c = d.counters()
                # Stop once the stall has reached the daemon: the worker waits on the output
                # and the ring is full (under TSan a slow worker alone can fill the ring).
                if c.get("output_waits", 0) > 0 and c.get("ring_full_waits", 0) > 0:
                    d.proc.send_signal(signal.SIGTERM)
                    stop_at = time.time()
                elif time.time() - started > 60:
                    self.fail(f"the stall never reached the daemon: {c}")
            if stop_at is not None and (d.proc.poll() is not None or time.time() - stop_at > 15):
                break
        took = time.time() - stop_at
        self.assertEqual(d.proc.wait(5), 0, d.text()[-6000:])
        self.assertLess(took, 2.0 + 1.0, "exit within shutdown.timeout_s (+1 s for process teardown)")
        c = d.counters()
        self.assertGreater(c["shutdown_undelivered"], 0, c)
        self.assertEqual(c["frames_in"], c["frames_out"] + c["dropped_oldest"] + c["shutdown_undelivered"], c)
        self.assertIn("could not be delivered within shutdown.timeout_s", d.text())
        stalled.close()
        pub.close()

    def test_sequence_gaps_are_counted(self):
        ft.write_cal(os.path.join(self.cal_dir, "tha_fgmcal.txt"), [("2020-01-01T00:00:00Z", (0, 0, 0), None, 3.0, "")])
        d = self.daemon()
        sub = ft.Subscriber(self.ctx, d.out)
        pub = ft.Publisher(self.ctx, d.inp)
        for s in (0, 1, 2, 5, 6, 10, 3):
            pub.send(ft.raw_frame("tha", s, T0))
        sub.recv(7)
        c = d.wait_counter("frames_out", 7)
        self.assertEqual(c["tha_seq_gaps"], 2 + 3)
        self.assertEqual(c["tha_seq_gap_events"], 2)
        self.assertEqual(c["tha_seq_resets"], 1)
        # A rejected frame must not move the sequence state: 99999 (empty, rejected) between
        # 11 and 12 gives no gap and no reset (it gave 99989 and a reset before).
        pub.send(ft.raw_frame("tha", 11, T0))
        pub.send(ft.raw_frame("tha", 99999, T0, counts=[]))
        pub.send(ft.raw_frame("tha", 12, T0))
        sub.recv(2)
        c = d.wait_counter("frames_out", 9)
        self.assertEqual(c["reject_empty"], 1)
        self.assertEqual(c["tha_seq_gaps"], 2 + 3 + 7)  # 3 -> 11 skips 4..10 (7 frames)
        self.assertEqual(c["tha_seq_gap_events"], 3)
        self.assertEqual(c["tha_seq_resets"], 1)


class DaemonStartup(unittest.TestCase):
    CTEST_ENTRY = "class"  # quick start-up cases: one CTest entry

    def run_daemon(self, *args):
        return subprocess.run([ft.binary("fgmcald"), *args], capture_output=True, text=True, timeout=20)

    def test_bad_flags_and_configs_fail_clearly(self):
        with tempfile.TemporaryDirectory() as tmp:
            p = self.run_daemon("--policy", "sometimes")
            self.assertNotEqual(p.returncode, 0)
            self.assertIn("--policy", p.stderr)
            cfg = os.path.join(tmp, "bad.toml")
            with open(cfg, "w") as f:
                f.write("[ring]\nslots = 0\n")
            p = self.run_daemon("--config", cfg)
            self.assertEqual(p.returncode, 2)
            self.assertIn("bad.toml: ring.slots = 0 is outside 1..65536", p.stderr)
            with open(cfg, "w") as f:
                f.write("[ring]\nslotz = 4\n")
            p = self.run_daemon("--config", cfg)
            self.assertEqual(p.returncode, 2)
            self.assertIn("unknown key 'ring.slotz'", p.stderr)
            with open(cfg, "w") as f:
                f.write("[ring\n")
            p = self.run_daemon("--config", cfg)
            self.assertEqual(p.returncode, 2)
            self.assertIn("bad.toml:1:", p.stderr)
            p = self.run_daemon("--input", "udp://1.2.3.4:5")
            self.assertEqual(p.returncode, 2)
            self.assertIn("input.endpoint 'udp://1.2.3.4:5'", p.stderr)
            p = self.run_daemon("--output", "tcp://127.0.0.1:notaport", "--cal-dir", tmp)
            self.assertEqual(p.returncode, 1)
            self.assertIn("output endpoint 'tcp://127.0.0.1:notaport'", p.stderr)

    def test_default_config_is_printed_and_valid(self):
        p = self.run_daemon("--print-default-config")
        self.assertEqual(p.returncode, 0)
        self.assertIn('policy = "block"', p.stdout)
        self.assertIn('endpoint = "tcp://127.0.0.1:7600"', p.stdout)


if __name__ == "__main__":
    import warnings
    warnings.simplefilter("ignore", ResourceWarning)  # sockets are reclaimed by ctx.destroy()
    unittest.main(argv=[sys.argv[0], "-v", *sys.argv[1:]], warnings="ignore")
