"""fgmcald and its service manager, over systemd's notification protocol
(sd_notify(3): datagrams on the AF_UNIX socket named by NOTIFY_SOCKET, the
watchdog enabled by WATCHDOG_USEC), with this test as the manager: READY=1
once the sockets are up, WATCHDOG=1 at least every WatchdogSec while the
worker is alive, STOPPING=1 on SIGTERM; and a worker truly wedged (its thread
stopped with ptrace, the rest of the process running) stops the watchdog and
turns /healthz to 503, where an idle worker does neither.
"""
import ctypes
import os
import re
import signal
import socket
import sys
import threading
import time
import unittest
import urllib.error
import urllib.request

sys.path.insert(0, os.path.dirname(__file__))
import fgmtest as ft  # noqa: E402

WATCHDOG_USEC = 600_000  # WatchdogSec=0.6: systemd kills a service silent for longer

PTRACE_SEIZE, PTRACE_INTERRUPT, PTRACE_DETACH = 0x4206, 0x4207, 17
WALL = 0x40000000


class Manager:
    """The service manager's end of NOTIFY_SOCKET: every datagram with its arrival time."""

    def __init__(self, path):
        self.path = path
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        self.sock.bind(path)
        self.sock.settimeout(0.1)
        self.got = []  # (monotonic time, message)
        self.lock = threading.Lock()
        self.stop = False
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        while not self.stop:
            try:
                data = self.sock.recv(4096)
            except socket.timeout:
                continue
            with self.lock:
                self.got.append((time.monotonic(), data.decode()))

    def kicks(self, since=0.0, until=float("inf")):
        with self.lock:
            return [t for t, m in self.got if "WATCHDOG=1" in m.split("\n") and since <= t < until]

    def wait_for(self, line, timeout):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                for _, m in self.got:
                    if line in m.split("\n"):
                        return m
            time.sleep(0.02)
        raise AssertionError(f"no {line} within {timeout} s; got {self.got}")

    def close(self):
        self.stop = True
        self.thread.join()
        self.sock.close()


class SystemdTest(ft.DaemonTestCase):
    def start(self):
        self.manager = Manager(os.path.join(self.tmp, "notify"))
        self.addCleanup(self.manager.close)
        # --stats-interval 10: nothing else wakes the main loop, so the kicks are its own.
        d = self.daemon("--metrics", "127.0.0.1:0", "--stats-interval", "10",
                        env={"NOTIFY_SOCKET": self.manager.path, "WATCHDOG_USEC": str(WATCHDOG_USEC)})
        m = re.search(r"metrics on http://127\.0\.0\.1:(\d+)/metrics", d.text())
        self.assertIsNotNone(m, d.text())
        self.port = int(m.group(1))
        return d

    def healthz(self):
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{self.port}/healthz", timeout=5) as r:
                return r.status, r.read().decode()
        except urllib.error.HTTPError as e:
            return e.code, e.read().decode()

    def assert_kicked_in_time(self, since, until):
        kicks = self.manager.kicks(since, until)
        self.assertGreaterEqual(len(kicks), (until - since) / (WATCHDOG_USEC / 1e6), kicks)
        gaps = [b - a for a, b in zip([since] + kicks, kicks + [until])]
        self.assertLess(max(gaps), WATCHDOG_USEC / 1e6, f"a watchdog gap of {max(gaps):.3f} s")

    def test_ready_watchdog_and_stopping_reach_the_manager(self):
        d = self.start()
        ready = self.manager.wait_for("READY=1", 5)
        self.assertIn("STATUS=calibrating: input " + d.inp, ready)
        t0 = time.monotonic()
        time.sleep(3.0)  # idle: the worker sleeps, the watchdog is still kicked
        self.assert_kicked_in_time(t0, time.monotonic())
        d.proc.send_signal(signal.SIGTERM)
        self.manager.wait_for("STOPPING=1", 10)
        self.assertEqual(d.proc.wait(30), 0)

    def test_a_wedged_worker_stops_the_watchdog_and_fails_healthz_an_idle_one_does_not(self):
        d = self.start()
        self.manager.wait_for("READY=1", 5)
        t0 = time.monotonic()
        time.sleep(3.0)
        self.assertEqual(self.healthz(), (200, "ok\n"))  # idle for 3 s is not wedged
        self.assert_kicked_in_time(t0, time.monotonic())

        task = f"/proc/{d.proc.pid}/task"
        names = {}
        for t in os.listdir(task):
            with open(f"{task}/{t}/comm") as f:
                names[t] = f.read().strip()
        tid = next((int(t) for t, n in names.items() if n == "fgmcald-worker"), None)
        self.assertIsNotNone(tid, f"no thread named fgmcald-worker: {names}")
        libc = ctypes.CDLL(None, use_errno=True)
        libc.ptrace.argtypes = [ctypes.c_long, ctypes.c_long, ctypes.c_void_p, ctypes.c_void_p]
        # SEIZE + INTERRUPT stops that one thread (no signal to the process):
        # the receiver, the metrics server and main go on, as with a worker stuck in a loop.
        self.assertEqual(libc.ptrace(PTRACE_SEIZE, tid, None, None), 0, os.strerror(ctypes.get_errno()))
        try:
            self.assertEqual(libc.ptrace(PTRACE_INTERRUPT, tid, None, None), 0, os.strerror(ctypes.get_errno()))
            os.waitpid(tid, WALL)
            wedged_at = time.monotonic()
            deadline = wedged_at + 6
            status = self.healthz()
            while status[0] != 503 and time.monotonic() < deadline:
                time.sleep(0.1)
                status = self.healthz()
            self.assertEqual(status, (503, "unhealthy: worker thread has not advanced for 2 s\n"))
            unhealthy_at = time.monotonic()
            time.sleep(1.5)
            self.assertEqual(self.manager.kicks(unhealthy_at), [], "the watchdog was kicked for a wedged worker")
            # The kicks stop no later than the liveness window after the wedge (2 s + one kick).
            last = self.manager.kicks(t0)[-1]
            self.assertLess(last - wedged_at, 2.0 + 2 * WATCHDOG_USEC / 1e6)
        finally:
            libc.ptrace(PTRACE_DETACH, tid, None, None)
        deadline = time.monotonic() + 5
        while self.healthz()[0] != 200 and time.monotonic() < deadline:
            time.sleep(0.1)
        self.assertEqual(self.healthz(), (200, "ok\n"))
        t1 = time.monotonic()
        time.sleep(1.5)
        self.assert_kicked_in_time(t1, time.monotonic())
        self.assertEqual(d.stop(), 0)


if __name__ == "__main__":
    unittest.main()
