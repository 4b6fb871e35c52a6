#!/usr/bin/python3
"""fgmcald under the spedas profile, end to end with the real binaries: the
DAC correction's state carried across frames and a source restart, live =
replay = `fgmcal apply` on the raw recording byte for byte, every sample but
the frame-final FGL ones equal to the mission's whole-series result
(tests/support/mission_ref.py), probe E's Bz rule, counters, and the profile
switch in the config file.

usage: FGMCAL_BUILD=build/release test_mission.py [TestClass.test_name]
"""
import math
import os
import struct
import subprocess
import sys
import time
import unittest
import zlib

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "support"))
import fgmtest as ft  # noqa: E402
import mission_ref as ref  # noqa: E402

C_CAL = "2020-01-01T00:00:00Z 0.5 -0.25 1.0 0.02 -0.01 -1.0 0.001 -1.0 0.002 -1.0 0.003 -0.004 3.0\n"
E_CAL = ("2024-05-24T23:00:00Z 0 0 0 1 0 0 0 1 0 0 0 1 3.0 1.0 0.5\n"
         "2024-05-24T23:59:00Z 0 0 0 1 0 0 0 1 0 0 0 1 3.0 2.0 0.25\n")
T0_C = 1.7e9
T0_E = ref.iso_to_unix("2024-05-24T23:59:50Z")  # ten seconds before probe E's Bz becomes unusable


def write_recording(path, frames):
    """A raw recording in the documented format (recording.h), written independently."""
    with open(path, "wb") as f:
        f.write(b"FGMREC\r\n" + struct.pack("<IId", 1, 1, time.time()) + b"\0" * 8)
        for i, (topic, fr) in enumerate(frames):
            payload = fr.SerializeToString()
            t = topic.encode()
            f.write(struct.pack("<IIdH", len(payload), zlib.crc32(t + payload), 1.0 + i, len(t)) + t + payload)


def read_recording(path):
    with open(path, "rb") as f:
        data = f.read()
    profile = data[24:32].rstrip(b"\0").decode()
    pos, out = 32, []
    while pos + 18 <= len(data):
        length, _, _, tlen = struct.unpack_from("<IIdH", data, pos)
        out.append(data[pos + 18 + tlen:pos + 18 + tlen + length])
        pos += 18 + tlen + length
    return profile, out


def series_frames():
    """(topic, RawFrame) list and, per (probe, datatype) series, the whole-series rows.

    Probe C: FGH in 128-sample frames, with a source restart (sequence back to
    0) half way; FGL 16 Hz in 7-sample frames. Probe E: FGL 4 Hz in 5-sample
    frames across 2024-05-25."""
    frames, series = [], {}

    def add(probe, pidx, dt, rate, seconds, t0, per_frame, seq0, start=0.0):
        smooth, meas = ref.perigee_ticks(seconds, pidx, t0=start)
        got = ref.sample(meas, dt, rate)
        n = len(got[0])
        rows = []
        seq = seq0
        for off in range(0, n, per_frame):
            m = min(per_frame, n - off)
            counts = [(got[0][i], got[1][i], got[2][i]) for i in range(off, off + m)]
            fr = ft.raw_frame(probe=probe, seq=seq, t0=t0 + off / rate, rate=rate, datatype=ref_dt[dt], counts=counts,
                              filt=2 if dt == "fgl" else 0)
            frames.append((probe, fr))
            seq += 1
        for i in range(n):
            rows.append(dict(time=t0 + i / rate, type=dt, rate=rate, range=8, mode=0, filter=2 if dt == "fgl" else 0,
                             spin=0.0, b=[got[c][i] for c in range(3)], frame_final=(i % per_frame == per_frame - 1)
                             or i == n - 1))
        return rows

    ref_dt = {"fgl": 0, "fgh": 1, "fge": 2}
    series["c_fgh_1"] = add("thc", 2, "fgh", 128, 6, T0_C, 128, 100)
    series["c_fgl"] = add("thc", 2, "fgl", 16, 40, T0_C + 10, 7, 200)
    series["c_fgh_2"] = add("thc", 2, "fgh", 128, 6, T0_C + 60, 128, 0, start=0.7)  # restart: seq 0
    series["e_fgl"] = add("the", 4, "fgl", 4, 30, T0_E, 5, 10)
    return frames, series


