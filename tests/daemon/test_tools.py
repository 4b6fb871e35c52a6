"""The recording and subscriber tools' options the README promises (issue 14
item 6): fgm-record --probe/--count/--duration/--bind, fgm-replay --from/--to/
--probe/--loop, fgm-sub --csv. Real processes and sockets; recordings read
with the test's own reader of the documented format.
"""
import datetime
import os
import subprocess
import sys
import time
import unittest

sys.path.insert(0, os.path.dirname(__file__))
import fgmtest as ft  # noqa: E402
import zmq  # noqa: E402
from test_replay import read_recording  # noqa: E402

T0 = 1704067200.0  # 2024-01-01T00:00:00Z


def iso(t):
    return datetime.datetime.fromtimestamp(t, datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%S.%fZ")


class ToolsTest(ft.DaemonTestCase):
    def xpub(self, name):
        s = self.ctx.socket(zmq.XPUB)
        s.setsockopt(zmq.SNDHWM, 100000)
        s.setsockopt(zmq.XPUB_NODROP, 1)
        ep = f"ipc://{self.tmp}/{name}"
        s.bind(ep)
        return s, ep

    def record(self, *args, frames=(), wait_sub=True):
        """Runs fgm-record against a fresh publisher sending `frames` (topic, RawFrame)."""
        pub, ep = self.xpub(f"rec{len(self.procs)}")
        out = os.path.join(self.tmp, f"rec{len(self.procs)}.fgmrec")
        p = self.track(subprocess.Popen([ft.binary("fgm-record"), "--input", ep, "--out", out, *args],
                                        stderr=subprocess.PIPE, text=True))
        if wait_sub:
            self.assertTrue(pub.poll(10000), "fgm-record never subscribed")
            while pub.poll(200):
                pub.recv()
        for topic, f in frames:
            pub.send_multipart([topic.encode(), f.SerializeToString()])
        return p, out, pub

    def test_record_probe_and_count(self):
        frames = []
        for k in range(20):
            for probe in ("tha", "thb"):
                frames.append((probe, ft.raw_frame(probe, k, T0 + 4 * k)))
        p, out, pub = self.record("--probe", "tha", "--count", "10", frames=frames)
        self.assertEqual(p.wait(20), 0, p.stderr.read())
        kind, got, torn = read_recording(out)
        self.assertEqual((kind, len(got), torn), (1, 10, False))
        self.assertEqual([t for _, t, _ in got], ["tha"] * 10)
        seqs = [ft.fgm_pb2.RawFrame.FromString(pl).sequence for _, _, pl in got]
        self.assertEqual(seqs, list(range(10)))
        pub.close(linger=0)

    def test_record_bind_takes_connecting_publishers(self):
        ep = f"ipc://{self.tmp}/bound"
        out = os.path.join(self.tmp, "bound.fgmrec")
        p = self.track(subprocess.Popen([ft.binary("fgm-record"), "--input", ep, "--bind", "--out", out,
                                         "--count", "6"], stderr=subprocess.PIPE, text=True))
        pubs = []
        for name in ("tha", "thb"):  # two sources connect to the one bound recorder
            s = self.ctx.socket(zmq.PUB)
            s.connect(ep)
            pubs.append((name, s))
        seq = {"tha": 0, "thb": 0}
        deadline = time.time() + 15
        # PUB drops until the connection and subscription are in: send until the recorder has its count.
        while p.poll() is None and time.time() < deadline:
            for name, s in pubs:
                s.send_multipart([name.encode(), ft.raw_frame(name, seq[name], T0 + seq[name]).SerializeToString()])
                seq[name] += 1
            time.sleep(0.05)
        self.assertEqual(p.wait(5), 0, p.stderr.read())
        kind, got, torn = read_recording(out)
        self.assertEqual((kind, len(got), torn), (1, 6, False))
        self.assertEqual({t for _, t, _ in got}, {"tha", "thb"})
        for name in ("tha", "thb"):  # each source's frames in its order, none twice
            seqs = [ft.fgm_pb2.RawFrame.FromString(pl).sequence for _, t, pl in got if t == name]
            self.assertEqual(seqs, sorted(set(seqs)), name)
        for _, s in pubs:
            s.close(linger=0)

    def test_record_duration_stops_on_time(self):
        t = time.time()
        p, out, pub = self.record("--duration", "1.0", frames=[("tha", ft.raw_frame("tha", 0, T0))])
        self.assertEqual(p.wait(20), 0, p.stderr.read())
        took = time.time() - t
        self.assertGreater(took, 0.9)
        self.assertLess(took, 5.0)
        self.assertEqual(len(read_recording(out)[1]), 1)
        pub.close(linger=0)

    def replay(self, path, *args, n, timeout=20):
        ep = f"ipc://{self.tmp}/replay{len(self.procs)}"
        p = self.track(subprocess.Popen([ft.binary("fgm-replay"), path, "--output", ep, "--speed", "max",
                                         "--wait-subscribers", "10", *args], stderr=subprocess.PIPE, text=True))
        sub = self.ctx.socket(zmq.SUB)
        sub.setsockopt(zmq.SUBSCRIBE, b"")
        sub.connect(ep)
        got = []
        deadline = time.time() + timeout
        while len(got) < n and time.time() < deadline:
            if sub.poll(100):
                topic, payload = sub.recv_multipart()
                got.append((topic.decode(), ft.fgm_pb2.RawFrame.FromString(payload)))
        sub.close(linger=0)
        return p, got

    def test_replay_from_to_probe_and_loop(self):
        frames = []
        for k in range(20):
            for probe in ("tha", "thb"):
                frames.append((probe, ft.raw_frame(probe, k, T0 + 4 * k)))
        p, out, pub = self.record("--count", "40", frames=frames)
        self.assertEqual(p.wait(20), 0)
        pub.close(linger=0)
        # --from/--to select by the frames' data time, --probe by topic
        r, got = self.replay(out, "--from", iso(T0 + 20), "--to", iso(T0 + 56), "--probe", "thb", n=100, timeout=4)
        self.assertEqual(r.wait(20), 0, r.stderr.read())
        self.assertEqual([t for t, _ in got], ["thb"] * 10)
        self.assertEqual([f.sequence for _, f in got], list(range(5, 15)))
        # --loop starts again at the end
        p3, short, pub3 = self.record("--count", "3", frames=frames[:6:2])
        self.assertEqual(p3.wait(20), 0)
        pub3.close(linger=0)
        r, got = self.replay(short, "--loop", n=9)
        self.assertEqual([f.sequence for _, f in got], [0, 1, 2] * 3)
        r.terminate()
        r.wait(10)

    def test_sub_csv_writes_every_sample_as_received(self):
        ft.write_cal(os.path.join(self.cal_dir, "tha_fgmcal.txt"),
                     [("2020-01-01T00:00:00Z", (1.5, -2.0, 0.25), None, 3.0, "")])
        d = self.daemon()
        csv = os.path.join(self.tmp, "sub.csv")
        s = self.track(subprocess.Popen([ft.binary("fgm-sub"), "--input", d.out, "--csv", csv, "--count", "5",
                                         "--duration", "20"], stderr=subprocess.PIPE, text=True))
        mine = ft.Subscriber(self.ctx, d.out)
        pub = ft.Publisher(self.ctx, d.inp)
        time.sleep(0.3)
        for k in range(5):
            pub.send(ft.raw_frame("tha", k, T0 + 4 * k, n=16, rate=4.0), topic="tha")
        frames = [f for _, f in mine.recv(5)]
        self.assertEqual(s.wait(20), 0, s.stderr.read())
        with open(csv) as fh:
            lines = fh.read().splitlines()
        self.assertEqual(lines[0], "time,bx,by,bz,flags,cal_time,probe,sequence")
        rows = [line.split(",") for line in lines[1:]]
        self.assertEqual(len(rows), 5 * 16)
        k = 0
        for f in frames:
            for i in range(16):
                r = rows[k]
                self.assertEqual(float(r[0]), f.start_time + i / f.sample_rate)
                self.assertEqual([float(x) for x in r[1:4]], [f.bx[i], f.by[i], f.bz[i]])
                self.assertEqual((int(r[4]), r[6], int(r[7])), (f.flags, "tha", f.sequence))
                k += 1
        pub.close()
        mine.close()


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1] + sys.argv[1:])
