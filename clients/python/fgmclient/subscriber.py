"""Subscriber: yields fgmcald's SslFrames as numpy Frames (and, on fgs/ topics, SpinFits)."""
import os
import stat
import sys
import time

import zmq
import zmq.utils.monitor

from .frames import frame_from_ssl, spin_fit_from_payload

FIRST_RETRY, LONGEST_RETRY = 1.0, 30.0  # seconds, as the C++ clients (include/fgmcal/curve_client.h)
_HANDSHAKE_FAILED = (zmq.EVENT_HANDSHAKE_FAILED_NO_DETAIL | zmq.EVENT_HANDSHAKE_FAILED_PROTOCOL
                     | zmq.EVENT_HANDSHAKE_FAILED_AUTH)


def load_server_key(path):
    """The daemon's PREFIX.pub (one Z85 key; a key file's `public = "..."` is taken too)."""
    with open(path) as f:
        for line in f:
            line = line.strip()
            if not line or line.startswith("#") or line.startswith("secret"):
                continue
            if line.startswith("public"):
                line = line.split('"')[1]
            if len(line) != 40:
                raise ValueError(f"{path}: not a 40-character Z85 public key (expected the daemon's PREFIX.pub)")
            return line.encode()
    raise ValueError(f"{path}: empty (expected the daemon's PREFIX.pub from `fgmcald keygen`)")


def load_client_key(path):
    """(public, secret) of a PREFIX.key from `fgmcald keygen`; refused when group or others may read it."""
    mode = stat.S_IMODE(os.stat(path).st_mode)
    if mode & 0o077:
        raise PermissionError(f"{path}: mode {mode:04o} lets others read the secret key; chmod 600 it")
    keys = {}
    with open(path) as f:
        for line in f:
            name, _, value = line.partition("=")
            if name.strip() in ("public", "secret") and '"' in value:
                keys[name.strip()] = value.split('"')[1].encode()
    if len(keys.get("public", b"")) != 40 or len(keys.get("secret", b"")) != 40:
        raise ValueError(f"{path}: public and secret must be 40-character Z85 keys")
    return keys["public"], keys["secret"]


class Subscriber:
    """Iterates over frames from fgmcald.

    probes: topics, e.g. ["tha"] (SSL), ["dsl/tha"], ["gse/tha"], ["gsm/tha"] (frames) or
    ["fgs/tha"] (spin fits, yielded as SpinFit); default: every topic.
    timeout: stop iterating after this many seconds without a frame (None = never).
    duration: stop after this many seconds (None = never).
    server_key, client_key: paths of the daemon's PREFIX.pub and this client's PREFIX.key
    (`fgmcald keygen`) when the daemon runs with curve_output; both or neither.
    Sequence gaps per topic are counted in .gaps (PUB/SUB loses silently). A refused
    CURVE handshake is counted in .handshake_failures, said on stderr, and followed by a
    new connection 1 s later (then 2, 4, ... 30 s): libzmq itself never tries again.
    """

    def __init__(self, endpoint="tcp://127.0.0.1:7601", probes=None, timeout=None, duration=None, ctx=None,
                 server_key=None, client_key=None):
        if (server_key is None) != (client_key is None):
            raise ValueError("server_key and client_key go together (the daemon's .pub, this client's .key)")
        self.ctx = ctx or zmq.Context.instance()
        self.endpoint = endpoint
        self.sock = self.ctx.socket(zmq.SUB)
        self.sock.setsockopt(zmq.RCVHWM, 100000)
        if server_key is not None:
            self.sock.curve_serverkey = load_server_key(server_key)
            self.sock.curve_publickey, self.sock.curve_secretkey = load_client_key(client_key)
        for p in probes or [""]:
            self.sock.setsockopt(zmq.SUBSCRIBE, p.encode())
        self.monitor = self.sock.get_monitor_socket(_HANDSHAKE_FAILED | zmq.EVENT_HANDSHAKE_SUCCEEDED)
        self.sock.connect(endpoint)
        self.timeout, self.duration = timeout, duration
        self.gaps = {}
        self.handshake_failures = 0
        self.reconnects = 0
        self._last = {}
        self._retry_at = None
        self._delay = FIRST_RETRY

    def _watch(self):
        while self.monitor.poll(0):
            e = zmq.utils.monitor.recv_monitor_message(self.monitor)
            if e["event"] & _HANDSHAKE_FAILED:
                self.handshake_failures += 1
                if self._retry_at is None:
                    why = "the server refused our key" if e["event"] == zmq.EVENT_HANDSHAKE_FAILED_AUTH else \
                        f"protocol error {e['value']} (a wrong server key?)"
                    print(f"fgmclient: handshake with {e['endpoint'].decode()} failed: {why}; connecting again in "
                          f"{self._delay:g} s", file=sys.stderr)
                    self._retry_at = time.time() + self._delay
                    self._delay = min(LONGEST_RETRY, 2 * self._delay)
            elif e["event"] == zmq.EVENT_HANDSHAKE_SUCCEEDED:
                self._delay, self._retry_at = FIRST_RETRY, None
        if self._retry_at is not None and time.time() >= self._retry_at:
            self._retry_at = None
            try:
                self.sock.disconnect(self.endpoint)
            except zmq.ZMQError:
                pass  # the failed session is gone already
            self.sock.connect(self.endpoint)
            self.reconnects += 1

    def __iter__(self):
        start = last = time.time()
        while True:
            now = time.time()
            if self.duration is not None and now - start > self.duration:
                return
            if self.timeout is not None and now - last > self.timeout:
                return
            self._watch()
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
        self.sock.disable_monitor()
        self.monitor.close(linger=0)
        self.sock.close(linger=0)
