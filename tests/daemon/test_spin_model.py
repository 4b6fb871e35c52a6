#!/usr/bin/python3
"""The mission's spin model in fgmcald (issue 35 step 4): archived L1 replayed by
`fgm-replay` into fgmcald with `spin_model.file` = the day's state CDF and
`spin_model.source = "model"` gets DSL, GSE, GSM and spin fits, and they equal
`fgmcal apply --state` on the same frames bit for bit (the raw recording of
what fgm-replay sent), and `fgmcal apply --state` on the L1 file itself to
within what the frames' clock (start + i / rate against the L1 times, < 1e-7 s)
allows. The state files are written by tests/support/state_cdf.py. A bad state
file keeps the model in service (logged, counted); one at start-up stops it.

usage: FGMCAL_BUILD=build/release test_spin_model.py [TestClass.test_name]
"""
import json
import math
import os
import signal
import subprocess
import sys
import time
import unittest

import zmq

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "support"))
import cdf_py  # noqa: E402
import fgmtest as ft  # noqa: E402
import state_cdf  # noqa: E402
from test_l1_replay import CAL, T0, L1Replay, l1_data  # noqa: E402
from test_products import collect, same  # noqa: E402


def fields(line):
    return [float(v) for v in line.strip().split(",")]


class SpinModelDaemon(ft.DaemonTestCase):
    PREFIX = "fgmcal-spinmodel-"

    def setUp(self):
        super().setUp()
        self.cal = os.path.join(self.cal_dir, "tha_fgmcal.txt")
        with open(self.cal, "w") as f:
            f.write(CAL)
        syn = state_cdf.synth_segments(T0 - 1800.0 + 0.37, T0 + 3600.0, period=3.04, spin_down=0.02, seed=5,
                                       gaps=[(T0 + 20.0, T0 + 31.0)])
        ras = [(T0 - 1800.0 + 60.0 * i, 250.0 + 0.002 * i) for i in range(100)]
        dec = [(t, 62.0 - 0.001 * i) for i, (t, _) in enumerate(ras)]
        self.state = os.path.join(self.tmp, "tha_l1_state_20070301.cdf")
        state_cdf.write_state(self.state, "a", syn.segments, correction=[(T0 - 100.0, 0.3), (T0 + 900.0, -0.2)],
                              spinras=ras, spindec=dec)
        self.l1 = os.path.join(self.tmp, "tha_l1_fgm_20070301_v01.cdf")
        w = cdf_py.Writer()
        for dt in ("fgl", "fgh"):
            times, counts, heds, hed_times = l1_data(dt)
            w.var(f"tha_{dt}", cdf_py.CDF_INT4, [3], counts)
            w.var(f"tha_{dt}_time", cdf_py.CDF_DOUBLE, [], [[x] for x in times])
            w.var(f"tha_{dt}_hed", cdf_py.CDF_UINT1, [16], heds)
            w.var(f"tha_{dt}_hed_time", cdf_py.CDF_DOUBLE, [], [[x] for x in hed_times])
        w.write(self.l1)

    start, stop = L1Replay.start, L1Replay.stop  # a process tracked by the fixture; SIGTERM and exit 0

    def replay_to(self, endpoint):
        p = subprocess.run([ft.binary("fgm-replay"), self.l1, "--output", endpoint, "--connect", "--speed", "max"],
                           capture_output=True, text=True, timeout=60)
        self.assertEqual(p.returncode, 0, p.stderr)

    def config(self, state):
        path = os.path.join(self.tmp, "spin_model.toml")
        with open(path, "w") as f:
            f.write('[output]\ncoordinates = ["ssl", "dsl", "gse", "gsm"]\nspin_fits = true\n'
                    f'[attitude]\nfile = "{self.state}"\n[spin_model]\nfile = "{state}"\nsource = "model"\n'
                    '[calibration]\nreload_poll_ms = 50\n')
        return path

    def test_replayed_l1_gets_every_product_and_equals_apply_state(self):
        # What fgm-replay sends, recorded: the offline run takes the very same frames.
        raw = os.path.join(self.tmp, "raw.fgmrec")
        r = self.start(ft.binary("fgm-record"), "--input", f"ipc://{self.tmp}/raw", "--bind", "--out", raw,
                       "--kind", "raw")
        time.sleep(0.3)
        self.replay_to(f"ipc://{self.tmp}/raw")
        time.sleep(0.5)
        self.stop(r)
        inp, out = f"ipc://{self.tmp}/in", f"ipc://{self.tmp}/out"
        stats = os.path.join(self.tmp, "stats.json")
        d = self.start(ft.binary("fgmcald"), "--config", self.config(self.state), "--input", inp, "--input-bind",
                       "--output", out, "--cal-dir", self.cal_dir, "--stats-interval", "60", "--stats-file", stats)
        ctx = zmq.Context()
        sub = ctx.socket(zmq.SUB)
        sub.setsockopt(zmq.RCVHWM, 1000000)
        sub.setsockopt(zmq.SUBSCRIBE, b"")
        sub.connect(out)
        time.sleep(0.5)
        self.replay_to(inp)
        got = collect(sub)
        sub.close()
        ctx.destroy(linger=0)
        self.stop(d)
        by_topic = {}
        for topic, payload in got:
            by_topic.setdefault(topic, []).append(payload)
        live = {}
        for t in ("dsl/tha", "gse/tha", "gsm/tha"):
            rows = []
            for payload in by_topic.get(t, []):
                f = ft.fgm_pb2.SslFrame.FromString(payload)
                dt = ("fgl", "fgh", "fge")[f.datatype]
                rows += [(dt, f.start_time + i / f.sample_rate, f.bx[i], f.by[i], f.bz[i]) for i in range(len(f.bx))]
            live[t] = rows
        self.assertGreater(len(live["dsl/tha"]), 3000, "DSL from the model")
        fits = [ft.fgm_pb2.SpinFit.FromString(p) for p in by_topic.get("fgs/tha", [])]
        self.assertGreater(len(fits), 20, "spin fits from the model")
        with open(stats) as f:
            counters = json.load(f)
        self.assertEqual(counters["spin_model_frames"], len(by_topic["tha"]), counters)
        self.assertEqual(counters["spin_model_version"], 1)
        # Offline on the recording of the same frames, with the same state file: bit for bit.
        off, fgs = os.path.join(self.tmp, "off.csv"), os.path.join(self.tmp, "fgs.csv")
        p = subprocess.run([ft.binary("fgmcal"), "apply", "--cal-dir", self.cal_dir, "--in", raw, "--out", off,
                            "--state", self.state, "--coordinates", "dsl,gse,gsm", "--attitude", self.state,
                            "--spin-fits", fgs], capture_output=True, text=True, timeout=60)
        self.assertEqual(p.returncode, 0, p.stderr)
        with open(off) as f:
            header = f.readline().strip().split(",")
            rows = [line.strip().split(",") for line in f]
        k = header.index("bx_dsl")
        self.assertEqual(len(rows), len(live["dsl/tha"]))
        for i, r in enumerate(rows):
            for j, t in enumerate(("dsl/tha", "gse/tha", "gsm/tha")):
                for c in range(3):
                    self.assertTrue(same(float(r[k + 3 * j + c]), live[t][i][2 + c]), (i, t, c, r, live[t][i]))
        with open(fgs) as f:
            f.readline()
            off_fits = [fields(line) for line in f]
        for name in sorted(os.listdir(self.tmp)):
            if name.startswith("fgs_"):
                with open(os.path.join(self.tmp, name)) as f:
                    off_fits += [fields(line) for line in f.readlines()[1:]]
        live_fits = [[m.time, m.bx, m.by, m.bz, m.a, m.sigma, m.npoints] + list(m.gse) + list(m.gsm) for m in fits]
        # Two series (FGL, FGH) share the model's spins: compared as multisets of exact values.
        def key(v):
            return tuple(repr(float(x)) for x in v)
        self.assertEqual(sorted(map(key, off_fits)), sorted(map(key, live_fits)))
        # Offline on the L1 file itself: the same products to the frames' clock (< 1e-7 s; 1.3e-5 deg of phase).
        for dt in ("fgl", "fgh"):
            csv = os.path.join(self.tmp, f"l1_{dt}.csv")
            q = subprocess.run([ft.binary("fgmcal"), "apply", "--cal", self.cal, "--in", self.l1, "--datatype", dt,
                                "--state", self.state, "--coordinates", "dsl", "--out", csv],
                               capture_output=True, text=True, timeout=60)
            self.assertEqual(q.returncode, 0, q.stderr)
            with open(csv) as f:
                h = f.readline().strip().split(",")
                l1_rows = [fields(line) for line in f]
            mine = [x for x in live["dsl/tha"] if x[0] == dt]
            self.assertEqual(len(mine), len(l1_rows), dt)
            worst = 0.0
            for row, x in zip(l1_rows, mine):
                self.assertLessEqual(abs(row[0] - x[1]), 1e-7)
                b = math.sqrt(sum(v * v for v in row[h.index("bx_dsl"):h.index("bx_dsl") + 3]))
                for c in range(3):
                    a = row[h.index("bx_dsl") + c]
                    if not math.isnan(a):
                        worst = max(worst, abs(a - x[2 + c]) / max(b, 1e-9))
            print(f"\n{dt}: live DSL against apply --state on the L1 file: worst {worst:.3g} of |B|", file=sys.stderr)
            self.assertLess(worst, 1e-6, dt)

    def test_a_bad_state_file_is_refused_at_start_and_kept_out_on_reload(self):
        bad = os.path.join(self.tmp, "tha_l1_state_bad.cdf")
        with open(bad, "wb") as f:
            f.write(b"not a CDF at all")
        p = subprocess.run([ft.binary("fgmcald"), "--config", self.config(bad), "--input", f"ipc://{self.tmp}/i",
                            "--output", f"ipc://{self.tmp}/o", "--cal-dir", self.cal_dir],
                           capture_output=True, text=True, timeout=30)
        self.assertNotEqual(p.returncode, 0)
        self.assertIn(bad, p.stderr)
        self.assertIn("spin_model.file", p.stderr)
        # Running on a good file, the file turns bad: the model in service stays, the failure is counted.
        live = os.path.join(self.tmp, "live_state.cdf")
        with open(self.state, "rb") as f, open(live, "wb") as g:
            g.write(f.read())
        stats = os.path.join(self.tmp, "stats2.json")
        d = subprocess.Popen([ft.binary("fgmcald"), "--config", self.config(live), "--input", f"ipc://{self.tmp}/i2",
                              "--output", f"ipc://{self.tmp}/o2", "--cal-dir", self.cal_dir, "--stats-interval",
                              "0.2", "--stats-file", stats], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                             text=True)
        self.procs.append(d)
        time.sleep(0.8)
        with open(live, "wb") as g:
            g.write(b"truncated")
        deadline = time.time() + 10
        counters = {}
        while time.time() < deadline:
            time.sleep(0.2)
            try:
                with open(stats) as f:
                    counters = json.load(f)
            except (OSError, ValueError):
                continue
            if counters.get("spin_model_reloads_failed", 0) >= 1:
                break
        d.send_signal(signal.SIGTERM)
        _, err = d.communicate(timeout=30)
        self.assertEqual(counters.get("spin_model_reloads_failed"), 1, counters)
        self.assertEqual(counters.get("spin_model_version"), 1, counters)
        self.assertIn("keeping the version in service", err)
        self.assertIn(live, err)


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0]] + sys.argv[1:], verbosity=2)
