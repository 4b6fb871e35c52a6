#!/usr/bin/python3
"""fgm-archive's HTTP front end as an attacker tries it (issue 38), over raw
sockets on 127.0.0.1: response splitting through a decoded CR/LF/NUL,
pipelined requests, lax framing (request smuggling), a request followed by a
half-close, HTTP/1.0 and chunked bodies, the Host rules, absolute-form
targets, a long request line, slow readers against the write limits
(metadata and the live page answered behind 8 slow readers of the page's
script and 32 of a day's CSV; a stalled, a slow and a long stream cut), and
running out of descriptors.

usage: FGMCAL_BUILD=build/release test_http_attacks.py [TestClass.test_name]
"""
import gzip
import json
import os
import resource
import socket
import sys
import threading
import time
import unittest

sys.path.insert(0, os.path.dirname(__file__))
import archivetest as at  # noqa: E402

T0 = 1.7e9


def raw(port, data, timeout=5, shut=False):
    """Sends `data` on a fresh connection and returns everything received until the server closes
    (or `timeout` passes: then what came so far)."""
    s = socket.create_connection(("127.0.0.1", port))
    s.settimeout(timeout)
    try:  # a server refusing at once (503) may have closed already
        s.sendall(data)
        if shut:
            s.shutdown(socket.SHUT_WR)
    except OSError:
        pass
    got = b""
    try:
        while True:
            b = s.recv(65536)
            if not b:
                break
            got += b
    except (socket.timeout, ConnectionResetError):
        pass
    s.close()
    return got


def split_responses(data):
    """Responses with Content-Length, in the order they came: [(status line, headers, body)]."""
    out = []
    while data:
        head, sep, rest = data.partition(b"\r\n\r\n")
        if not sep:
            break
        lines = head.split(b"\r\n")
        hdrs = {}
        for ln in lines[1:]:
            k, _, v = ln.partition(b":")
            hdrs[k.strip().lower().decode()] = v.strip().decode()
        n = int(hdrs.get("content-length", "0"))
        out.append((lines[0].decode(), hdrs, rest[:n]))
        data = rest[n:]
    return out


