#!/usr/bin/python3
"""CURVE that fails closed (issue 15), with the real daemon and real sockets:
a revocation written together with a malformed line still revokes, a deleted
list keeps the last one (logged, counted), a subscriber's key cannot publish,
and keygen never reports success on a failed write, never follows a planted
link and never overwrites a pair without --force.

usage: FGMCAL_BUILD=build/release test_security.py [TestClass.test_name]
"""
import os
import resource
import subprocess
import sys
import time
import unittest

sys.path.insert(0, os.path.dirname(__file__))
import fgmtest as ft  # noqa: E402
import zmq  # noqa: E402

T0 = 1.7e9


def keygen(*args, preexec_fn=None):
    return subprocess.run([ft.binary("fgmcald"), "keygen", *args], capture_output=True, text=True, timeout=30,
                          preexec_fn=preexec_fn)


class Curve(ft.DaemonTestCase):
    PREFIX = "fgmcald-security-"

    def setUp(self):
        super().setUp()
        for p in ft.PROBES:
            ft.write_cal(os.path.join(self.cal_dir, f"{p}_fgmcal.txt"), [("2020-01-01T00:00:00Z", (0, 0, 0), None, 3.0, "")])
        p = keygen("--out", os.path.join(self.tmp, "server"))
        self.assertEqual(p.returncode, 0, p.stderr)
        self.server_pub = p.stdout.strip().encode()

    def write_list(self, name, lines):
        path = os.path.join(self.tmp, name)
        tmp = path + ".new"
        with open(tmp, "w") as f:
            f.write("".join(line + "\n" for line in lines))
        os.replace(tmp, path)  # a new inode: the change is seen whatever the mtime resolution
        return path

    def curve_sub(self, endpoint, pub, sec):
        s = self.ctx.socket(zmq.SUB)
        s.curve_serverkey = self.server_pub
        s.curve_publickey = pub
        s.curve_secretkey = sec
        s.setsockopt(zmq.SUBSCRIBE, b"")
        s.connect(endpoint)
        return s

    def curve_pub(self, endpoint, keys):
        p = self.ctx.socket(zmq.PUB)
        p.curve_serverkey = self.server_pub
        p.curve_publickey, p.curve_secretkey = keys
        p.connect(endpoint)
        return p

    def served(self, sub, pub, seq, timeout=8.0):
        """True iff `sub` receives a frame published after it connected."""
        deadline = time.time() + timeout
        while time.time() < deadline:
            pub.send(ft.raw_frame("tha", seq, T0 + seq), topic="tha")
            seq += 1
            if sub.poll(200):
                sub.recv_multipart()
                return True
        return False

    def test_revocation_with_a_malformed_line_still_revokes(self):
        k1, k2 = zmq.curve_keypair(), zmq.curve_keypair()
        allowed = self.write_list("subs.pub", ["# subscribers", k1[0].decode(), k2[0].decode()])
        cfg = os.path.join(self.tmp, "c.toml")
        with open(cfg, "w") as f:
            f.write(f'[security]\ncurve_output = true\nkey_file = "{self.tmp}/server.key"\n'
                    f'allowed_subscribers = "{allowed}"\n')
        d = self.daemon("--config", cfg)
        pub = ft.Publisher(self.ctx, d.inp)
        s2 = self.curve_sub(d.out, *k2)
        self.assertTrue(self.served(s2, pub, 0), "k2 was allowed")
        s2.close()
        # Revoke k2 and make a typo in the same write.
        self.write_list("subs.pub", ["# subscribers", k1[0].decode(), "this-is-not-a-key"])
        s2 = self.curve_sub(d.out, *k2)
        s1 = self.curve_sub(d.out, *k1)
        # (This step failed about once in ten under load until the revocation's
        # socket replacement stopped the old socket's monitor before closing its
        # reader: libzmq's I/O thread blocked on the next event and the input froze.)
        if not self.served(s1, pub, 100):
            self.fail(f"k1 is still allowed, but not served; counters {d.counters()}\n{d.text()[-3000:]}")
        self.assertFalse(self.served(s2, pub, 200, timeout=1.5), "the revoked key was served")
        c = d.wait_counter("auth_list_errors", 1)
        self.assertEqual(c["auth_list_errors"], 1)
        self.assertIn("subs.pub:3: not a 40-character Z85 public key", d.text())
        # Deleting the list does not revoke: the last list is kept, logged and counted once.
        os.remove(allowed)
        s1.close()
        s1 = self.curve_sub(d.out, *k1)
        self.assertTrue(self.served(s1, pub, 300))
        c = d.wait_counter("auth_list_errors", 2)
        self.assertEqual(c["auth_list_errors"], 2)
        self.assertIn("keeping the last list of 1 keys (deleting the file does not revoke)", d.text())
        self.assertEqual(d.stop(), 0)

    def test_allow_lists_saved_on_another_system_are_read_as_written(self):
        # CRLF line ends, a UTF-8 BOM, trailing blanks and tabs, comments and blank lines, in both lists.
        pk, sk, other = zmq.curve_keypair(), zmq.curve_keypair(), zmq.curve_keypair()

        def dos_list(name, key):
            path = os.path.join(self.tmp, name)
            with open(path, "wb") as f:
                f.write(b"\xef\xbb\xbf# keys, saved by an editor on another system\r\n\r\n"
                        + key + b" \t\r\n" + b"   # a comment after blanks\r\n")
            return path

        pubs, subs = dos_list("publishers.pub", pk[0]), dos_list("subscribers.pub", sk[0])
        cfg = os.path.join(self.tmp, "dos.toml")
        with open(cfg, "w") as f:
            f.write(f'[input]\nbind = true\n[security]\ncurve_input = true\ncurve_output = true\n'
                    f'key_file = "{self.tmp}/server.key"\nallowed_subscribers = "{subs}"\n'
                    f'allowed_publishers = "{pubs}"\n')
        d = self.daemon("--config", cfg)  # starts: both lists read
        sub = self.curve_sub(d.out, *sk)
        stranger = self.curve_sub(d.out, *other)
        right = self.curve_pub(d.inp, pk)
        time.sleep(0.5)
        got = False
        for i in range(50):
            right.send_multipart([b"tha", ft.raw_frame("tha", i, T0 + i).SerializeToString()])
            if sub.poll(100):
                got = True
                break
        self.assertTrue(got, "the listed publisher and subscriber keys were not admitted")
        self.assertFalse(stranger.poll(300), "a key in neither list was served")
        c = d.counters()
        self.assertEqual(c["auth_list_errors"], 0, d.text())
        self.assertGreaterEqual(c["auth_denied"], 1)
        for s_ in (sub, stranger, right):
            s_.close()
        self.assertEqual(d.stop(), 0)

    def test_a_subscriber_key_cannot_publish(self):
        pk, sk = zmq.curve_keypair(), zmq.curve_keypair()
        pubs = self.write_list("publishers.pub", [pk[0].decode()])
        subs = self.write_list("subscribers.pub", [sk[0].decode()])
        cfg = os.path.join(self.tmp, "both.toml")
        with open(cfg, "w") as f:
            f.write(f'[input]\nbind = true\n[security]\ncurve_input = true\ncurve_output = true\n'
                    f'key_file = "{self.tmp}/server.key"\nallowed_subscribers = "{subs}"\n'
                    f'allowed_publishers = "{pubs}"\n')
        d = self.daemon("--config", cfg)
        sub = self.curve_sub(d.out, *sk)

        wrong = self.curve_pub(d.inp, sk)  # the subscriber's key on the input
        time.sleep(0.5)
        for i in range(20):
            wrong.send_multipart([b"tha", ft.raw_frame("tha", i, T0 + i).SerializeToString()])
            time.sleep(0.02)
        self.assertFalse(sub.poll(500), "a frame from a subscriber's key was calibrated")
        right = self.curve_pub(d.inp, pk)
        time.sleep(0.5)
        got = False
        for i in range(50):
            right.send_multipart([b"tha", ft.raw_frame("tha", 100 + i, T0 + 100 + i).SerializeToString()])
            if sub.poll(100):
                got = True
                break
        self.assertTrue(got, "the publisher's key was refused")
        c = d.counters()
        self.assertGreaterEqual(c["auth_denied"], 1)
        wrong.close()
        right.close()
        self.assertEqual(d.stop(), 0)
        # The subscribers' list alone does not let a bound CURVE input start.
        with open(cfg, "w") as f:
            f.write(f'[input]\nbind = true\n[security]\ncurve_input = true\ncurve_output = true\n'
                    f'key_file = "{self.tmp}/server.key"\nallowed_clients = "{subs}"\n')
        p = subprocess.run([ft.binary("fgmcald"), "--config", cfg, "--cal-dir", self.cal_dir],
                           capture_output=True, text=True, timeout=30)
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("security.allowed_publishers is required for a bound CURVE input", p.stderr)


    def test_revocation_cuts_open_connections_within_a_second(self):
        s1k, s2k, p1k, p2k = (zmq.curve_keypair() for _ in range(4))
        subs = self.write_list("subs.pub", [s1k[0].decode(), s2k[0].decode()])
        pubs = self.write_list("pubs.pub", [p1k[0].decode(), p2k[0].decode()])
        cfg = os.path.join(self.tmp, "cut.toml")
        with open(cfg, "w") as f:
            f.write(f'[input]\nbind = true\n[security]\ncurve_input = true\ncurve_output = true\n'
                    f'key_file = "{self.tmp}/server.key"\nallowed_subscribers = "{subs}"\n'
                    f'allowed_publishers = "{pubs}"\n')
        d = self.daemon("--config", cfg)
        s1, s2 = self.curve_sub(d.out, *s1k), self.curve_sub(d.out, *s2k)

        p1, p2 = self.curve_pub(d.inp, p1k), self.curve_pub(d.inp, p2k)
        seq = {"tha": 0, "thb": 0}

        def pump(seconds):
            """Publish from both publishers for `seconds`; count what each subscriber got, per probe."""
            got = {1: {"tha": 0, "thb": 0}, 2: {"tha": 0, "thb": 0}}
            end = time.time() + seconds
            while time.time() < end:
                for pub, probe in ((p1, "tha"), (p2, "thb")):
                    pub.send_multipart([probe.encode(), ft.raw_frame(probe, seq[probe], T0 + seq[probe]).SerializeToString()])
                    seq[probe] += 1
                time.sleep(0.02)
                for k, s in ((1, s1), (2, s2)):
                    while s.poll(0):
                        got[k][s.recv_multipart()[0].decode()] += 1
            return got

        before = pump(1.5)
        self.assertGreater(min(before[1].values()), 10, before)
        self.assertGreater(min(before[2].values()), 10, before)
        # Revoke the second subscriber and the second publisher; give it a second.
        self.write_list("subs.pub", [s1k[0].decode()])
        self.write_list("pubs.pub", [p1k[0].decode()])
        pump(2.0)  # the cut is within 1 s; the others reconnect by themselves (100 ms, more under load)
        after = pump(1.5)
        self.assertEqual(after[2], {"tha": 0, "thb": 0}, "the revoked subscriber is still served")
        self.assertEqual(after[1]["thb"], 0, "the revoked publisher still publishes")
        self.assertGreater(after[1]["tha"], 10, "the remaining subscriber and publisher must go on")
        c = d.counters()
        self.assertEqual(c["auth_connections_cut"], 2)
        self.assertIn("keys removed: cutting the open connections of fgmcald-output", d.text())
        self.assertIn("keys removed: cutting the open connections of fgmcald-input", d.text())
        for s in (s1, s2, p1, p2):
            s.close(0)
        self.assertEqual(d.stop(), 0)


    def test_handshakes_failing_before_zap_are_counted(self):
        k = zmq.curve_keypair()
        subs = self.write_list("subs.pub", [k[0].decode()])
        cfg = os.path.join(self.tmp, "hs.toml")
        with open(cfg, "w") as f:
            f.write(f'[security]\ncurve_output = true\nkey_file = "{self.tmp}/server.key"\n'
                    f'allowed_subscribers = "{subs}"\n')
        d = self.daemon("--config", cfg)
        plain = self.ctx.socket(zmq.SUB)
        plain.setsockopt(zmq.SUBSCRIBE, b"")
        plain.connect(d.out)
        wrong = self.ctx.socket(zmq.SUB)
        wrong.curve_serverkey = zmq.curve_keypair()[0]  # not the daemon's key
        wrong.curve_publickey, wrong.curve_secretkey = k
        wrong.setsockopt(zmq.SUBSCRIBE, b"")
        wrong.connect(d.out)
        c = d.wait_counter("auth_handshake_failed_output", 2, timeout=10)
        self.assertGreaterEqual(c["auth_handshake_failed_output"], 2)
        self.assertEqual(c["auth_denied"], 0)  # ZAP was never asked
        # The first failure is logged (then rate-limited: one line per 5 s); libzmq names it
        # "protocol error" or, when the peer's close wins the race, "no detail".
        self.assertRegex(d.text(), r"output handshake with ipc://\S+ failed: (protocol error|no detail)")
        plain.close(0)
        wrong.close(0)
        self.assertEqual(d.stop(), 0)

    def test_connect_input_recovers_after_a_refused_handshake(self):
        # The upstream publisher is a CURVE server whose ZAP handler first refuses the daemon.
        up_pub, up_sec = zmq.curve_keypair()
        allow = {"on": False}
        zap = self.ctx.socket(zmq.REP)
        zap.bind("inproc://zeromq.zap.01")
        import threading
        stop = threading.Event()

        def answer():
            while not stop.is_set():
                if not zap.poll(50):
                    continue
                req = zap.recv_multipart()
                ok = allow["on"]
                zap.send_multipart([req[0], req[1], b"200" if ok else b"400", b"OK" if ok else b"not yet", b"", b""])

        t = threading.Thread(target=answer)
        t.start()
        try:
            up = self.ctx.socket(zmq.PUB)
            up.curve_server = True
            up.curve_secretkey = up_sec
            up.zap_domain = b"upstream"
            port = up.bind_to_random_port("tcp://127.0.0.1")
            cfg = os.path.join(self.tmp, "in.toml")
            with open(cfg, "w") as f:
                f.write(f'[security]\ncurve_input = true\nkey_file = "{self.tmp}/server.key"\n'
                        f'input_server_key = "{up_pub.decode()}"\n')
            d = self.daemon("--config", cfg, inp=f"tcp://127.0.0.1:{port}", bind_input=False)
            sub = ft.Subscriber(self.ctx, d.out)
            c = d.wait_counter("auth_handshake_failed_input", 1, timeout=10)
            self.assertGreaterEqual(c["auth_handshake_failed_input"], 1)
            self.assertIn("input handshake with", d.text())
            self.assertIn("the server refused our key (ZAP status 400)", d.text())
            allow["on"] = True
            got = []
            deadline = time.time() + 10
            seq = 0
            while not got and time.time() < deadline:
                up.send_multipart([b"tha", ft.raw_frame("tha", seq, T0 + seq).SerializeToString()])
                seq += 1
                got = sub.recv(1, timeout=0.2)
            self.assertTrue(got, "the input did not recover once the upstream admitted the daemon")
            # A plain upstream on the same port (protocol error: libzmq ends that session for
            # good), then a CURVE one again: the daemon must find it by itself.
            up.close(0)
            time.sleep(0.2)
            plain = self.ctx.socket(zmq.PUB)
            plain.bind(f"tcp://127.0.0.1:{port}")
            before = d.counters()["auth_handshake_failed_input"]
            c = d.wait_counter("auth_handshake_failed_input", before + 1, timeout=10)
            plain.close(0)
            time.sleep(0.2)
            up = self.ctx.socket(zmq.PUB)
            up.curve_server = True
            up.curve_secretkey = up_sec
            up.zap_domain = b"upstream"
            up.bind(f"tcp://127.0.0.1:{port}")
            got = []
            deadline = time.time() + 10
            while not got and time.time() < deadline:
                up.send_multipart([b"tha", ft.raw_frame("tha", seq, T0 + seq).SerializeToString()])
                seq += 1
                got = sub.recv(1, timeout=0.2)
            self.assertTrue(got, "the input did not recover after a plain upstream")
            sub.close()
            up.close(0)
            self.assertEqual(d.stop(), 0)
        finally:
            stop.set()
            t.join()
            zap.close(0)


