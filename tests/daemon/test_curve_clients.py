#!/usr/bin/python3
"""CURVE for the project's own subscribers (issue 27), real processes over
ipc:// sockets in a temp dir: fgm-sub, fgm-record, fgm-archive and the Python client with keys from
`fgmcald keygen` are served and an unknown key is refused (logged, counted);
after the allow-list is truncated and restored every listed client comes back
by itself; a rewrite within the settle time cuts nobody.

usage: FGMCAL_BUILD=build/release test_curve_clients.py [TestClass.test_name]
"""
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
import unittest
import urllib.request

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, "..", "..", "clients", "python"))
import fgmtest as ft  # noqa: E402
from fgmclient import Subscriber  # noqa: E402

T0 = 1.7e9


def keygen(prefix):
    p = subprocess.run([ft.binary("fgmcald"), "keygen", "--out", prefix], capture_output=True, text=True, timeout=30)
    assert p.returncode == 0, p.stderr
    return p.stdout.strip()


class CurveClients(ft.DaemonTestCase):
    PREFIX = "fgmcal-curveclients-"

    def setUp(self):
        super().setUp()
        for p in ft.PROBES:
            ft.write_cal(os.path.join(self.cal_dir, f"{p}_fgmcal.txt"),
                         [("2020-01-01T00:00:00Z", (0, 0, 0), None, 3.0, "")])
        keygen(os.path.join(self.tmp, "server"))
        self.known = keygen(os.path.join(self.tmp, "known"))
        keygen(os.path.join(self.tmp, "stranger"))
        self.allowed = os.path.join(self.tmp, "subscribers.pub")
        with open(self.allowed, "w") as f:
            f.write(self.known + "\n")
        cfg = os.path.join(self.tmp, "curve.toml")
        with open(cfg, "w") as f:
            f.write(f'[security]\ncurve_output = true\nkey_file = "{self.tmp}/server.key"\n'
                    f'allowed_subscribers = "{self.allowed}"\n')
        self.d = self.daemon("--config", cfg)
        self.pub = ft.Publisher(self.ctx, self.d.inp)
        self.seq = 0
        self.keys = ["--server-key", f"{self.tmp}/server.pub", "--client-key", f"{self.tmp}/known.key"]
        self.files = []
        self.stop_feed = threading.Event()
        self.feeder = None

    def tearDown(self):
        self.stop_feed.set()
        if self.feeder:
            self.feeder.join()
        self.pub.close()
        super().tearDown()
        for f in self.files:
            f.close()

    def feed(self, period=0.05):
        """Publishes a frame every `period` s until the test ends."""
        def run():
            while not self.stop_feed.is_set():
                self.pub.send(ft.raw_frame("tha", self.seq, T0 + self.seq), topic="tha")
                self.seq += 1
                time.sleep(period)
        self.feeder = threading.Thread(target=run)
        self.feeder.start()

    def sub(self, name, key="known", extra=()):
        """fgm-sub writing every frame's rows to name.csv."""
        csv = os.path.join(self.tmp, f"{name}.csv")
        err = open(os.path.join(self.tmp, f"{name}.err"), "w")
        self.files.append(err)
        keys = ["--server-key", f"{self.tmp}/server.pub", "--client-key", f"{self.tmp}/{key}.key"]
        p = self.track(subprocess.Popen([ft.binary("fgm-sub"), "--input", self.d.out, "--csv", csv, "--quiet", *keys,
                                         *extra],
                                        stderr=err))
        return p, csv, err

    @staticmethod
    def lines(path):
        try:
            with open(path) as f:
                return max(0, sum(1 for _ in f) - 1)  # rows after the header
        except FileNotFoundError:
            return 0

    def wait_rows(self, path, more_than, timeout):
        deadline = time.time() + timeout
        while time.time() < deadline:
            if self.lines(path) > more_than:
                return True
            time.sleep(0.1)
        return False

    def test_each_client_with_keys_is_served_and_an_unknown_key_is_refused(self):
        self.feed()
        known, known_csv, _ = self.sub("known")
        stranger, stranger_csv, stranger_err = self.sub("stranger", key="stranger", extra=("--duration", "4"))
        rec = os.path.join(self.tmp, "rec.fgmrec")
        recorder = self.track(subprocess.Popen([ft.binary("fgm-record"), "--input", self.d.out, "--out", rec, "--kind",
                                                "ssl", *self.keys], stderr=subprocess.DEVNULL))
        db = os.path.join(self.tmp, "a.db")
        archive_log = os.path.join(self.tmp, "archive.log")
        alog = open(archive_log, "w")
        self.files.append(alog)
        archive = self.track(subprocess.Popen([ft.binary("fgm-archive"), "--input", self.d.out, "--db", db, "--http",
                                               "127.0.0.1:0", *self.keys], stderr=alog))
        py = Subscriber(self.d.out, probes=["tha"], duration=8, server_key=f"{self.tmp}/server.pub",
                        client_key=f"{self.tmp}/known.key")
        got = []
        for f in py:
            got.append(f)
            if len(got) >= 5:
                break
        py.close()
        self.assertGreaterEqual(len(got), 5, "the Python client with a listed key got no frames")
        self.assertTrue(self.wait_rows(known_csv, 5, 8), "fgm-sub with a listed key got no frames")
        time.sleep(1.0)
        self.assertEqual(self.lines(stranger_csv), 0, "an unknown key was served")
        self.assertEqual(stranger.wait(20), 0)
        for p in (known, recorder):
            p.send_signal(signal.SIGINT)
            p.wait(10)
        with open(os.path.join(self.tmp, "stranger.err")) as f:
            text = f.read()
        self.assertIn("failed: the server refused our key (ZAP status 400); connecting again in", text)
        self.assertRegex(text, r"received 0 frames; \d+ CURVE handshakes refused")
        self.assertGreater(os.path.getsize(rec), 32, "fgm-record stored nothing")
        # fgm-archive over CURVE stores and serves: its HAPI catalog lists the dataset.
        with open(archive_log) as f:
            port = int(re.search(r"http://127\.0\.0\.1:(\d+)/hapi", f.read()).group(1))
        deadline, listed = time.time() + 10, False
        while time.time() < deadline and not listed:
            body = urllib.request.urlopen(f"http://127.0.0.1:{port}/hapi/catalog", timeout=5).read()
            listed = "tha_fgl_ssl" in [d["id"] for d in json.loads(body)["catalog"]]
            time.sleep(0.2)
        self.assertTrue(listed, "fgm-archive over CURVE serves nothing")
        archive.send_signal(signal.SIGTERM)
        self.assertEqual(archive.wait(30), 0)
        with open(archive_log) as f:
            err = f.read()
        self.assertRegex(err, r"stored [1-9]\d* frames")
        self.assertGreaterEqual(self.d.counters()["auth_denied"], 1)

    def test_a_key_file_others_can_read_is_refused(self):
        os.chmod(f"{self.tmp}/known.key", 0o644)
        p = subprocess.run([ft.binary("fgm-sub"), "--input", self.d.out, "--count", "1", *self.keys],
                           capture_output=True, text=True, timeout=30)
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("known.key: mode 0644 lets others read the secret key", p.stderr)
        with self.assertRaises(PermissionError):
            Subscriber(self.d.out, server_key=f"{self.tmp}/server.pub", client_key=f"{self.tmp}/known.key")

    def test_a_truncated_then_restored_list_brings_every_client_back(self):
        self.feed()
        subs = [self.sub(f"s{k}") for k in range(2)]
        py_rows = []
        py = Subscriber(self.d.out, probes=["tha"], server_key=f"{self.tmp}/server.pub",
                        client_key=f"{self.tmp}/known.key")
        stop = threading.Event()

        def py_run():
            for f in py:
                py_rows.append(time.time())
                if stop.is_set():
                    return
        t = threading.Thread(target=py_run)
        t.start()
        try:
            for _, csv, _ in subs:
                self.assertTrue(self.wait_rows(csv, 3, 8), "not served before the truncation")
            # Truncated in place (what `echo KEY > list` does first), restored 1.5 s later.
            with open(self.allowed, "w"):
                pass
            c = self.d.wait_counter("auth_connections_cut", 1, timeout=5)
            self.assertGreaterEqual(c["auth_connections_cut"], 1)
            time.sleep(1.5)
            with open(self.allowed, "w") as f:
                f.write(self.known + "\n")
            restored = time.time()
            before = [self.lines(csv) for _, csv, _ in subs]
            n_py = len(py_rows)
            for (_, csv, _), b in zip(subs, before):
                self.assertTrue(self.wait_rows(csv, b + 3, 8), f"{csv}: did not resume within 8 s")
            deadline = restored + 8
            while len(py_rows) <= n_py + 3 and time.time() < deadline:
                time.sleep(0.1)
            self.assertGreater(len(py_rows), n_py + 3, "the Python client did not resume within 8 s")
            self.assertGreaterEqual(py.handshake_failures + py.reconnects, 1)
        finally:
            stop.set()
            t.join(15)
            py.close()

    def test_a_rewrite_within_the_settle_time_cuts_nobody(self):
        self.feed()
        p, csv, _ = self.sub("steady")
        self.assertTrue(self.wait_rows(csv, 3, 8))
        for _ in range(8):  # truncated in place, empty for 150 ms (< the 200 ms settle time), rewritten
            with open(self.allowed, "w") as f:
                f.flush()
                time.sleep(0.15)
                f.write(self.known + "\n")
            time.sleep(0.4)
        time.sleep(0.5)
        c = self.d.counters()
        self.assertEqual(c["auth_connections_cut"], 0, self.d.text()[-2000:])
        self.assertNotIn("keys removed", self.d.text())
        n = self.lines(csv)
        self.assertTrue(self.wait_rows(csv, n + 3, 5), "the subscriber stopped receiving")


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0]] + sys.argv[1:], verbosity=2)
