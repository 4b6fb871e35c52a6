#!/usr/bin/python3
"""Fault and soak tests of the real fgmcald (issue 5): publisher and subscriber
restarts, cal files truncated / renamed / deleted / written slowly while frames
flow, and a bounded soak at 100x nominal load with reloads and malformed frames.

usage: FGMCAL_BUILD=build/release test_faults.py [TestClass.test_name]
"""
import os
import sys
import tempfile
import threading
import time
import unittest

sys.path.insert(0, os.path.dirname(__file__))
import fgmtest as ft  # noqa: E402
import zmq  # noqa: E402

T0 = 1704067200.0


def ident_cal(path, ox):
    ft.write_cal(path, [("2020-01-01T00:00:00Z", (ox, 0, 0), None, 3.0, "")])


class FaultTest(ft.DaemonTestCase):
    PREFIX = "fgmcald-fault-"

    def bound_source(self, endpoint):
        """An upstream publisher that binds (the daemon connects) and waits for it."""
        s = self.ctx.socket(zmq.XPUB)
        s.setsockopt(zmq.XPUB_NODROP, 1)
        s.setsockopt(zmq.LINGER, 5000)
        s.bind(endpoint)
        self.assertTrue(s.poll(10000), "the daemon did not (re)subscribe within 10 s")
        s.recv()  # the subscription
        return s

    def test_input_publisher_restart_is_survived_and_the_gap_counted(self):
        ident_cal(os.path.join(self.cal_dir, "tha_fgmcal.txt"), 0)
        src = f"ipc://{self.tmp}/source"
        # The daemon connects to src before it exists; ZeroMQ keeps retrying.
        d = self.daemon(bind_input=False, inp=src, name="restart")
        sub = ft.Subscriber(self.ctx, d.out)
        s1 = self.bound_source(src)
        for i in range(50):
            s1.send_multipart([b"tha", ft.raw_frame("tha", i, T0 + i).SerializeToString()])
        self.assertEqual(len(sub.recv(50)), 50)
        s1.close(linger=1000)  # the source goes away; frames 50..59 are never sent
        time.sleep(0.5)
        s2 = self.bound_source(src)  # restarted source; the daemon reconnects by itself
        for i in range(60, 100):
            s2.send_multipart([b"tha", ft.raw_frame("tha", i, T0 + i).SerializeToString()])
        got = sub.recv(40)
        self.assertEqual([f.sequence for _, f in got], list(range(60, 100)))
        c = d.wait_counter("frames_out", 90)
        self.assertEqual(c["tha_seq_gaps"], 10)
        self.assertEqual(c["tha_seq_gap_events"], 1)
        self.assertEqual(d.stop(), 0)
        s2.close()

    def test_subscriber_restart(self):
        ident_cal(os.path.join(self.cal_dir, "tha_fgmcal.txt"), 0)
        d = self.daemon()
        pub = ft.Publisher(self.ctx, d.inp)
        sub1 = ft.Subscriber(self.ctx, d.out)
        for i in range(20):
            pub.send(ft.raw_frame("tha", i, T0 + i))
        self.assertEqual(len(sub1.recv(20)), 20)
        sub1.close()
        for i in range(20, 30):  # nobody listening: PUB discards these, the daemon carries on
            pub.send(ft.raw_frame("tha", i, T0 + i))
        d.wait_counter("frames_out", 30)
        sub2 = ft.Subscriber(self.ctx, d.out)
        for i in range(30, 60):
            pub.send(ft.raw_frame("tha", i, T0 + i))
        got = sub2.recv(30)
        self.assertEqual([f.sequence for _, f in got], list(range(30, 60)))
        self.assertEqual(d.stop(), 0)

    def test_cal_file_faults_while_frames_flow(self):
        path = os.path.join(self.cal_dir, "tha_fgmcal.txt")
        ident_cal(path, 1)
        d = self.daemon("--stats-interval", "0.1")
        sub = ft.Subscriber(self.ctx, d.out)
        pub = ft.Publisher(self.ctx, d.inp)
        stop = threading.Event()
        sent = [0]

        def flow():
            while not stop.is_set():
                pub.send(ft.raw_frame("tha", sent[0], T0, counts=[(0, 0, 0)]))
                sent[0] += 1
                time.sleep(0.002)

        th = threading.Thread(target=flow)
        th.start()
        try:
            time.sleep(0.3)
            # 1) truncated in place (open "w" then nothing): old version stays.
            open(path, "w").close()
            d.wait_counter("reloads_failed", 1, timeout=5)
            # 2) written slowly, in 7-byte pieces 20 ms apart (never stable for 100 ms).
            text = "2020-01-01T00:00:00Z 2 0 0 0 0 -1 0 -1 0 -1 0 0 3.0\n2021-01-01T00:00:00Z 2 0 0 0 0 -1 0 -1 0 -1 0 0 3.0\n"
            with open(path, "w") as f:
                for k in range(0, len(text), 7):
                    f.write(text[k:k + 7])
                    f.flush()
                    time.sleep(0.02)
            d.wait_counter("reloads_ok", 1, timeout=5)
            # 3) replaced by rename.
            ident_cal(path, 3)
            d.wait_counter("reloads_ok", 2, timeout=5)
            # 4) deleted: version stays.
            os.remove(path)
            d.wait_counter("reloads_failed", 2, timeout=5)
            time.sleep(0.3)
        finally:
            stop.set()
            th.join()
        c = d.wait_counter("frames_out", sent[0], timeout=20)
        got = sub.recv(sent[0], timeout=30)
        self.assertEqual(len(got), sent[0])
        self.assertEqual(c["frames_in"], sent[0])
        # Every frame used a complete valid version: bx = -Ocal_x in {1, 2, 3}, versions in order.
        seen = [(f.cal_version, -f.bx[0]) for _, f in got]
        self.assertEqual({v for v, _ in seen}, {1, 2, 3})
        self.assertTrue(all(b == {1: 1.0, 2: 2.0, 3: 3.0}[v] for v, b in seen), set(seen))
        self.assertEqual([v for v, _ in seen], sorted(v for v, _ in seen))
        # The slow write was taken once, whole (two records), not half-way.
        self.assertEqual(c["reloads_ok"], 2)
        self.assertEqual(c["reloads_failed"], 2)
        probe = [k[:3] for k in c if k.endswith("_reloads_ok") and c[k] == 2]
        self.assertEqual(len(probe), 1, c)  # all on the one probe whose file was rewritten
        self.assertEqual(c[f"{probe[0]}_reloads_failed"], 2)
        self.assertEqual(d.stop(), 0)


