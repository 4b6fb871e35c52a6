"""The live quicklook page in a real browser: headless Chromium (Debian's
`chromium`) loads it against a running fgm-sim -> fgmcald -> fgm-archive,
and the page's own record of what it drew (attributes on <body>, set by the
chart's draw callback) must name the chosen probe and advance in time. A
screenshot is kept in the build tree (archive_quicklook.png) for CI.
"""
import os
import re
import shutil
import subprocess
import sys
import time
import unittest

sys.path.insert(0, os.path.dirname(__file__))
import archivetest as at  # noqa: E402
from archivetest import fgmtest  # noqa: E402

CHROMIUM = shutil.which("chromium")


def body_attrs(html):
    m = re.search(r"<body([^>]*)>", html)
    return dict(re.findall(r'data-([a-z-]+)="([^"]*)"', m.group(1))) if m else {}


@unittest.skipIf(CHROMIUM is None, "needs Debian's chromium (tools/install-deps.sh installs it)")
class QuicklookPageTest(at.ArchiveTestCase):
    def chromium(self, url, *extra):
        profile = os.path.join(self.tmp, "chromium-profile")
        r = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                            f"--user-data-dir={profile}", "--window-size=1200,900", "--virtual-time-budget=4000",
                            *extra, url], capture_output=True, text=True, timeout=90)
        return r

    def test_page_draws_the_chosen_probe_and_advances(self):
        for p in ["tha", "thb"]:
            fgmtest.write_cal(os.path.join(self.cal_dir, f"{p}_fgmcal.txt"),
                              [("2020-01-01T00:00:00Z", (1.5, -2.0, 0.25), None, 3.0, "")])
        sim_ep = f"ipc://{self.tmp}/sim"
        self.track(subprocess.Popen([fgmtest.binary("fgm-sim"), "--output", sim_ep, "--cal-dir", self.cal_dir,
                                     "--probe", "all", "--datatype", "fgh", "--samples-per-frame", "32",
                                     "--wait-subscribers", "20", "--quiet"], stderr=subprocess.DEVNULL))
        d = self.daemon(bind_input=False, inp=sim_ep)
        a = self.archive(d.out)
        deadline = time.time() + 15
        while time.time() < deadline and not a.wait_frames("thb_fgh_ssl", 1, timeout=0.5):
            pass
        time.sleep(1.0)
        url = f"http://127.0.0.1:{a.port}/?probe=thb"
        first = self.chromium(url, "--dump-dom")
        attrs1 = body_attrs(first.stdout)
        self.assertEqual(attrs1.get("probe"), "thb", first.stdout[:500] + first.stderr[-2000:])
        self.assertEqual(attrs1.get("drawn-probe"), "thb", attrs1)
        self.assertEqual(attrs1.get("dataset"), "thb_fgh_ssl")
        self.assertGreater(int(attrs1.get("draws", "0")), 0)
        self.assertGreater(int(attrs1.get("samples", "0")), 128, attrs1)
        self.assertIn("FGH 128 Hz", first.stdout)
        self.assertIn("cal version 1", first.stdout)
        self.assertIn('href="hapi/info?dataset=thb_fgh_ssl"', first.stdout)
        # Bx, By, Bz in blue, green, red in one panel; |B| in its own
        self.assertIn('colors: ["blue", "green", "red"]', first.stdout)
        time.sleep(2.5)
        second = self.chromium(url, "--dump-dom")
        attrs2 = body_attrs(second.stdout)
        self.assertEqual(attrs2.get("drawn-probe"), "thb")
        self.assertGreater(attrs2["last-time"], attrs1["last-time"], "the chart did not advance")
        shot = os.path.join(fgmtest.BUILD, "archive_quicklook.png")
        r = self.chromium(url, f"--screenshot={shot}")
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        self.assertGreater(os.path.getsize(shot), 20000)
        # the chart library is Debian's, served by the archive itself
        st, h, body = a.get("/dygraph.min.js")
        self.assertEqual((st, h["content-type"]), (200, "application/javascript"))
        with open("/usr/share/javascript/dygraphs/dygraph.min.js", "rb") as f:
            self.assertEqual(body, f.read())
        # and nothing else from the file system
        self.assertEqual(a.get("/../../etc/passwd")[0], 404)
        self.assertEqual(a.get("/dygraph.min.js/../../../etc/passwd")[0], 404)


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1] + sys.argv[1:])