class MissionDaemonTest(ft.DaemonTestCase):
    PREFIX = "fgmcal-mission-"

    def setUp(self):
        super().setUp()
        with open(os.path.join(self.cal_dir, "thc_fgmcal.txt"), "w") as f:
            f.write(C_CAL)
        with open(os.path.join(self.cal_dir, "the_fgmcal.txt"), "w") as f:
            f.write(E_CAL)
        self.frames, self.series = series_frames()

    def run_daemon(self, *args, name="d"):
        d = self.daemon(*args, name=name)
        sub = ft.Subscriber(self.ctx, d.out)
        pub = ft.Publisher(self.ctx, d.inp)
        for topic, fr in self.frames:
            pub.send(fr, topic)
        got = sub.recv(len(self.frames), timeout=30)
        pub.close()
        sub.close()
        self.assertEqual(d.stop(), 0)
        return d, got

    def test_live_replay_and_offline_are_identical_and_match_the_whole_series(self):
        d, live = self.run_daemon("--profile", "spedas")
        self.assertEqual(len(live), len(self.frames))
        for _, f in live:
            self.assertEqual((f.profile, f.filter_model), ("spedas", "spedas"))
        # Per series: every sample equals the mission's whole-series result but
        # the frame-final FGL samples (the frame rule) and the series' last.
        by_key = {"c_fgh_1": [], "c_fgl": [], "c_fgh_2": [], "e_fgl": []}
        for _, f in live:
            key = {("thc", 1): "c_fgh_1" if f.start_time < T0_C + 30 else "c_fgh_2", ("thc", 0): "c_fgl",
                   ("the", 0): "e_fgl"}[(f.probe, f.datatype)]
            for i in range(len(f.bx)):
                by_key[key].append((f.bx[i], f.by[i], f.bz[i], f.flags))
        recs = {"thc": ref.parse_cal(C_CAL, 2), "the": ref.parse_cal(E_CAL, 4)}
        final_diffs = 0
        for key, rows in self.series.items():
            probe = "the" if key.startswith("e") else "thc"
            want = ref.spedas_apply(recs[probe], rows, ref.PROBES.index(probe))
            corr = ref.dac_rows(rows, ref.PROBES.index(probe))
            got = by_key[key]
            self.assertEqual(len(got), len(rows), key)
            corrected = 0
            for i, (g, w, row) in enumerate(zip(got, want, rows)):
                corrected += bool(w[3] & ref.FLAG_DAC)
                may_differ = (row["frame_final"] and row["type"] == "fgl") or i == len(rows) - 1
                for c in range(3):
                    if math.isnan(w[c]):
                        self.assertTrue(math.isnan(g[c]), f"{key} {i}")
                    elif may_differ:
                        if abs(g[c] - w[c]) > 1e-9:
                            final_diffs += 1
                            # ... and only where a jump begins or ends on that sample (on some
                            # count component: the matrix mixes them into every output component)
                            edge = any({corr[k][j] for k in (i - 1, i + 1) if 0 <= k < len(rows)} != {corr[i][j]}
                                       for j in range(3))
                            self.assertTrue(edge, f"{key} sample {i}: differs inside a plateau")
                    else:
                        self.assertAlmostEqual(g[c], w[c], delta=1e-9, msg=f"{key} sample {i} comp {c}")
            self.assertGreater(corrected, 10, f"{key}: the series must need the correction")
        # Probe E's Bz: measured before 2024-05-25, NaN from then on, counted.
        e_bz = by_key["e_fgl"]
        self.assertFalse(math.isnan(e_bz[0][2]))
        self.assertTrue(math.isnan(e_bz[-1][2]))
        c = d.counters()
        self.assertEqual(c["the_bz_unavailable"], sum(1 for r in self.series["e_fgl"]
                                                      if r["time"] >= ref.BZ_UNUSABLE_FROM))
        self.assertGreater(c["thc_dac_jumps"], 10)
        self.assertGreater(c["the_dac_jumps"], 0)
        self.assertEqual(c["thc_seq_resets"], 1)
        self.assertTrue(any(f.flags & ref.FLAG_DAC for _, f in live))
        self.assertTrue(any(f.flags & ref.FLAG_BZ_UNAVAILABLE for _, f in live))
        print(f"\nframe-final FGL components differing from the whole series: {final_diffs}", file=sys.stderr)

        # Offline on the raw recording: byte-identical to live.
        raw = os.path.join(self.tmp, "raw.fgmrec")
        write_recording(raw, self.frames)
        off = os.path.join(self.tmp, "off.fgmrec")
        p = subprocess.run([ft.binary("fgmcal"), "apply", "--cal-dir", self.cal_dir, "--in", raw, "--out", off,
                            "--profile", "spedas", "--spin-tone", "live"], capture_output=True, text=True, timeout=60)
        self.assertEqual(p.returncode, 0, p.stderr)
        profile, offline = read_recording(off)
        self.assertEqual(profile, "spedas")
        live_bytes = [f.SerializeToString() for _, f in live]
        self.assertEqual(offline, live_bytes)
        # Replay at full speed into a fresh daemon: identical again.
        d2 = self.daemon("--profile", "spedas", name="rep")
        sub = ft.Subscriber(self.ctx, d2.out)
        subprocess.run([ft.binary("fgm-replay"), raw, "--output", d2.inp, "--connect", "--speed", "max"],
                       check=True, timeout=60, stderr=subprocess.DEVNULL)
        rep = sub.recv(len(self.frames), timeout=30)
        sub.close()
        self.assertEqual(d2.stop(), 0)
        self.assertEqual([f.SerializeToString() for _, f in rep], live_bytes)

    def test_profile_switch_in_the_config_file(self):
        cfg = os.path.join(self.tmp, "spedas.toml")
        with open(cfg, "w") as f:
            f.write('[calibration]\nprofile = "spedas"\n')
        d, spedas = self.run_daemon("--config", cfg, name="cfg")
        self.assertIn("profile spedas", d.text())
        self.assertIn("DAC correction on", d.text())
        self.assertTrue(all(f.profile == "spedas" for _, f in spedas))
        self.assertTrue(any(f.flags & ref.FLAG_DAC for _, f in spedas))
        # A single key overrides the profile of the same file.
        with open(cfg, "w") as f:
            f.write('[calibration]\nprofile = "spedas"\ndac_correction = false\n')
        d, nodac = self.run_daemon("--config", cfg, name="nodac")
        self.assertIn("DAC correction off", d.text())
        self.assertFalse(any(f.flags & ref.FLAG_DAC for _, f in nodac))
        self.assertTrue(all(f.filter_model == "spedas" for _, f in nodac))
        # The default stays the document's profile.
        d, seed = self.run_daemon(name="seed")
        self.assertTrue(all(f.profile == "seed" and f.filter_model == "seed" for _, f in seed))
        self.assertFalse(any(f.flags & (ref.FLAG_DAC | ref.FLAG_BZ_UNAVAILABLE) for _, f in seed))

    def test_rates_other_than_the_instruments_are_rejected(self):
        d = self.daemon("--profile", "spedas")
        sub = ft.Subscriber(self.ctx, d.out)
        pub = ft.Publisher(self.ctx, d.inp)
        pub.send(ft.raw_frame(probe="thc", seq=1, rate=64.0, datatype=1), "thc")
        pub.send(ft.raw_frame(probe="thc", seq=2, rate=0.0, datatype=1), "thc")  # 0: from the data type
        pub.send(ft.raw_frame(probe="thc", seq=3, rate=1e-300, datatype=0), "thc")  # absurd but finite
        pub.send(ft.raw_frame(probe="thc", seq=4, rate=10.0, datatype=0), "thc")
        pub.send(ft.raw_frame(probe="thc", seq=5, rate=512.0, datatype=0), "thc")
        got = sub.recv(2, timeout=10)
        self.assertEqual([f.sequence for _, f in got], [2, 5])
        c = d.wait_counter("reject_bad_rate", 3)
        self.assertEqual(c["reject_bad_rate"], 3)
        pub.close()
        sub.close()
        self.assertEqual(d.stop(), 0)
        self.assertIn("fgh claims 64 Hz; it is always 128 Hz", d.text())


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0], "-v", *sys.argv[1:]], warnings="ignore")
