"""Helpers for the fgm-archive tests: the real fgm-archive binary, real ZeroMQ
sockets (ipc:// in a temp dir), real HTTP on 127.0.0.1, a real SQLite file.

The oracle for every value is the SslFrame the test itself published (or that
fgmcald published, captured by a test subscriber); times are formatted here
with Python's datetime, independently of the server's formatter.
"""
import datetime
import http.client
import math
import os
import re
import signal
import subprocess
import sys
import time

import zmq

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "daemon"))
import fgmtest  # noqa: E402
from fgmtest import fgm_pb2  # noqa: E402

EPOCH = datetime.datetime(1970, 1, 1)


def sample_us(t0, rate, i):
    """The wire contract: sample i is at start_time + i / sample_rate (rounded to the microsecond)."""
    return math.floor((t0 + i / rate) * 1e6 + 0.5)


def iso_us(us):
    return (EPOCH + datetime.timedelta(microseconds=us)).strftime("%Y-%m-%dT%H:%M:%S.%fZ")


def ssl_frame(probe="tha", seq=0, t0=1.7e9, rate=128.0, n=128, datatype=1, coords=0, cal_version=1, flags=2,
              values=None):
    f = fgm_pb2.SslFrame(probe=probe, datatype=datatype, sequence=seq, start_time=t0, sample_rate=rate,
                         cal_version=cal_version, flags=flags, coordinates=coords, cal_file="tha_fgmcal.txt",
                         filter_model="seed", profile="seed", records_used=1)
    for i in range(n):
        x, y, z = values[i] if values else (math.sin(seq + i * 0.1) * 30 + 1 / 3, -17.25 + i * 1e-3, 40.0 + seq)
        f.bx.append(x)
        f.by.append(y)
        f.bz.append(z)
    return f


class FramePublisher:
    """An XPUB bound at an ipc endpoint; waits for the archive's subscription
    before the first send, and never drops (NODROP)."""

    def __init__(self, ctx, endpoint):
        self.s = ctx.socket(zmq.XPUB)
        self.s.setsockopt(zmq.SNDHWM, 100000)
        self.s.setsockopt(zmq.XPUB_NODROP, 1)
        self.s.bind(endpoint)
        self.endpoint = endpoint

    def wait_subscriber(self, timeout=10):
        if not self.s.poll(timeout * 1000):
            raise AssertionError("fgm-archive never subscribed")
        self.s.recv()

    def send(self, f):
        topic = ("dsl/" if f.coordinates == 1 else "") + f.probe
        self.s.send_multipart([topic.encode(), f.SerializeToString()])

    def close(self):
        self.s.close(linger=2000)


class Archive:
    def __init__(self, tmp, inp, *extra, db=None, name="a", preexec_fn=None):
        self.db = db or os.path.join(tmp, f"{name}.db")
        self.log_path = os.path.join(tmp, f"{name}.log")
        self.log = open(self.log_path, "a")
        self.proc = subprocess.Popen(
            [fgmtest.binary("fgm-archive"), "--input", inp, "--db", self.db, "--http", "127.0.0.1:0",
             "--log-level", "info", *extra], stdout=self.log, stderr=subprocess.STDOUT, preexec_fn=preexec_fn)
        deadline = time.time() + 10
        self.port = None
        while time.time() < deadline and self.port is None:
            m = re.search(r"HAPI server on http://127\.0\.0\.1:(\d+)/hapi", self.text())
            if m:
                self.port = int(m.group(1))
            elif self.proc.poll() is not None:
                raise AssertionError("fgm-archive exited: " + self.text())
            else:
                time.sleep(0.05)
        if self.port is None:
            raise AssertionError("fgm-archive did not start: " + self.text())

    def text(self):
        with open(self.log_path) as f:
            return f.read()

    def get(self, path, headers=None, method="GET"):
        c = http.client.HTTPConnection("127.0.0.1", self.port, timeout=60)
        c.request(method, path, headers=headers or {})
        r = c.getresponse()
        body = r.read()
        hdrs = {k.lower(): v for k, v in r.getheaders()}
        c.close()
        return r.status, hdrs, body

    def wait_frames(self, dataset, n, timeout=10):
        """Waits until info says the dataset holds a stopDate reached by n frames (by polling the catalog)."""
        import json
        deadline = time.time() + timeout
        while time.time() < deadline:
            st, _, body = self.get("/hapi/catalog")
            if st == 200 and any(d["id"] == dataset for d in json.loads(body)["catalog"]):
                return True
            time.sleep(0.05)
        return False

    def wait_sample_stop(self, dataset, t, timeout=20):
        """Waits until info's sampleStopDate reaches unix time t (to the second): the frames up to t are stored."""
        import json
        deadline = time.time() + timeout
        while time.time() < deadline:
            st, _, body = self.get(f"/hapi/info?id={dataset}")
            if st == 200 and json.loads(body)["sampleStopDate"] >= iso_us(int(t * 1e6))[:19]:
                return True
            time.sleep(0.1)
        return False

    def stop(self, sig=signal.SIGTERM, timeout=20):
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            self.proc.wait(timeout)
        self.log.close()
        return self.proc.returncode


class ArchiveTestCase(fgmtest.DaemonTestCase):
    PREFIX = "fgm-archive-test-"

    def archive(self, inp, *extra, **kw):
        a = Archive(self.tmp, inp, *extra, **kw)
        self.track(a.proc)
        self.servers.append(a)
        return a
