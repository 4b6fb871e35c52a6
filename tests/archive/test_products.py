"""fgm-archive with fgmcald's products: GSE and GSM frames stored as
th?_fg?_gse / th?_fg?_gsm and spin fits as th?_fgs_dsl / _gse / _gsm, each
served over HAPI with its coordinateSystemName and the published values bit
for bit."""
import json
import math
import os
import struct
import sys
import time
import unittest

import zmq

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "daemon"))
import archivetest as at  # noqa: E402
from archivetest import fgmtest  # noqa: E402

T0 = 1_553_040_000.0  # 2019-03-20


class ArchiveProductsTest(at.ArchiveTestCase):
    def test_gse_gsm_frames_and_spin_fits_are_served_as_the_mission_names_them(self):
        fgmtest.write_cal(os.path.join(self.cal_dir, "tha_fgmcal.txt"),
                          [("2019-01-01T00:00:00Z", (0.5, -0.25, 1.0), None, 3.0, "")])
        att = os.path.join(self.tmp, "att.csv")
        with open(att, "w") as f:
            f.write("time,spinras,spindec\n")
            for k in range(5):
                f.write(f"{T0 - 60 + 60 * k},{30 + 0.1 * k},{60 - 0.05 * k}\n")
        cfg = os.path.join(self.tmp, "p.toml")
        with open(cfg, "w") as f:
            f.write(f'[output]\ncoordinates = ["ssl", "gse", "gsm"]\nspin_fits = true\n[attitude]\nfile = "{att}"\n')
        d = self.daemon("--config", cfg)
        sub = self.ctx.socket(zmq.SUB)
        sub.setsockopt(zmq.SUBSCRIBE, b"")
        sub.connect(d.out)
        a = self.archive(d.out)
        time.sleep(0.5)
        pub = fgmtest.Publisher(self.ctx, d.inp)
        n_frames, per = 12, 64
        for k in range(n_frames):  # 16 Hz, 4 s frames, a spinning field
            t0 = T0 + k * per / 16.0
            counts = [(int(20000 * math.cos(2 * math.pi * (t0 + i / 16.0 - T0) / 3.0)),
                       int(20000 * math.sin(2 * math.pi * (t0 + i / 16.0 - T0) / 3.0)), 3000) for i in range(per)]
            fr = fgmtest.raw_frame(seq=k, t0=t0, rate=16.0, counts=counts)
            fr.sun_pulse_time = T0 + 3.0 * math.floor((t0 - T0) / 3.0)
            pub.send(fr, "tha")
        got = {}
        deadline, last = time.time() + 20, time.time()
        while time.time() < deadline and time.time() - last < 1.0:
            if sub.poll(50):
                topic, payload = sub.recv_multipart()
                got.setdefault(topic.decode(), []).append(payload)
                last = time.time()
        fits = [fgmtest.fgm_pb2.SpinFit.FromString(p) for p in got["fgs/tha"]]
        self.assertGreater(len(fits), 10)
        self.assertEqual(len(got["gsm/tha"]), n_frames)
        a.wait_frames("tha_fgs_gsm", len(fits))
        a.wait_frames("tha_fgl_gsm", n_frames)
        st, _, body = a.get("/hapi/catalog")
        ids = {c["id"] for c in json.loads(body)["catalog"]}
        self.assertTrue({"tha_fgl_ssl", "tha_fgl_gse", "tha_fgl_gsm", "tha_fgs_dsl", "tha_fgs_gse",
                         "tha_fgs_gsm"} <= ids, ids)
        for ds, system in (("tha_fgl_gse", "GSE"), ("tha_fgs_gsm", "GSM"), ("tha_fgs_dsl", "DSL")):
            st, _, body = a.get(f"/hapi/info?dataset={ds}")
            b = [p for p in json.loads(body)["parameters"] if p["name"] == "B"][0]
            self.assertEqual(b["coordinateSystemName"], system)
        info = json.loads(a.get("/hapi/info?dataset=tha_fgs_gsm")[2])
        self.assertIn("spin fits", info["description"])
        start, stop = info["startDate"], info["stopDate"]
        st, _, body = a.get(f"/hapi/data?dataset=tha_fgs_gsm&start={start}&stop={stop}&format=binary")
        rec = struct.Struct("<27s3dii")
        self.assertEqual(len(body), rec.size * len(fits))
        for k, m in enumerate(sorted(fits, key=lambda m: m.time)):
            t, bx, by, bz, _, cal = rec.unpack_from(body, k * rec.size)
            self.assertEqual(t.decode(), at.iso_us(round(m.time * 1e6)))
            self.assertEqual(struct.pack("<3d", bx, by, bz), struct.pack("<3d", *m.gsm))
            self.assertEqual(cal, m.cal_version)
        pub.close()
        sub.close()
        a.stop()
        self.assertIn(f"and {len(fits)} spin fits", a.text())


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0]] + sys.argv[1:], verbosity=2)
