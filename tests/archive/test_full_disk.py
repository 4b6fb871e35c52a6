#!/usr/bin/python3
"""fgm-archive when its database stops taking writes (issue 25 item 1), on a
real small filesystem (a 6 MiB tmpfs mounted by the test: root only, as in CI):
a full disk, and the database file removed under it. (A read-only remount
cannot be made under it: Linux refuses `mount -o remount,ro` with EBUSY while a
file is open for writing; the kernel's own error remount gives EROFS, which
takes the same path as a full disk: any refused write.) Each
time it keeps running and serving HAPI from what is stored, counts and logs
what it cannot store, resumes by itself when writes are possible again, loses
nothing committed (SQLite's integrity check and every frame read back), and
SIGTERM exits 0.

usage: FGMCAL_BUILD=build/release test_full_disk.py [TestClass.test_name]
"""
import json
import os
import sqlite3
import subprocess
import sys
import time
import unittest

sys.path.insert(0, os.path.dirname(__file__))
import archivetest as at  # noqa: E402

T0 = 1.7e9


def sh(*cmd):
    subprocess.run(cmd, check=True, capture_output=True, timeout=30)


@unittest.skipUnless(os.geteuid() == 0, "mounts a tmpfs: root only (CI runs as root)")
class FullDisk(at.ArchiveTestCase):
    PREFIX = "fgm-archive-disk-"

    def setUp(self):
        super().setUp()
        self.mnt = os.path.join(self.tmp, "small")
        os.makedirs(self.mnt)
        sh("mount", "-t", "tmpfs", "-o", "size=6m", "tmpfs", self.mnt)
        self.db = os.path.join(self.mnt, "a.db")
        self.inp = f"ipc://{self.tmp}/feed"
        self.pub = at.FramePublisher(self.ctx, self.inp)
        self.a = self.archive(self.inp, db=self.db)
        self.pub.wait_subscriber()
        self.seq = 0

    def tearDown(self):
        self.pub.close()
        if self.a.proc.poll() is None:
            self.a.proc.terminate()
            self.a.proc.wait(30)
        subprocess.run(["umount", self.mnt], capture_output=True, timeout=30)
        super().tearDown()

    def send(self, n):
        for _ in range(n):
            self.pub.send(at.ssl_frame(seq=self.seq, t0=T0 + self.seq))
            self.seq += 1

    def stored(self):
        """Frames of tha_fgh_ssl the HAPI server returns for the whole span (one row a sample)."""
        st, _, body = self.a.get("/hapi/info?id=tha_fgh_ssl")
        if st == 404 and b"1406" in body:  # no dataset yet
            return 0
        info = json.loads(body)
        st, _, body = self.a.get(f"/hapi/data?id=tha_fgh_ssl&time.min={info['startDate']}"
                                 f"&time.max={info['stopDate']}")
        self.assertEqual(st, 200, body[:200])
        return len(body.splitlines()) // 128

    def wait_stored(self, n, timeout):
        deadline = time.time() + timeout
        while time.time() < deadline:
            if self.stored() >= n:
                return True
            time.sleep(0.2)
        return False

    def wait_log(self, text, timeout=10):
        deadline = time.time() + timeout
        while time.time() < deadline:
            if text in self.a.text():
                return True
            time.sleep(0.1)
        return False

    def fill(self):
        """Fills the filesystem; returns the filler's path."""
        path = os.path.join(self.mnt, "filler")
        subprocess.run(["dd", "if=/dev/zero", f"of={path}", "bs=64k"], capture_output=True, timeout=60)
        return path

    def check_integrity(self, first):
        con = sqlite3.connect(f"file:{self.db}?mode=ro", uri=True)
        self.assertEqual(con.execute("PRAGMA integrity_check").fetchone()[0], "ok")
        seqs = {r[0] for r in con.execute("SELECT sequence FROM frames")}
        con.close()
        self.assertTrue(set(range(first)) <= seqs, "a committed frame was lost")

    def test_a_full_disk_stops_storing_not_the_archive_and_storing_resumes(self):
        self.send(20)
        self.assertTrue(self.wait_stored(20, 10))
        filler = self.fill()
        self.send(100)
        self.assertTrue(self.wait_log("cannot store", 10), self.a.text()[-2000:])
        self.assertIn("database or disk is full", self.a.text())
        self.assertIsNone(self.a.proc.poll(), "fgm-archive exited on a full disk")
        # Still serving what it has.
        st, _, body = self.a.get("/hapi/catalog")
        self.assertEqual(st, 200)
        self.assertIn("tha_fgh_ssl", [d["id"] for d in json.loads(body)["catalog"]])
        self.assertGreaterEqual(self.stored(), 20)
        # Space returns: the kept frames and the new ones are stored within seconds.
        os.remove(filler)
        self.send(10)
        self.assertTrue(self.wait_stored(130, 8), f"stored {self.stored()} of 130\n" + self.a.text()[-2000:])
        self.assertIn("storing again after", self.a.text())
        self.assertEqual(self.a.stop(), 0)
        self.assertIn("0 not stored", self.a.text())
        self.check_integrity(130)

    def test_the_database_removed_under_it_is_created_anew(self):
        self.send(10)
        self.assertTrue(self.wait_stored(10, 10))
        for suffix in ("", "-wal", "-shm"):
            if os.path.exists(self.db + suffix):
                os.remove(self.db + suffix)
        self.send(5)
        self.assertTrue(self.wait_log("removed or replaced under fgm-archive", 10), self.a.text()[-2000:])
        self.assertTrue(self.wait_stored(5, 8), self.a.text()[-2000:])
        self.assertEqual(self.a.stop(), 0)
        con = sqlite3.connect(f"file:{self.db}?mode=ro", uri=True)
        self.assertEqual(con.execute("PRAGMA integrity_check").fetchone()[0], "ok")
        self.assertEqual({r[0] for r in con.execute("SELECT sequence FROM frames")}, set(range(10, 15)))
        con.close()


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0]] + sys.argv[1:], verbosity=2)
