"""fgm-archive ingest: live from fgmcald, import of recordings, retention,
kill -9, and ingest while 20 clients stream large requests.
"""
import json
import os
import sqlite3
import struct
import subprocess
import sys
import threading
import time
import unittest

sys.path.insert(0, os.path.dirname(__file__))
import archivetest as at  # noqa: E402
from archivetest import fgmtest  # noqa: E402

T0 = 1_800_000_000.0


def frame_count(db):
    c = sqlite3.connect(db)
    try:
        return c.execute("SELECT count(*) FROM frames").fetchone()[0]
    finally:
        c.close()


class IngestTest(at.ArchiveTestCase):
    def info(self, a, ds):
        st, _, b = a.get(f"/hapi/info?dataset={ds}")
        return json.loads(b) if st == 200 else None

    def test_daemon_frames_are_queryable_within_a_second_bit_for_bit(self):
        fgmtest.write_cal(os.path.join(self.cal_dir, "tha_fgmcal.txt"),
                          [("2020-01-01T00:00:00Z", (1.5, -2.0, 0.25), None, 3.0, "")])
        d = self.daemon()
        sub = fgmtest.Subscriber(self.ctx, d.out)
        a = self.archive(d.out)
        time.sleep(0.5)  # both subscriptions in place
        pub = fgmtest.Publisher(self.ctx, d.inp)
        lat = []
        for k in range(20):
            t0 = T0 + k * 4.0
            pub.send(fgmtest.raw_frame(seq=k, t0=t0, rate=4.0, n=16))
            got = sub.recv(1)
            self.assertEqual(len(got), 1)
            sent_at = time.time()
            stop = at.iso_us(round((t0 + 4.0) * 1e6))
            while time.time() - sent_at < 3:
                inf = self.info(a, "tha_fgl_ssl")
                if inf and inf["sampleStopDate"] >= stop:
                    break
                time.sleep(0.02)
            lat.append(time.time() - sent_at)
            frames = getattr(self, "_frames", [])
            frames.append(got[0][1])
            self._frames = frames
        self.assertLess(max(lat), 1.0, f"publish -> queryable: {lat}")
        start, stop = at.iso_us(round(T0 * 1e6)), at.iso_us(round((T0 + 80) * 1e6))
        st, _, body = a.get(f"/hapi/data?dataset=tha_fgl_ssl&start={start}&stop={stop}&format=binary")
        rec = struct.Struct("<27s3dii")
        self.assertEqual(len(body), rec.size * 20 * 16)
        k = 0
        for f in self._frames:
            for i in range(16):
                t, bx, by, bz, flags, cal = rec.unpack_from(body, k * rec.size)
                self.assertEqual(t.decode(), at.iso_us(at.sample_us(f.start_time, f.sample_rate, i)))
                self.assertEqual(struct.pack("<3d", bx, by, bz), struct.pack("<3d", f.bx[i], f.by[i], f.bz[i]))
                self.assertEqual((flags, cal), (f.flags, f.cal_version))
                k += 1
        pub.close()
        sub.close()

    def test_import_twice_stores_once(self):
        pub = at.FramePublisher(self.ctx, f"ipc://{self.tmp}/out")
        rec = os.path.join(self.tmp, "ssl.fgmrec")
        r = self.track(subprocess.Popen([fgmtest.binary("fgm-record"), "--input", pub.endpoint, "--kind", "ssl",
                                         "--out", rec, "--count", "30"]))
        pub.wait_subscriber()
        frames = [at.ssl_frame(seq=k, t0=T0 + k) for k in range(25)] + \
                 [at.ssl_frame(seq=k, t0=T0 + k, coords=1) for k in range(5)]
        for f in frames:
            pub.send(f)
        self.assertEqual(r.wait(20), 0)
        db = os.path.join(self.tmp, "i.db")
        exe = fgmtest.binary("fgm-archive")
        out1 = subprocess.run([exe, "import", "--db", db, rec], capture_output=True, text=True, timeout=60)
        out2 = subprocess.run([exe, "import", "--db", db, rec], capture_output=True, text=True, timeout=60)
        self.assertEqual((out1.returncode, out2.returncode), (0, 0), out1.stderr + out2.stderr)
        self.assertIn("30 frames, 30 stored, 0 already in the archive, 0 refused", out1.stdout)
        self.assertIn("30 frames, 0 stored, 30 already in the archive, 0 refused", out2.stdout)
        self.assertEqual(frame_count(db), 30)
        # an archive made before the index frames_spans gets it at its next open, and says so
        c = sqlite3.connect(db)
        c.execute("DROP INDEX frames_spans")
        c.commit()
        c.close()
        # and the server reads them back exactly
        a = self.archive(f"ipc://{self.tmp}/none", db=db)
        self.assertIn("building the index frames_spans over every stored frame", a.text())
        c = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
        self.assertEqual(c.execute("SELECT count(*) FROM sqlite_master WHERE name='frames_spans'").fetchone()[0], 1)
        c.close()
        st, _, body = a.get(f"/hapi/data?dataset=tha_fgh_ssl&start={at.iso_us(round(T0 * 1e6))}"
                            f"&stop={at.iso_us(round((T0 + 25) * 1e6))}")
        rows = [r.split(",") for r in body.decode().splitlines()]
        self.assertEqual(len(rows), 25 * 128)
        self.assertEqual(float(rows[-1][1]), frames[24].bx[127])
        # a raw recording is refused with its name
        raw = os.path.join(self.tmp, "raw.fgmrec")
        with open(raw, "wb") as f:
            f.write(b"FGMREC\r\n" + struct.pack("<II", 1, 1) + b"\0" * 16)
        bad = subprocess.run([exe, "import", "--db", db, raw], capture_output=True, text=True, timeout=60)
        self.assertEqual(bad.returncode, 1)
        self.assertIn("raw.fgmrec", bad.stderr)
        pub.close()

    def test_retention_keeps_the_newest_days(self):
        pub = at.FramePublisher(self.ctx, f"ipc://{self.tmp}/out")
        a = self.archive(pub.endpoint, "--keep-days", "1")
        pub.wait_subscriber()
        for k in range(72):  # three days, a frame an hour
            pub.send(at.ssl_frame(seq=k, t0=T0 + k * 3600.0, rate=4.0, n=16, datatype=0))
        newest_end = T0 + 71 * 3600.0 + 4.0
        deadline = time.time() + 10
        inf = None
        while time.time() < deadline:
            inf = self.info(a, "tha_fgl_ssl")
            if inf and inf["startDate"] >= at.iso_us(round((newest_end - 86400 - 4) * 1e6)) and \
                    inf["sampleStopDate"] == at.iso_us(round(newest_end * 1e6)):
                break
            time.sleep(0.1)
        self.assertIsNotNone(inf)
        self.assertEqual(inf["sampleStopDate"], at.iso_us(round(newest_end * 1e6)))
        # a frame is deleted once it ends more than a day before the newest sample
        self.assertEqual(inf["startDate"], at.iso_us(round((newest_end - 86400 - 4) * 1e6)), inf)
        self.assertEqual(a.stop(), 0)
        # frames ending within the kept day stay (t0 >= newest_end - 1 day - frame length)
        kept = sum(1 for k in range(72) if T0 + k * 3600.0 + 4.0 >= newest_end - 86400)
        self.assertEqual(frame_count(a.db), kept)
        self.assertIn("pruned", a.text())

    def test_kill_9_loses_at_most_the_open_batch_and_the_database_opens(self):
        pub = at.FramePublisher(self.ctx, f"ipc://{self.tmp}/out")
        a = self.archive(pub.endpoint)
        pub.wait_subscriber()
        sent = []
        for k in range(300):  # 3 s at 100 frames/s
            pub.send(at.ssl_frame(seq=k, t0=T0 + k))
            sent.append(time.time())
            time.sleep(0.01)
        killed_at = time.time()
        a.proc.kill()
        a.proc.wait(10)
        db = sqlite3.connect(a.db)
        self.assertEqual(db.execute("PRAGMA integrity_check").fetchone()[0], "ok")
        stored = {int(round(t - T0)) for (t,) in db.execute("SELECT t0 FROM frames")}
        db.close()
        # every frame sent more than one commit interval (0.5 s) plus margin before the kill is there
        old = {k for k, t in enumerate(sent) if t < killed_at - 1.0}
        self.assertLessEqual(old, stored, f"lost: {sorted(old - stored)[:10]}")
        self.assertEqual(stored, set(range(len(stored))), "what is stored is a prefix")
        # restart on the same file: it opens, ingest continues, nothing twice
        a2 = self.archive(pub.endpoint, db=a.db, name="a2")
        time.sleep(0.5)
        for k in range(300, 320):
            pub.send(at.ssl_frame(seq=k, t0=T0 + k))
        deadline = time.time() + 10
        while time.time() < deadline and frame_count(a.db) < len(stored) + 20:
            time.sleep(0.1)
        self.assertEqual(a2.stop(), 0)
        self.assertEqual(frame_count(a.db), len(stored) + 20)
        pub.close()

    def test_ingest_keeps_up_while_20_clients_stream_large_requests(self):
        pub = at.FramePublisher(self.ctx, f"ipc://{self.tmp}/out")
        a = self.archive(pub.endpoint)
        pub.wait_subscriber()
        minutes = 10
        for k in range(minutes * 60):  # ten minutes of 128 Hz
            pub.send(at.ssl_frame(seq=k, t0=T0 + k))
        end = T0 + minutes * 60
        deadline = time.time() + 20
        while time.time() < deadline:
            inf = self.info(a, "tha_fgh_ssl")
            if inf and inf["sampleStopDate"] >= at.iso_us(round(end * 1e6)):
                break
            time.sleep(0.1)
        q = f"/hapi/data?dataset=tha_fgh_ssl&start={at.iso_us(round(T0 * 1e6))}&stop={at.iso_us(round(end * 1e6))}"
        results, errors = [], []

        def client():
            try:
                st, _, body = a.get(q)
                results.append((st, body.count(b"\n")))
            except Exception as e:  # noqa: BLE001
                errors.append(repr(e))

        threads = [threading.Thread(target=client) for _ in range(20)]
        for t in threads:
            t.start()
        # Live frames while they stream: each must be committed (visible to a
        # reader of the database, as to the HAPI server's queries) within 1 s.
        # Read here from the database itself: a HAPI request made now waits its
        # turn among the 20 streaming ones (an /info once took 9.7 s under ASan
        # on 2 cores), which says nothing about ingest.
        def stored(t0):
            c = sqlite3.connect(f"file:{a.db}?mode=ro", uri=True, timeout=5)
            try:
                return c.execute("SELECT count(*) FROM frames WHERE t0 = ?", (t0,)).fetchone()[0] == 1
            finally:
                c.close()

        lat = []
        for k in range(minutes * 60, minutes * 60 + 15):
            pub.send(at.ssl_frame(seq=k, t0=T0 + k))
            sent_at = time.time()
            while time.time() - sent_at < 5 and not stored(T0 + k):
                time.sleep(0.02)
            lat.append(time.time() - sent_at)
            time.sleep(0.1)
        for t in threads:
            t.join(120)
        self.assertEqual(errors, [])
        self.assertEqual(results, [(200, minutes * 60 * 128)] * 20)
        self.assertLess(max(lat), 1.0, f"publish -> committed while 20 clients stream: {lat}")
        # And the HAPI server serves them once the streams are done.
        last = f"start={at.iso_us(round(end * 1e6))}&stop={at.iso_us(round((end + 15) * 1e6))}"
        st, _, body = a.get(f"/hapi/data?dataset=tha_fgh_ssl&{last}")
        self.assertEqual((st, body.count(b"\n")), (200, 15 * 128))
        self.assertEqual(a.stop(), 0)
        self.assertEqual(frame_count(a.db), minutes * 60 + 15)
        pub.close()


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1] + sys.argv[1:])
