#!/usr/bin/python3
"""Operations (issue 6): scrape /metrics and /healthz, CURVE with a ZAP
allow-list, and two sharded daemons behind ZeroMQ proxies.

usage: FGMCAL_BUILD=build/release test_ops.py [TestClass.test_name]
"""
import os
import re
import socket
import subprocess
import sys
import time
import unittest
import urllib.error
import urllib.request

sys.path.insert(0, os.path.dirname(__file__))
import fgmtest as ft  # noqa: E402
import zmq  # noqa: E402

T0 = 1704067200.0


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def metrics(port):
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/metrics", timeout=5) as r:
        text = r.read().decode()
    out = {}
    for line in text.splitlines():
        if line.startswith("#") or not line.strip():
            continue
        name, value = line.rsplit(" ", 1)
        out[name] = float(value)
    return text, out


class OpsTest(ft.DaemonTestCase):
    PREFIX = "fgmcald-ops-"

    def setUp(self):
        super().setUp()
        for p in ft.PROBES:
            ft.write_cal(os.path.join(self.cal_dir, f"{p}_fgmcal.txt"), [("2020-01-01T00:00:00Z", (0, 0, 0), None, 3.0, "")])

    def test_metrics_and_healthz_by_scraping(self):
        port = free_port()
        d = self.daemon("--metrics", f"127.0.0.1:{port}")
        sub = ft.Subscriber(self.ctx, d.out)
        pub = ft.Publisher(self.ctx, d.inp)
        for i in range(25):
            pub.send(ft.raw_frame("thb", i, T0 + i, n=64), topic="thb")
        pub.send(b"\xff\xfe garbage")
        pub.send(ft.raw_frame("thb", 30, T0 + 30, n=64), topic="thb")
        self.assertEqual(len(sub.recv(26)), 26)
        deadline = time.time() + 5
        while True:
            text, m = metrics(port)
            if m.get('fgmcald_frames_out_total{probe="thb",coordinates="ssl"}') == 26 or time.time() > deadline:
                break
            time.sleep(0.05)
        self.assertIn("# TYPE fgmcald_frame_latency_seconds histogram", text)
        self.assertEqual(m['fgmcald_frames_in_total{probe="thb"}'], 26)
        self.assertEqual(m['fgmcald_samples_out_total{probe="thb",coordinates="ssl"}'], 26 * 64)
        self.assertEqual(m['fgmcald_frames_out_total{probe="thb",coordinates="dsl"}'], 0)
        # Freshness: the newest sample out of thb is frame 30's last (64 samples at 4 Hz).
        self.assertAlmostEqual(m['fgmcald_last_sample_time_seconds{probe="thb"}'], T0 + 30 + 63 / 4.0, places=5)
        self.assertEqual(m['fgmcald_last_sample_time_seconds{probe="tha"}'], 0)
        self.assertRegex(text, r'fgmcald_build_info\{version="[0-9.]+"\} 1\n')
        self.assertGreater(m["fgmcald_input_bytes_total"], 26 * 64 * 3)
        self.assertIn("fgmcald_ring_full_waits_total", m)
        # Every family is declared once, with HELP and TYPE.
        names = re.findall(r"^# TYPE (\S+) ", text, re.M)
        self.assertEqual(len(names), len(set(names)))
        self.assertEqual(m['fgmcald_frames_in_total{probe="tha"}'], 0)
        self.assertEqual(m['fgmcald_rejected_total{reason="malformed"}'], 1)
        self.assertEqual(m['fgmcald_sequence_gap_frames_total{probe="thb"}'], 5)
        self.assertEqual(m['fgmcald_cal_version{probe="thb"}'], 1)
        # Reloads and drops by probe (the first load is not a reload).
        self.assertEqual(m['fgmcald_cal_reloads_total{probe="thb",result="ok"}'], 0)
        self.assertEqual(m['fgmcald_cal_reloads_total{probe="thb",result="failed"}'], 0)
        self.assertEqual(m['fgmcald_dropped_total{probe="thb",policy="drop-oldest"}'], 0)
        self.assertEqual(m["fgmcald_frame_latency_seconds_count"], 26)
        self.assertEqual(m['fgmcald_frame_latency_seconds_bucket{le="+Inf"}'], 26)
        self.assertGreater(m["fgmcald_frame_latency_seconds_sum"], 0)
        buckets = [v for k, v in m.items() if k.startswith("fgmcald_frame_latency_seconds_bucket")]
        self.assertEqual(buckets, sorted(buckets))  # cumulative
        self.assertIn("fgmcald_ring_high_water", m)
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/healthz", timeout=5) as r:
            self.assertEqual((r.status, r.read()), (200, b"ok\n"))
        self.assertEqual(d.stop(), 0)

    def test_healthz_answers_within_100ms_under_idle_and_garbage_connections(self):
        port = free_port()
        d = self.daemon("--metrics", f"127.0.0.1:{port}")
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/healthz", timeout=5) as r:
            self.assertEqual(r.status, 200)
        idle, garbage = [], []
        try:
            for _ in range(200):  # connected, never sending anything
                idle.append(socket.create_connection(("127.0.0.1", port), timeout=5))
            for i in range(30):  # garbage, some with a whole head, some never finishing one
                g = socket.create_connection(("127.0.0.1", port), timeout=5)
                g.sendall(b"\x16\x03\x01 not http at all\r\n\r\n" if i % 2 else b"GET /metrics HTT")
                garbage.append(g)
            time.sleep(0.2)
            worst = 0.0
            for _ in range(10):
                t = time.monotonic()
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/healthz", timeout=5) as r:
                    self.assertEqual((r.status, r.read()), (200, b"ok\n"))
                worst = max(worst, time.monotonic() - t)
            print(f"\n/healthz with 200 idle + 30 garbage connections open: worst of 10 {worst * 1e3:.1f} ms",
                  file=sys.stderr)
            self.assertLess(worst, 0.1)
            # A whole garbage head is answered 400 at once; the unfinished one 408 after 2 s.
            self.assertTrue(garbage[1].recv(64).startswith(b"HTTP/1.1 400 "))
            garbage[0].settimeout(5)
            self.assertTrue(garbage[0].recv(64).startswith(b"HTTP/1.1 408 "))
            # Other methods and paths.
            for req, want in ((b"POST /healthz HTTP/1.1\r\n\r\n", b"HTTP/1.1 405 "),
                              (b"GET /nope HTTP/1.1\r\n\r\n", b"HTTP/1.1 404 "),
                              (b"GET /healthz HTTP/1.1\r\nX: " + b"a" * 9000, b"HTTP/1.1 431 ")):
                with socket.create_connection(("127.0.0.1", port), timeout=5) as c:
                    c.sendall(req)
                    self.assertTrue(c.recv(64).startswith(want), req[:20])
        finally:
            for c in idle + garbage:
                c.close()
        text, m = metrics(port)
        self.assertIn("fgmcald_frames_in_total", text)
        # 15 whole garbage heads (400), 15 unfinished and the 200 idle ones (408, after 2 s), 405, 431 (not the 404).
        self.assertEqual(m["fgmcald_http_bad_requests_total"], 15 + 15 + 200 + 2)
        self.assertEqual(d.stop(), 0)

    def test_silent_input_is_reported_after_max_silence(self):
        port = free_port()
        cfg = os.path.join(self.tmp, "silence.toml")
        with open(cfg, "w") as f:
            f.write("[input]\nmax_silence_s = 1.0\n")
        d = self.daemon("--config", cfg, "--metrics", f"127.0.0.1:{port}")

        def health():
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/healthz", timeout=5) as r:
                    return r.status, r.read().decode()
            except urllib.error.HTTPError as e:
                return e.code, e.read().decode()

        self.assertEqual(health()[0], 200)
        time.sleep(1.5)
        code, body = health()
        self.assertEqual(code, 503)
        self.assertIn("no input for 1 s (input.max_silence_s = 1.0", body)
        _, m = metrics(port)
        self.assertGreater(m["fgmcald_input_idle_seconds"], 1.0)
        pub = ft.Publisher(self.ctx, d.inp)
        deadline = time.time() + 5
        while health()[0] != 200 and time.time() < deadline:
            pub.send(ft.raw_frame("tha", 0, T0), topic="tha")
            time.sleep(0.05)
        self.assertEqual(health()[0], 200)
        _, m = metrics(port)
        self.assertLess(m["fgmcald_input_idle_seconds"], 1.0)
        self.assertEqual(d.stop(), 0)

    def test_under_systemd_log_lines_carry_journald_priorities(self):
        d = self.daemon("--policy", "drop-newest", env={"JOURNAL_STREAM": "8:12345"})
        pub = ft.Publisher(self.ctx, d.inp)
        pub.send(b"\xff not a frame")  # a warning: the rejected frame
        d.wait_counter("reject_malformed", 1)
        self.assertEqual(d.stop(), 0)
        lines = [l for l in d.text().splitlines() if l.strip()]
        self.assertTrue(lines)
        for line in lines:
            self.assertRegex(line, r"^<[0-7]>(trace|debug|info|warning|error|critical) \[fgmcald\] ")
        self.assertTrue(any(l.startswith("<6>info [fgmcald] fgmcald ") for l in lines))
        self.assertTrue(any(l.startswith("<4>warning [fgmcald] input rejected (malformed)") for l in lines), lines)
        # Without JOURNAL_STREAM: timestamps and no prefix.
        d2 = self.daemon(name="plain")
        self.assertEqual(d2.stop(), 0)
        self.assertRegex(d2.text().splitlines()[0], r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3} info ")

    def test_curve_unknown_client_refused_known_served(self):
        run = lambda *a: subprocess.run([ft.binary("fgmcald"), *a], capture_output=True, text=True, check=True)
        server_pub = run("keygen", "--out", os.path.join(self.tmp, "server")).stdout.strip()
        known_pub, known_sec = zmq.curve_keypair()
        unknown_pub, unknown_sec = zmq.curve_keypair()
        self.assertEqual(os.stat(os.path.join(self.tmp, "server.key")).st_mode & 0o777, 0o600)
        allowed = os.path.join(self.tmp, "clients.pub")
        with open(allowed, "w") as f:
            f.write("# allowed subscribers\n" + known_pub.decode() + "\n")
        cfg = os.path.join(self.tmp, "curve.toml")
        with open(cfg, "w") as f:
            f.write(f'[security]\ncurve_output = true\nkey_file = "{self.tmp}/server.key"\n'
                    f'allowed_clients = "{allowed}"\n')
        port = free_port()
        d = self.daemon("--config", cfg, out=f"tcp://127.0.0.1:{port}")

        def curve_sub(pub, sec):
            s = self.ctx.socket(zmq.SUB)
            s.curve_serverkey = server_pub.encode()
            s.curve_publickey = pub
            s.curve_secretkey = sec
            s.setsockopt(zmq.SUBSCRIBE, b"")
            s.connect(d.out)
            return s

        good = curve_sub(known_pub, known_sec)
        bad = curve_sub(unknown_pub, unknown_sec)
        plain = self.ctx.socket(zmq.SUB)
        plain.setsockopt(zmq.SUBSCRIBE, b"")
        plain.connect(d.out)
        time.sleep(0.5)
        pub = ft.Publisher(self.ctx, d.inp)
        for i in range(10):
            pub.send(ft.raw_frame("tha", i, T0 + i), topic="tha")
        got = 0
        deadline = time.time() + 10
        while got < 10 and time.time() < deadline:
            if good.poll(100):
                good.recv_multipart()
                got += 1
        self.assertEqual(got, 10)
        self.assertFalse(bad.poll(500), "an unknown CURVE key was served")
        self.assertFalse(plain.poll(200), "a client without CURVE was served")
        c = d.wait_counter("auth_denied", 1)
        self.assertGreaterEqual(c["auth_denied"], 1)
        # Key rotation: allow the second key by editing the file; no restart.
        time.sleep(0.05)
        with open(allowed, "a") as f:
            f.write(unknown_pub.decode() + "\n")
        bad.close()
        bad2 = curve_sub(unknown_pub, unknown_sec)
        time.sleep(0.5)
        pub.send(ft.raw_frame("tha", 10, T0 + 10), topic="tha")
        self.assertTrue(bad2.poll(5000), "a newly allowed key was not served")
        self.assertEqual(d.stop(), 0)

    def test_two_shards_behind_proxies_deliver_every_frame_once(self):
        fin, bin_ = f"ipc://{self.tmp}/pin_front", f"ipc://{self.tmp}/pin_back"
        fout, bout = f"ipc://{self.tmp}/pout_front", f"ipc://{self.tmp}/pout_back"
        for f, b in ((fin, bin_), (fout, bout)):
            self.procs.append(subprocess.Popen([ft.binary("fgm-proxy"), "--frontend", f, "--backend", b],
                                               stderr=subprocess.DEVNULL))
        time.sleep(0.3)
        shards = {"a": ["tha", "thb", "thc"], "b": ["thd", "the"]}
        daemons = {}
        for name, probes in shards.items():
            stats = os.path.join(self.tmp, f"shard_{name}.json")
            p = subprocess.Popen([ft.binary("fgmcald"), "--input", bin_, "--probes", ",".join(probes), "--output", fout,
                                  "--output-connect", "--cal-dir", self.cal_dir, "--stats-file", stats,
                                  "--stats-interval", "0.2"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            self.procs.append(p)
            daemons[name] = (p, stats)
        sub = ft.Subscriber(self.ctx, bout)
        time.sleep(0.5)
        # The source publishes every probe into the input proxy's frontend.
        src = self.ctx.socket(zmq.PUB)
        src.setsockopt(zmq.SNDHWM, 100000)
        src.connect(fin)
        time.sleep(0.5)
        n = 200
        for i in range(n):
            for p in ft.PROBES:
                src.send_multipart([p.encode(), ft.raw_frame(p, i, T0 + i, n=32).SerializeToString()])
            if i % 20 == 0:
                time.sleep(0.01)
        got = sub.drain(quiet=1.5, timeout=60)
        keys = [(f.probe, f.sequence) for _, f in got]
        self.assertEqual(len(keys), len(set(keys)), "a frame arrived twice")
        self.assertEqual(set(keys), {(p, i) for p in ft.PROBES for i in range(n)})
        import json
        for name, (p, stats) in daemons.items():
            p.send_signal(15)
            self.assertEqual(p.wait(30), 0)
            with open(stats) as f:
                c = json.load(f)
            self.assertEqual(c["frames_out"], n * len(shards[name]), name)  # each shard only its probes
            for probe in ft.PROBES:
                self.assertEqual(c[f"{probe}_frames"], n if probe in shards[name] else 0)
        src.close()


if __name__ == "__main__":
    import warnings
    warnings.simplefilter("ignore", ResourceWarning)
    unittest.main(argv=[sys.argv[0], "-v", *sys.argv[1:]], warnings="ignore")
