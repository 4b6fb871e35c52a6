"""Subscriber: yields fgmcald's SslFrames as numpy Frames (and, on fgs/ topics, SpinFits)."""
import time

import zmq

from .frames import frame_from_ssl, spin_fit_from_payload


class Subscriber:
    """Iterates over frames from fgmcald.

    probes: topics, e.g. ["tha"] (SSL), ["dsl/tha"], ["gse/tha"], ["gsm/tha"] (frames) or
    ["fgs/tha"] (spin fits, yielded as SpinFit); default: every topic.
    timeout: stop iterating after this many seconds without a frame (None = never).
    duration: stop after this many seconds (None = never).
    Sequence gaps per topic are counted in .gaps (PUB/SUB loses silently).
    """

    def __init__(self, endpoint="tcp://127.0.0.1:7601", probes=None, timeout=None, duration=None, ctx=None):
        self.ctx = ctx or zmq.Context.instance()
        self.sock = self.ctx.socket(zmq.SUB)
        self.sock.setsockopt(zmq.RCVHWM, 100000)
        for p in probes or [""]:
            self.sock.setsockopt(zmq.SUBSCRIBE, p.encode())
        self.sock.connect(endpoint)
        self.timeout, self.duration = timeout, duration
        self.gaps = {}
        self._last = {}

    def __iter__(self):
        start = last = time.time()
        while True:
            now = time.time()
            if self.duration is not None and now - start > self.duration:
                return
            if self.timeout is not None and now - last > self.timeout:
                return
            if not self.sock.poll(100):
                continue
            parts = self.sock.recv_multipart()
            topic = parts[0].decode() if len(parts) == 2 else ""
            if topic.startswith("fgs/"):  # a spin fit, not a frame (no sequence)
                last = time.time()
                yield spin_fit_from_payload(parts[-1], topic)
                continue
            f = frame_from_ssl(parts[-1], topic)
            prev = self._last.get(f.topic)
            if prev is not None and f.sequence > prev + 1:
                self.gaps[f.topic] = self.gaps.get(f.topic, 0) + f.sequence - prev - 1
            self._last[f.topic] = f.sequence
            last = time.time()
            yield f

    def close(self):
        self.sock.close(linger=0)
