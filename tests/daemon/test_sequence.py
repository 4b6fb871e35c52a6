#!/usr/bin/python3
"""The source's sequence numbers in fgmcald, end to end over real sockets: a
repeated number is a source restart as much as one going backwards (the
tracker's contract: "went backwards or repeated"), counted, and it restarts
the DAC correction's series, checked against an independent transcription of
the mission's whole-series algorithm (tests/support/mission_ref.py) run on
each piece.

usage: FGMCAL_BUILD=build/release test_sequence.py [TestClass.test_name]
"""
import math
import os
import sys
import unittest

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "support"))
import fgmtest as ft  # noqa: E402
import mission_ref as ref  # noqa: E402
from test_mission import C_CAL, E_CAL, T0_C, series_frames  # noqa: E402


class SequenceTest(ft.DaemonTestCase):
    PREFIX = "fgmcal-sequence-"

    def setUp(self):
        super().setUp()
        for probe, text in (("thc", C_CAL), ("the", E_CAL), ("tha", C_CAL)):
            with open(os.path.join(self.cal_dir, f"{probe}_fgmcal.txt"), "w") as f:
                f.write(text)

    def run_frames(self, frames, *args):
        d = self.daemon(*args)
        sub = ft.Subscriber(self.ctx, d.out)
        pub = ft.Publisher(self.ctx, d.inp)
        for topic, fr in frames:
            pub.send(fr, topic)
        got = sub.recv(len(frames), timeout=30)
        pub.close()
        sub.close()
        self.assertEqual(d.stop(), 0)
        return d, got

    def test_repeated_and_backwards_numbers_are_restarts_and_a_jump_is_a_gap(self):
        seqs = [0, 1, 1, 2, 5, 6, 3, 4]  # a repeat (1), a gap of 2 (2 -> 5), a step back (6 -> 3)
        frames = [("tha", ft.raw_frame(seq=s, t0=1.7e9 + 4 * k)) for k, s in enumerate(seqs)]
        d, got = self.run_frames(frames)
        self.assertEqual([f.sequence for _, f in got], seqs)  # nothing held back
        c = d.counters()
        self.assertEqual(c["tha_seq_resets"], 2)
        self.assertEqual(c["tha_seq_gaps"], 2)
        self.assertEqual(c["tha_seq_gap_events"], 1)

    def test_a_repeated_number_restarts_the_dac_series(self):
        frames, series = series_frames()
        # The second FGH piece of probe C follows with the number of the frame before it
        # repeated, instead of going back to 0: a restart all the same.
        thc = [fr for topic, fr in frames if topic == "thc"]
        first_2 = next(i for i, fr in enumerate(thc) if fr.datatype == 1 and fr.start_time >= T0_C + 60)
        last = thc[first_2 - 1].sequence
        for k, fr in enumerate(thc[first_2:]):
            fr.sequence = last + k
        d, live = self.run_frames(frames, "--profile", "spedas")
        self.assertEqual(d.counters()["thc_seq_resets"], 1)
        got = [(f.bx[i], f.by[i], f.bz[i]) for _, f in live if f.probe == "thc" and f.datatype == 1
               and f.start_time >= T0_C + 60 for i in range(len(f.bx))]
        rows = series["c_fgh_2"]
        want = ref.spedas_apply(ref.parse_cal(C_CAL, 2), rows, 2)
        corr = ref.dac_rows(rows, 2)
        self.assertEqual(len(got), len(rows))
        self.assertGreater(sum(1 for w in want if w[3] & ref.FLAG_DAC), 10, "the piece must need the correction")
        for i, (g, w, row) in enumerate(zip(got, want, rows)):
            if i == len(rows) - 1:
                continue  # the series' last sample: the frame rule (test_mission)
            for c in range(3):
                if math.isnan(w[c]):
                    self.assertTrue(math.isnan(g[c]), i)
                else:
                    self.assertAlmostEqual(g[c], w[c], delta=1e-9, msg=f"sample {i} comp {c} (corr {corr[i]})")


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0], "-v", *sys.argv[1:]], warnings="ignore")