class Soak(unittest.TestCase):
    CTEST_ENTRY = "none"  # registered by hand: label soak, release only
    SECONDS = float(os.environ.get("FGMCAL_SOAK_SECONDS", "60"))

    def test_soak_100x_nominal_with_reloads_and_malformed_frames(self):
        with tempfile.TemporaryDirectory(prefix="fgmcald-soak-") as tmp:
            cal_dir = os.path.join(tmp, "cal")
            os.makedirs(cal_dir)
            for p in ft.PROBES:
                ident_cal(os.path.join(cal_dir, f"{p}_fgmcal.txt"), 0)
            ctx = zmq.Context()
            d = ft.Daemon(tmp, cal_dir=cal_dir, name="soak")
            try:
                sub = ft.Subscriber(ctx, d.out)
                pub = ft.Publisher(ctx, d.inp)
                received = [0]
                stop = threading.Event()

                def rx():
                    while not stop.is_set() or sub.s.poll(500):
                        if sub.s.poll(50):
                            sub.s.recv_multipart()
                            received[0] += 1

                rt = threading.Thread(target=rx)
                rt.start()
                # 100x nominal: 5 probes x 100 frames/s of 128 samples = 500 frames/s.
                payloads = {p: [ft.raw_frame(p, i, T0 + i, rate=128.0, n=128, datatype=1).SerializeToString()
                                for i in range(50)] for p in ft.PROBES}
                t_start = time.time()
                sent = malformed = reloads = 0
                rss = []
                next_reload = t_start + 2.0
                while time.time() - t_start < self.SECONDS:
                    tick = time.time()
                    for k in range(50):  # 50 frames every 0.1 s
                        p = ft.PROBES[k % 5]
                        if (sent + malformed) % 100 == 99:
                            pub.send(b"\x08\x96\x01 malformed")
                            malformed += 1
                        pub.send(payloads[p][(sent // 5) % 50], topic=p)
                        sent += 1
                    if time.time() > next_reload:
                        ident_cal(os.path.join(cal_dir, f"{ft.PROBES[reloads % 5]}_fgmcal.txt"), reloads % 7)
                        reloads += 1
                        next_reload += 2.0
                    if len(rss) < 1000:
                        rss.append((time.time() - t_start, d.rss_kb()))
                    time.sleep(max(0.0, 0.1 - (time.time() - tick)))
                c = d.wait_counter("frames_out", sent, timeout=30)
                c = d.wait_counter("reloads_ok", reloads, timeout=10)
                stop.set()
                rt.join()
                self.assertEqual(d.stop(), 0)
                c = d.counters()
                self.assertEqual(c["messages_in"], sent + malformed)
                self.assertEqual(c["reject_malformed"], malformed)
                self.assertEqual(c["rejected"], malformed)
                self.assertEqual(c["frames_in"], sent)
                self.assertEqual(c["frames_out"], sent)
                self.assertEqual(received[0], sent)
                self.assertEqual(c["reloads_ok"], reloads)
                self.assertEqual(c["reloads_failed"], 0)
                # Constant RSS: after warm-up (first quarter) it may not grow by more than 2 MB.
                warm = [r for t, r in rss if t > self.SECONDS / 4]
                growth = max(warm) - warm[0]
                print(f"soak: {sent} frames, {malformed} malformed, {reloads} reloads in {self.SECONDS:.0f} s; "
                      f"RSS {warm[0]} -> {warm[-1]} kB (max growth {growth} kB)", file=sys.stderr)
                self.assertLess(growth, 2048, rss)
            finally:
                if d.proc.poll() is None:
                    d.proc.kill()
                ctx.destroy(linger=0)


if __name__ == "__main__":
    import warnings
    warnings.simplefilter("ignore", ResourceWarning)
    unittest.main(argv=[sys.argv[0], "-v", *sys.argv[1:]], warnings="ignore")