class Keygen(unittest.TestCase):
    def setUp(self):
        import tempfile
        self.tmpdir = tempfile.TemporaryDirectory(prefix="fgmcald-keygen-")
        self.tmp = self.tmpdir.name

    def tearDown(self):
        self.tmpdir.cleanup()

    def test_writes_a_pair_with_the_key_0600_and_refuses_to_overwrite_it(self):
        prefix = os.path.join(self.tmp, "server")
        old = os.umask(0)
        try:
            p = keygen("--out", prefix)
        finally:
            os.umask(old)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertEqual(os.stat(prefix + ".key").st_mode & 0o777, 0o600)
        with open(prefix + ".pub") as f:
            self.assertEqual(f.read().strip(), p.stdout.strip())
        with open(prefix + ".key") as f:
            first = f.read()
        again = keygen("--out", prefix)
        self.assertEqual(again.returncode, 1)
        self.assertIn("server.key: exists; not overwritten (--force replaces it)", again.stderr)
        with open(prefix + ".key") as f:
            self.assertEqual(f.read(), first)
        forced = keygen("--out", prefix, "--force")
        self.assertEqual(forced.returncode, 0, forced.stderr)
        with open(prefix + ".key") as f:
            self.assertNotEqual(f.read(), first)
        self.assertEqual(sorted(os.listdir(self.tmp)), ["server.key", "server.pub"])  # no temporaries left

    def test_a_planted_link_is_neither_followed_nor_replaced_without_force(self):
        prefix = os.path.join(self.tmp, "server")
        target = os.path.join(self.tmp, "victim")
        with open(target, "w") as f:
            f.write("precious\n")
        os.symlink(target, prefix + ".key")
        p = keygen("--out", prefix)
        self.assertEqual(p.returncode, 1)
        self.assertIn("server.key: exists (a symbolic link); not overwritten", p.stderr)
        forced = keygen("--out", prefix, "--force")
        self.assertEqual(forced.returncode, 0, forced.stderr)
        with open(target) as f:
            self.assertEqual(f.read(), "precious\n")  # the link was replaced, its target untouched
        self.assertFalse(os.path.islink(prefix + ".key"))
        self.assertEqual(os.stat(prefix + ".key").st_mode & 0o777, 0o600)

    def test_a_full_disk_is_a_failure_with_nothing_left_behind(self):
        prefix = os.path.join(self.tmp, "server")
        p = keygen("--out", prefix, preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (64, 64)))
        self.assertEqual(p.returncode, 1)
        self.assertIn("server.key: write failed: File too large", p.stderr)
        self.assertNotIn("wrote", p.stderr)
        self.assertEqual(os.listdir(self.tmp), [])


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0], "-v", *sys.argv[1:]], warnings="ignore")
