#!/usr/bin/python3
"""Reprocessing on a cluster (issue 36 step 3): deploy/slurm/fgmcal-l2.sbatch
on a real one-node Slurm the test starts itself (Debian's slurm-wlm and munge:
munged, slurmctld and slurmd with a generated slurm.conf on free loopback
ports, every file in a temporary directory, as root). An array of four tasks
over three days writes the same files as `fgmcal l2 --tree` on one machine
(every variable bit for bit), the task past the last day does nothing, and a
second submission finds every day up to date. Skipped, with the reason, where
the machine has no Slurm or is not root.

usage: test_slurm.py FGMCAL_BINARY SOURCE_DIR
"""
import glob
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import unittest

FGMCAL = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else "build/release/src/fgmcal")
SRC = os.path.abspath(sys.argv[2] if len(sys.argv) > 2 else ".")
sys.path.insert(0, os.path.join(SRC, "tests", "support"))
sys.path.insert(0, os.path.join(SRC, "tests", "tool"))
import cdf_py  # noqa: E402
import test_l2  # noqa: E402

SBATCH = os.path.join(SRC, "deploy", "slurm", "fgmcal-l2.sbatch")
NEEDED = ("munged", "slurmctld", "slurmd", "sbatch", "sinfo")


def missing():
    if os.geteuid() != 0:
        return "not root (slurmd and munged are started as root here)"
    gone = [p for p in NEEDED if not shutil.which(p) and not os.path.exists("/usr/sbin/" + p)]
    if gone:
        return "no " + ", ".join(gone) + " (Debian slurm-wlm, munge)"
    if not os.path.exists("/etc/munge/munge.key"):
        return "no /etc/munge/munge.key"
    return None


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def binary(name):
    return shutil.which(name) or "/usr/sbin/" + name


@unittest.skipIf(missing(), missing() or "")
class Slurm(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="fgmcal-slurm-")
        d = cls.d = cls.tmp.name
        for sub in ("munge", "state", "spool", "log", "jobs"):
            os.makedirs(os.path.join(d, sub))
        os.chmod(os.path.join(d, "munge"), 0o755)
        sock = os.path.join(d, "munge", "munge.socket")
        subprocess.run([binary("munged"), "--force", "-S", sock, "--pid-file", os.path.join(d, "munge", "pid"),
                        "--log-file", os.path.join(d, "munge", "log"), "--seed-file", os.path.join(d, "munge", "seed"),
                        "--key-file", "/etc/munge/munge.key"], check=True, timeout=30)
        host = socket.gethostname().split(".")[0]
        conf = os.path.join(d, "slurm.conf")
        with open(conf, "w") as f:
            f.write(f"""ClusterName=fgmcal{os.getpid()}
SlurmctldHost={host}(127.0.0.1)
SlurmctldPort={free_port()}
SlurmdPort={free_port()}
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket={sock}
SlurmUser=root
SlurmdUser=root
StateSaveLocation={d}/state
SlurmdSpoolDir={d}/spool
SlurmctldPidFile={d}/slurmctld.pid
SlurmdPidFile={d}/slurmd.pid
SlurmctldLogFile={d}/log/slurmctld.log
SlurmdLogFile={d}/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
MailProg=/bin/true
ReturnToService=2
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
NodeName={host} NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=fgmcal Nodes=ALL Default=YES MaxTime=INFINITE State=UP
""")
        cls.env = dict(os.environ, SLURM_CONF=conf, FGMCAL=FGMCAL)
        for daemon in ("slurmctld", "slurmd"):
            subprocess.run([binary(daemon), "-f", conf], check=True, timeout=30, env=cls.env)
        deadline = time.time() + 60
        while time.time() < deadline:
            p = subprocess.run(["sinfo", "-h", "-o", "%t"], capture_output=True, text=True, env=cls.env)
            if p.returncode == 0 and p.stdout.strip() in ("idle", "mix", "alloc"):
                break
            time.sleep(0.5)
        else:
            cls.tearDownClass()
            raise RuntimeError("the test's Slurm did not come up: " + p.stdout + p.stderr)
        cls.tree, cls.l1, cls.states = test_l2.make_tree(d)

    @classmethod
    def tearDownClass(cls):
        subprocess.run(["scancel", "--full", "-u", "root"], capture_output=True, env=cls.env)
        for pidfile in ("slurmd.pid", "slurmctld.pid", "munge/pid"):
            try:
                with open(os.path.join(cls.d, pidfile)) as f:
                    os.kill(int(f.read().strip()), signal.SIGTERM)
            except (OSError, ValueError):
                pass
        time.sleep(0.5)
        cls.tmp.cleanup()

    def sbatch(self, out):
        p = subprocess.run(["sbatch", "--wait", "--array=0-3", "--chdir", os.path.join(self.d, "jobs"), SBATCH,
                            "--tree", self.tree, "--out-tree", out, "--probes", "a", "--from", "2020-01-01", "--to",
                            "2020-01-03"], capture_output=True, text=True, timeout=300, env=self.env)
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        job = p.stdout.split()[-1]
        logs = {}
        for path in sorted(glob.glob(os.path.join(self.d, "jobs", f"fgmcal-l2-{job}_*.log"))):
            with open(path) as f:
                logs[int(path.rsplit("_", 1)[1].split(".")[0])] = f.read()
        self.assertEqual(sorted(logs), [0, 1, 2, 3], logs)
        return logs

    def test_an_array_writes_the_days_a_machine_writes_and_resumes(self):
        out = os.path.join(self.d, "out")
        logs = self.sbatch(out)
        for k in range(3):
            self.assertIn("1 written, 0 up to date, 0 failed", logs[k], logs[k])
        self.assertIn("after --to 2020-01-03, nothing to do", logs[3])
        here = os.path.join(self.d, "here")
        p = subprocess.run([FGMCAL, "l2", "--tree", self.tree, "--out-tree", here, "--probes", "a", "--from",
                            "2020-01-01", "--to", "2020-01-03"], capture_output=True, text=True, timeout=300)
        self.assertEqual(p.returncode, 0, p.stderr)
        for k in range(3):
            rel = os.path.join("tha", "l2", "fgm", "2020", "tha_l2_fgm_202001%02d_v01.cdf" % (k + 1))
            a, b = cdf_py.Reader(os.path.join(out, rel)), cdf_py.Reader(os.path.join(here, rel))
            self.assertEqual(sorted(a.vars), sorted(b.vars))
            for n in a.vars:
                self.assertEqual(test_l2.bits(a.values(n)), test_l2.bits(b.values(n)), (k, n))
        # Resuming: the same submission again finds every day done.
        logs = self.sbatch(out)
        for k in range(3):
            self.assertIn("0 written, 1 up to date, 0 failed", logs[k], logs[k])


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1])
