#!/usr/bin/python3
"""fgm-archive's HTTP front end under idle, slow and streaming connections
(issue 28) and its limits, over real sockets on 127.0.0.1: 200 idle and 20
slow (a header byte a second, reopened when closed) connections held open, a
fresh client gets catalog, info and a small data request each within 1 s, in
every one of several rounds, also while 20 clients stream large responses;
431 for a header too large, 503 with Retry-After at capacity, idle keep-alive
connections closed; HAPI 1201 in the HTTP status line of an empty response.

usage: FGMCAL_BUILD=build/release test_http_limits.py [TestClass.test_name]
"""
import http.client
import json
import os
import socket
import sys
import threading
import time
import unittest

sys.path.insert(0, os.path.dirname(__file__))
import archivetest as at  # noqa: E402

T0 = 1.7e9


class HttpLimits(at.ArchiveTestCase):
    PREFIX = "fgm-archive-http-"

    def start(self, *extra, frames=40):
        inp = f"ipc://{self.tmp}/feed"
        pub = at.FramePublisher(self.ctx, inp)
        a = self.archive(inp, *extra)
        pub.wait_subscriber()
        for k in range(frames):
            pub.send(at.ssl_frame(seq=k, t0=T0 + k))
        a.wait_sample_stop("tha_fgh_ssl", T0 + frames - 0.01)
        self.pub = pub
        return a

    def tearDown(self):
        if getattr(self, "pub", None):
            self.pub.close()
        super().tearDown()

    def timed(self, a, path):
        t = time.time()
        c = http.client.HTTPConnection("127.0.0.1", a.port, timeout=10)
        c.request("GET", path)
        r = c.getresponse()
        body = r.read()
        c.close()
        return r.status, time.time() - t, body

    def fresh_client_is_served(self, a, info):
        small = (f"/hapi/data?id=tha_fgh_ssl&time.min={info['startDate']}"
                 f"&time.max={at.iso_us(int((T0 + 0.5) * 1e6))}")
        for path in ("/hapi/catalog", "/hapi/info?id=tha_fgh_ssl", small):
            st, took, _ = self.timed(a, path)
            self.assertEqual(st, 200, path)
            self.assertLess(took, 1.0, f"{path} took {took:.2f} s")

    def streams(self, a, info, n, stop):
        """n clients streaming the whole dataset with a small receive window, reading slowly."""
        big = f"/hapi/data?id=tha_fgh_ssl&time.min={info['startDate']}&time.max={info['stopDate']}"

        def stream():
            while not stop.is_set():
                s = socket.socket()
                s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
                s.connect(("127.0.0.1", a.port))
                s.sendall(f"GET {big} HTTP/1.1\r\nHost: x\r\n\r\n".encode())
                while not stop.is_set():
                    if not s.recv(4096):
                        break
                    time.sleep(0.01)
                s.close()
        threads = [threading.Thread(target=stream) for _ in range(n)]
        for t in threads:
            t.start()
        return threads

    def test_idle_slow_and_streaming_connections_do_not_starve_a_fresh_client(self):
        """Issue 28's "done when": 200 idle, 20 slow and 20 streaming connections open."""
        a = self.start(frames=1500)
        info = json.loads(a.get("/hapi/info?id=tha_fgh_ssl")[2])
        idle = [socket.create_connection(("127.0.0.1", a.port)) for _ in range(200)]
        stop = threading.Event()

        def slow():  # a header one byte a second, reopened when the server closes it
            while not stop.is_set():
                s = socket.create_connection(("127.0.0.1", a.port))
                try:
                    for ch in b"GET /hapi/catalog HTTP/1.1\r\nHost: x\r\n":
                        if stop.wait(1.0):
                            break
                        s.sendall(bytes([ch]))
                except OSError:
                    pass
                s.close()
        slows = [threading.Thread(target=slow) for _ in range(20)]
        for t in slows:
            t.start()
        slows += self.streams(a, info, 20, stop)
        try:
            time.sleep(1.5)
            for _ in range(4):  # every round, not one in three
                self.fresh_client_is_served(a, info)
                time.sleep(0.5)
        finally:
            stop.set()
            for t in slows:
                t.join()
            for s in idle:
                s.close()

    def test_metadata_is_answered_while_20_clients_stream(self):
        # 20 streams as many as the data threads: each holds its worker (a small
        # receive window and a slow reader keep the kernel's buffers from taking
        # the whole response), so only a pool of its own serves metadata.
        a = self.start("--http-threads", "20", frames=1500)
        info = json.loads(a.get("/hapi/info?id=tha_fgh_ssl")[2])
        stop = threading.Event()
        threads = self.streams(a, info, 20, stop)
        try:
            time.sleep(1.0)
            for _ in range(3):
                st, took, _ = self.timed(a, "/hapi/catalog")
                self.assertEqual(st, 200)
                self.assertLess(took, 1.0, f"catalog took {took:.2f} s behind 20 streams")
                st, took, _ = self.timed(a, "/hapi/info?id=tha_fgh_ssl")
                self.assertLess(took, 1.0, f"info took {took:.2f} s behind 20 streams")
                time.sleep(0.3)
        finally:
            stop.set()
            for t in threads:
                t.join()

    def test_limits_are_answered_as_http_expects_and_counted(self):
        a = self.start("--http-max-connections", "30", "--http-idle-timeout", "1", frames=5)
        # 431: a header over 16 KiB.
        s = socket.create_connection(("127.0.0.1", a.port))
        s.sendall(b"GET /hapi/catalog HTTP/1.1\r\nX-Big: " + b"a" * 20000 + b"\r\n\r\n")
        reply = s.recv(100)
        self.assertTrue(reply.startswith(b"HTTP/1.1 431 "), reply)
        s.close()
        # An idle keep-alive connection is closed after --http-idle-timeout.
        s = socket.create_connection(("127.0.0.1", a.port))
        s.sendall(b"GET /hapi/capabilities HTTP/1.1\r\nHost: x\r\n\r\n")
        first = s.recv(65536)
        self.assertTrue(first.startswith(b"HTTP/1.1 200 OK\r\n"), first[:100])
        s.settimeout(5)
        t = time.time()
        while s.recv(65536):
            pass
        self.assertLess(time.time() - t, 3.0)
        s.close()
        # 503 with Retry-After beyond --http-max-connections.
        held = [socket.create_connection(("127.0.0.1", a.port)) for _ in range(30)]
        time.sleep(0.3)
        s = socket.create_connection(("127.0.0.1", a.port))
        s.settimeout(5)
        reply = s.recv(1000)
        self.assertTrue(reply.startswith(b"HTTP/1.1 503 "), reply[:100])
        self.assertIn(b"Retry-After: 2\r\n", reply)
        s.close()
        for h in held:
            h.close()
        time.sleep(0.5)
        self.assertEqual(self.timed(a, "/hapi/catalog")[0], 200)  # back under the limit
        # Logged at most once per 10 s, each line what came since the one before.
        deadline = time.time() + 15
        while time.time() < deadline and " 1 connections refused at capacity (503)" not in a.text():
            time.sleep(0.2)
        self.assertIn(" 1 connections refused at capacity (503)", a.text())
        self.assertIn(" 1 headers too large (431)", a.text())

    def test_an_empty_data_response_says_hapi_1201_in_its_status_line(self):
        a = self.start(frames=3)
        info = json.loads(a.get("/hapi/info?id=tha_fgh_ssl")[2])
        c = http.client.HTTPConnection("127.0.0.1", a.port, timeout=10)
        # A time range inside the dataset's span but between samples' microseconds: no sample.
        t = at.iso_us(int(T0 * 1e6) + 1)
        u = at.iso_us(int(T0 * 1e6) + 2)
        c.request("GET", f"/hapi/data?id=tha_fgh_ssl&time.min={t}&time.max={u}")
        r = c.getresponse()
        body = r.read()
        self.assertEqual((r.status, body), (200, b""))
        self.assertEqual(r.reason, "OK - HAPI 1201 OK - no data for time range")
        c.request("GET", "/hapi/info?id=nope")
        r = c.getresponse()
        r.read()
        self.assertEqual((r.status, r.reason), (404, "Not Found - HAPI 1406 Bad request - unknown dataset id"))
        self.assertIsNotNone(info)
        c.close()


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0]] + sys.argv[1:], verbosity=2)