class HttpAttacks(at.ArchiveTestCase):
    PREFIX = "fgm-archive-attack-"

    def start(self, *extra, frames=5, **kw):
        inp = f"ipc://{self.tmp}/feed"
        self.pub = at.FramePublisher(self.ctx, inp)
        a = self.archive(inp, *extra, **kw)
        self.pub.wait_subscriber()
        for k in range(frames):
            self.pub.send(at.ssl_frame(seq=k, t0=T0 + k))
        a.wait_sample_stop("tha_fgh_ssl", T0 + frames - 0.01)
        return a

    def tearDown(self):
        if getattr(self, "pub", None):
            self.pub.close()
        super().tearDown()

    def assert_status(self, got, status, what):
        self.assertTrue(got.startswith(b"HTTP/1.1 %d " % status), f"{what}: {got[:200]!r}")

    def test_no_control_character_reaches_a_header(self):
        a = self.start()
        forged = b"Content-Length:%200%0d%0a%0d%0aHTTP/1.1%20200%20OK%0d%0aSet-Cookie:%20pwn=1%0d%0a%0d%0a/"
        for target in (b"/hapi%00%0d%0a" + forged, b"/hapi%0d%0a" + forged, b"/hapi/x%0aSet-Cookie:%20pwn=1/",
                       b"/hapi/x%00/", b"/themis/%0d%0aX:%20y/"):
            got = raw(a.port, b"GET " + target + b" HTTP/1.1\r\nHost: x\r\n\r\n")
            self.assert_status(got, 400, target)
            self.assertNotIn(b"pwn", got)
            self.assertEqual(len(split_responses(got)), 1, got)
        # What a redirect's Location holds is percent-encoded.
        got = raw(a.port, b"GET /hapi/a%20b%22c/?x=1 HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
        self.assert_status(got, 301, "trailing slash")
        self.assertIn(b"\r\nLocation: /hapi/a%20b%22c?x=1\r\n", got)

    def test_pipelined_requests_are_answered_in_order_at_once(self):
        a = self.start()
        s = socket.create_connection(("127.0.0.1", a.port))
        s.settimeout(5)
        s.sendall(b"".join(b"GET /hapi/%s HTTP/1.1\r\nHost: x\r\n\r\n" % p for p in (b"about", b"capabilities",
                                                                                         b"catalog")))
        t, got = time.time(), b""
        while len(split_responses(got)) < 3 or len(split_responses(got)[-1][2]) < int(
                split_responses(got)[-1][1].get("content-length", 0)):
            b = s.recv(65536)
            self.assertTrue(b, f"closed after {len(split_responses(got))} responses")
            got += b
        self.assertLess(time.time() - t, 1.0)
        s.close()
        bodies = [json.loads(r[2]) for r in split_responses(got)]
        self.assertIn("id", bodies[0])
        self.assertIn("outputFormats", bodies[1])
        self.assertIn("catalog", bodies[2])

    def test_lax_framing_is_refused_with_400_and_closed(self):
        a = self.start()
        bad = {
            "space before the colon": b"GET /hapi/about HTTP/1.1\r\nHost: x\r\nContent-Length : 5\r\n\r\nGET /",
            "two Content-Lengths": b"GET /hapi/about HTTP/1.1\r\nHost: x\r\nContent-Length: 0\r\n"
                                   b"Content-Length: 38\r\n\r\nGET /hapi/about HTTP/1.1\r\nHost: x\r\n\r\n",
            "a signed Content-Length": b"GET /hapi/about HTTP/1.1\r\nHost: x\r\nContent-Length: +5\r\n\r\nGET /",
            "Content-Length after a bare LF": b"GET /hapi/about HTTP/1.1\r\nHost: x\nContent-Length: 5\r\n\r\nGET /",
            "bare LF line ends": b"GET /hapi/about HTTP/1.1\nHost: x\n\n",
            "obs-fold": b"GET /hapi/about HTTP/1.1\r\nHost: x\r\nX-A: b\r\n c\r\n\r\n",
            "a NUL in a header": b"GET /hapi/about HTTP/1.1\r\nHost: x\r\nX-A: b\x00c\r\n\r\n",
            "a space in the target": b"GET /hapi/about x HTTP/1.1\r\nHost: x\r\n\r\n",
            "an empty method": b" /hapi/about HTTP/1.1\r\nHost: x\r\n\r\n",
            "a lone CR": b"GET /hapi/about HTTP/1.1\r\nHost: x\rX-A: b\r\n\r\n",
        }
        for what, req in bad.items():
            t = time.time()
            got = raw(a.port, req)
            self.assert_status(got, 400, what)
            self.assertEqual(len(split_responses(got)), 1, what)
            self.assertLess(time.time() - t, 2.0, f"{what}: not closed at once")
        # Two equal Content-Lengths are one (RFC 9112 section 6.3).
        got = raw(a.port, b"GET /hapi/about HTTP/1.1\r\nHost: x\r\nContent-Length: 0\r\nContent-Length: 0\r\n"
                          b"Connection: close\r\n\r\n")
        self.assert_status(got, 200, "two equal Content-Lengths")

    def test_a_request_then_a_half_close_is_answered(self):
        a = self.start()
        for _ in range(20):
            got = raw(a.port, b"GET /hapi/catalog HTTP/1.1\r\nHost: x\r\n\r\n", shut=True)
            r = split_responses(got)
            self.assertEqual(len(r), 1, got[:200])
            self.assertIn("catalog", json.loads(r[0][2]))
        # Two pipelined requests, then EOF: both answered, in order.
        got = raw(a.port, b"GET /hapi/about HTTP/1.1\r\nHost: x\r\n\r\nGET /hapi/catalog HTTP/1.1\r\nHost: x\r\n\r\n",
                  shut=True)
        r = split_responses(got)
        self.assertEqual([("id" in json.loads(x[2]), "catalog" in json.loads(x[2])) for x in r],
                         [(True, False), (False, True)])

    def test_http_1_0_is_never_sent_chunked(self):
        a = self.start(frames=20)
        info = json.loads(a.get("/hapi/info?id=tha_fgh_ssl")[2])
        data = f"/hapi/data?id=tha_fgh_ssl&time.min={info['startDate']}&time.max={info['stopDate']}".encode()
        _, _, want = a.get(data.decode())
        self.assertGreater(len(want), 10000)
        for extra, unzip in ((b"", False), (b"Accept-Encoding: gzip\r\n", True)):
            got = raw(a.port, b"GET " + data + b" HTTP/1.0\r\n" + extra + b"\r\n")
            head, _, body = got.partition(b"\r\n\r\n")
            self.assertTrue(head.startswith(b"HTTP/1.1 200 "), head)
            self.assertNotIn(b"transfer-encoding", head.lower())
            self.assertIn(b"connection: close", head.lower())
            self.assertEqual(gzip.decompress(body) if unzip else body, want)
            # The same over HTTP/1.1 is still chunked.
        got = raw(a.port, b"GET " + data + b" HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
        self.assertIn(b"transfer-encoding: chunked", got.partition(b"\r\n\r\n")[0].lower())

    def test_host_rules_absolute_form_and_a_long_request_line(self):
        a = self.start()
        for what, req in (("no Host", b"GET /hapi/about HTTP/1.1\r\n\r\n"),
                          ("two Hosts", b"GET /hapi/about HTTP/1.1\r\nHost: x\r\nHost: y\r\n\r\n"),
                          ("an empty Host", b"GET /hapi/about HTTP/1.1\r\nHost:\r\n\r\n")):
            self.assert_status(raw(a.port, req), 400, what)
        self.assert_status(raw(a.port, b"GET /hapi/about HTTP/1.0\r\n\r\n"), 200, "HTTP/1.0 without Host")
        for target in (b"http://example.org/hapi/about", b"HTTP://example.org:8080/hapi/about"):
            got = raw(a.port, b"GET " + target + b" HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
            self.assert_status(got, 200, target)
            self.assertIn("id", json.loads(split_responses(got)[0][2]))
        got = raw(a.port, b"GET /hapi/about?" + b"a" * 17000 + b" HTTP/1.1\r\nHost: x\r\n\r\n")
        self.assert_status(got, 414, "a 17 KiB request line")

    def slow_reader(self, port, path, stop, rate=130, extra=b""):
        """A client reading `path` at about `rate` bytes/s through a small receive window; returns the thread
        and a list that gets what it read, then None when the server closed."""
        got = []

        def run():
            s = socket.socket()
            s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1024)
            s.connect(("127.0.0.1", port))
            s.settimeout(0.5)
            s.sendall(b"GET " + path + b" HTTP/1.1\r\nHost: x\r\n" + extra + b"\r\n")
            try:
                while not stop.is_set():
                    b = s.recv(max(1, rate // 10))
                    if not b:
                        got.append(None)
                        break
                    got.append(len(b))
                    stop.wait(0.1)
            except OSError:
                got.append(None)
            s.close()
        t = threading.Thread(target=run)
        t.start()
        return t, got

    def test_slow_readers_leave_metadata_and_the_live_page_answered(self):
        a = self.start(frames=1500)
        info = json.loads(a.get("/hapi/info?id=tha_fgh_ssl")[2])
        day = f"/hapi/data?id=tha_fgh_ssl&time.min={info['startDate']}&time.max={info['stopDate']}".encode()
        stop = threading.Event()
        readers = [self.slow_reader(a.port, b"/dygraph.min.js", stop) for _ in range(8)]
        readers += [self.slow_reader(a.port, day, stop) for _ in range(32)]
        try:
            time.sleep(1.5)
            for _ in range(3):
                for path in ("/hapi/catalog", "/", "/hapi/info?id=tha_fgh_ssl"):
                    t = time.time()
                    st, _, _ = a.get(path)
                    self.assertEqual(st, 200, path)
                    self.assertLess(time.time() - t, 1.0, path)
                time.sleep(0.3)
        finally:
            stop.set()
            for t, _ in readers:
                t.join()

    def test_write_limits_end_a_stalled_a_slow_and_a_long_response(self):
        # A day big enough not to fit in loopback's socket buffers (some MB).
        a = self.start("--http-threads", "2", "--http-write-timeout", "2", "--http-min-rate", "5000",
                       "--http-max-stream-seconds", "6", frames=1500)
        info = json.loads(a.get("/hapi/info?id=tha_fgh_ssl")[2])
        day = f"/hapi/data?id=tha_fgh_ssl&time.min={info['startDate']}&time.max={info['stopDate']}".encode()
        stop = threading.Event()
        # Two readers that take nothing hold both data threads only until the write timeout.
        stalled = [self.slow_reader(a.port, day, stop, rate=0) for _ in range(2)]
        t = time.time()
        try:
            time.sleep(0.5)
            st, _, _ = a.get(day.decode())
            self.assertEqual(st, 200)
            self.assertLess(time.time() - t, 8.0, "the stalled readers held the data threads")
            # A reader at 1 kB/s, under --http-min-rate, is cut after a window or two.
            slow = self.slow_reader(a.port, day, stop, rate=1000)
            t = time.time()
            while slow[1][-1:] != [None] and time.time() - t < 10:
                time.sleep(0.1)
            self.assertEqual(slow[1][-1:], [None], f"a reader under the minimum rate was not cut: {sum(filter(None, slow[1]))} B")
            self.assertLess(time.time() - t, 7.0)
            # A reader above it is cut at --http-max-stream-seconds, long before the day is through.
            steady = self.slow_reader(a.port, day, stop, rate=50000)
            t = time.time()
            while steady[1][-1:] != [None] and time.time() - t < 15:
                time.sleep(0.1)
            self.assertEqual(steady[1][-1:], [None], "a stream ran past --http-max-stream-seconds")
            self.assertGreater(time.time() - t, 4.0)
            self.assertLess(time.time() - t, 9.0)
        finally:
            stop.set()
            for th, _ in stalled:
                th.join()
        self.assertEqual(a.get("/hapi/catalog")[0], 200)
        deadline = time.time() + 15
        while time.time() < deadline and "responses ended at a write limit" not in a.text():
            time.sleep(0.2)
        self.assertRegex(a.text(), r" [1-9]\d* responses ended at a write limit")

    def cpu_seconds(self, pid):
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")

    def test_out_of_descriptors_a_fresh_client_is_answered_and_nothing_spins(self):
        def limit():
            resource.setrlimit(resource.RLIMIT_NOFILE, (64, 64))
        a = self.start("--http-max-connections", "1024", preexec_fn=limit)
        self.assertIn("lowered to 32", a.text())
        idle = [socket.create_connection(("127.0.0.1", a.port)) for _ in range(60)]
        time.sleep(0.5)
        c0 = self.cpu_seconds(a.proc.pid)
        time.sleep(2.0)
        self.assertLess(self.cpu_seconds(a.proc.pid) - c0, 0.3, "the server spins")
        got = raw(a.port, b"GET /hapi/catalog HTTP/1.1\r\nHost: x\r\n\r\n", shut=True)
        self.assertTrue(got.startswith(b"HTTP/1.1 503 ") or got.startswith(b"HTTP/1.1 200 "), got[:100])
        for s in idle:
            s.close()
        time.sleep(0.5)
        self.assertEqual(a.get("/hapi/catalog")[0], 200)


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0]] + sys.argv[1:], verbosity=2)
