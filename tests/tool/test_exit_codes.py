#!/usr/bin/python3
"""Every program follows one exit-code table (README "Exit codes"; fgmcal/exit_codes.h):
0 ok (and --help), 1 runtime failure (socket, file), 2 usage or configuration error.

usage: test_exit_codes.py BUILD_DIR
"""
import os
import subprocess
import sys
import tempfile
import unittest

BUILD = sys.argv[1] if len(sys.argv) > 1 else "build/release"
PROGRAMS = {"fgmcal": "src", "fgmcald": "daemon", "fgm-sim": "tools", "fgm-sub": "tools", "fgm-record": "tools",
            "fgm-replay": "tools", "fgm-proxy": "tools", "fgm-archive": "tools"}


def write(path, text):
    with open(path, "w") as f:
        f.write(text)
    return path


def run(name, *args, timeout=20):
    return subprocess.run([os.path.join(BUILD, PROGRAMS[name], name), *args], capture_output=True, text=True,
                          timeout=timeout)


class ExitCodes(unittest.TestCase):
    def test_a_bad_flag_exits_2_and_help_exits_0_for_every_program(self):
        for name in PROGRAMS:
            p = run(name, *(["check", "x.txt", "--no-such-flag"] if name == "fgmcal" else ["--no-such-flag"]))
            self.assertEqual(p.returncode, 2, f"{name}: {p.stderr}")
            out = p.stdout + p.stderr
            self.assertTrue("no-such-flag" in out or "is required" in out, f"{name}: {out}")  # CLI11 names one
            self.assertEqual(run(name, "--help").returncode, 0, name)

    def test_a_bad_value_exits_2(self):
        self.assertEqual(run("fgmcald", "--policy", "sometimes").returncode, 2)
        self.assertEqual(run("fgmcal", "apply", "--in", "x", "--out", "y", "--profile", "nasa").returncode, 2)

    def test_configuration_errors_exit_2_and_runtime_failures_exit_1(self):
        with tempfile.TemporaryDirectory() as d:
            cfg = os.path.join(d, "c.toml")
            with open(cfg, "w") as f:
                f.write("[calibration]\nfilter_modle = \"seed\"\n")
            p = run("fgmcald", "--config", cfg)
            self.assertEqual(p.returncode, 2, p.stderr)
            self.assertIn("unknown key 'calibration.filter_modle'", p.stderr)
            bad_dac = os.path.join(d, "dac.txt")
            with open(bad_dac, "w") as f:
                f.write("tha b1 1\n")
            with open(cfg, "w") as f:
                f.write(f'[calibration]\ndac_table = "{bad_dac}"\n')
            p = run("fgmcald", "--config", cfg, "--cal-dir", d, "--input", f"ipc://{d}/i", "--output", f"ipc://{d}/o")
            self.assertEqual(p.returncode, 2, p.stderr)
            self.assertIn("dac.txt:1: expected 5 tokens", p.stderr)
            # A socket that cannot be bound: a runtime failure.
            p = run("fgmcald", "--cal-dir", d, "--input", f"ipc://{d}/i", "--output", f"ipc://{d}/missing/dir/o")
            self.assertEqual(p.returncode, 1, p.stderr)
            self.assertIn("start-up failed", p.stderr)
            # fgmcal: usage vs a file that does not parse.
            self.assertEqual(run("fgmcal", "apply", "--in", "x", "--out", "y").returncode, 2)
            cal = os.path.join(d, "tha_fgmcal.txt")
            with open(cal, "w") as f:
                f.write("not a cal file\n")
            raw = os.path.join(d, "raw.csv")
            with open(raw, "w") as f:
                f.write("time,b1,b2,b3\n1.6e9,1,2,3\n")
            p = run("fgmcal", "apply", "--cal", cal, "--in", raw, "--out", os.path.join(d, "o.csv"))
            self.assertEqual(p.returncode, 1, p.stderr)
            self.assertIn("tha_fgmcal.txt:1:", p.stderr)
            # A file error names the file and the system's reason.
            with open(cal, "w") as f:
                f.write("2020-01-01T00:00:00Z 0 0 0 1 0 0 0 1 0 0 0 1 3\n")
            p = run("fgmcal", "apply", "--cal", cal, "--in", raw, "--out", os.path.join(d, "no", "o.csv"))
            self.assertEqual(p.returncode, 1, p.stderr)
            self.assertIn("o.csv.part: cannot open for writing: No such file or directory", p.stderr)
            p = run("fgmcal", "apply", "--cal", cal, "--in", os.path.join(d, "none.csv"), "--out", "-")
            self.assertIn("none.csv: cannot open input: No such file or directory", p.stderr)

    def test_a_full_output_is_an_error_naming_the_reason(self):
        # The rows are written by their own thread (AsyncWriter): its failure still ends the run with 1.
        with tempfile.TemporaryDirectory() as d:
            cal = write(os.path.join(d, "tha_fgmcal.txt"), "2020-01-01T00:00:00Z 0 0 0 1 0 0 0 1 0 0 0 1 3.0\n")
            raw = write(os.path.join(d, "raw.csv"), "time,b1,b2,b3,datatype\n" +
                        "".join(f"{1.6e9 + i / 128.0!r},{i},{-i},7,fgh\n" for i in range(50000)))
            for profile in ("seed", "spedas"):
                with open("/dev/full", "w") as full:
                    p = subprocess.run([os.path.join(BUILD, "src", "fgmcal"), "apply", "--cal", cal, "--in", raw,
                                        "--out", "-", "--profile", profile], stdout=full, stderr=subprocess.PIPE,
                                       text=True, timeout=60)
                self.assertEqual(p.returncode, 1, p.stderr)
                self.assertIn("write failed: No space left on device", p.stderr)
                self.assertIn("output on stdout is incomplete", p.stderr)

    def test_fgm_archive_usage_and_runtime_failures(self):
        import socket
        with tempfile.TemporaryDirectory() as d:
            p = run("fgm-archive", "--db", os.path.join(d, "a.db"), "--http", "localhost")
            self.assertEqual(p.returncode, 2, p.stderr)
            self.assertIn("--http 'localhost': not ADDRESS:PORT", p.stderr)
            p = run("fgm-archive", "--db", os.path.join(d, "no", "dir", "a.db"), "--http", "off")
            self.assertEqual(p.returncode, 1, p.stderr)
            self.assertIn("a.db: cannot open", p.stderr)
            busy = socket.socket()
            busy.bind(("127.0.0.1", 0))
            busy.listen(1)
            port = busy.getsockname()[1]
            p = run("fgm-archive", "--db", os.path.join(d, "a.db"), "--input", f"ipc://{d}/x",
                    "--http", f"127.0.0.1:{port}")
            busy.close()
            self.assertEqual(p.returncode, 1, p.stderr)
            self.assertIn(f"cannot bind 127.0.0.1:{port}", p.stderr)
            p = run("fgm-archive", "import", "--db", os.path.join(d, "a.db"), cfg := os.path.join(d, "x.fgmrec"))
            self.assertEqual(p.returncode, 2, p.stderr)  # a missing file is a usage error (CLI11 ExistingFile)
            with open(cfg, "w") as f:
                f.write("not a recording")
            p = run("fgm-archive", "import", "--db", os.path.join(d, "a.db"), cfg)
            self.assertEqual(p.returncode, 1, p.stderr)
            self.assertIn("x.fgmrec", p.stderr)


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0], "-v"])
