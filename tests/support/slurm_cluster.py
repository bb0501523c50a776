"""A real single-node Slurm cluster on this machine, for the tests of `sweep submit`.

Installs Debian's slurm-wlm and munge when they are missing (apt-get, as root), then starts, by
hand and without systemd, munged, slurmctld and slurmd with a minimal slurm.conf whose state,
spool, logs, pid files, munge key and socket are all under one folder, on two free ports. stop()
cancels every job and ends exactly the daemons it started, by the pids they wrote. Clients see
the cluster through SLURM_CONF (env()).
"""
import os
import re
import shutil
import signal
import socket
import subprocess
import time

PACKAGES = ("slurm-wlm", "munge")
DAEMONS = ("slurmctld", "slurmd", "munged", "sbatch", "scontrol", "squeue", "scancel", "sinfo")


def install():
    """apt-get install slurm-wlm and munge unless every program is there already."""
    if all(shutil.which(p) or os.path.exists(f"/usr/sbin/{p}") for p in DAEMONS):
        return False
    if os.geteuid() != 0:
        raise RuntimeError("slurm-wlm and munge are missing and this is not root: run scripts/install-deps.sh")
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    subprocess.run(["apt-get", "update", "-qq"], check=True, env=env)
    subprocess.run(["apt-get", "install", "-y", "-qq", "--no-install-recommends"] + list(PACKAGES), check=True, env=env)
    return True


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _sbin(name):
    return shutil.which(name) or f"/usr/sbin/{name}"


class SlurmCluster:
    def __init__(self, root, extra_conf=""):
        self.root = os.path.abspath(root)
        self.extra_conf = extra_conf
        self.conf = os.path.join(self.root, "slurm.conf")
        self.pids = {}

    def env(self, base=None):
        e = dict(os.environ if base is None else base)
        e["SLURM_CONF"] = self.conf
        return e

    def run(self, *args, check=True):
        r = subprocess.run(list(args), capture_output=True, text=True, env=self.env())
        if check and r.returncode != 0:
            raise RuntimeError(f"{' '.join(args)}: exit {r.returncode}: {r.stderr.strip()}")
        return r

    def start(self):
        shutil.rmtree(self.root, ignore_errors=True)
        for d in ("munge", "state", "spool", "log"):
            os.makedirs(os.path.join(self.root, d))
        os.chmod(self.root, 0o711)
        munge = os.path.join(self.root, "munge")
        os.chmod(munge, 0o711)
        key = os.path.join(munge, "munge.key")
        with open(key, "wb") as f:
            f.write(os.urandom(1024))
        os.chmod(key, 0o400)
        sock = os.path.join(munge, "munge.socket")
        self._daemon("munged", [_sbin("munged"), "--force", f"--key-file={key}", f"--socket={sock}",
                                f"--pid-file={munge}/munged.pid", f"--log-file={munge}/munged.log",
                                f"--seed-file={munge}/munged.seed"], f"{munge}/munged.pid")
        # this machine as slurmd sees it (its name, CPUs and memory)
        node = subprocess.run([_sbin("slurmd"), "-C"], capture_output=True, text=True).stdout
        name = re.search(r"NodeName=(\S+)", node).group(1)
        cpus = re.search(r"CPUs=(\d+)", node).group(1)
        mem = re.search(r"RealMemory=(\d+)", node).group(1)
        r = self.root
        conf = f"""# a single-node test cluster (tests/support/slurm_cluster.py)
ClusterName=sweeptest
SlurmctldHost={name}(127.0.0.1)
SlurmctldPort={_free_port()}
SlurmdPort={_free_port()}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
# cred_expire is also how long a requeued job waits before it may start again (default 120 s)
AuthInfo=socket={sock},cred_expire=5
StateSaveLocation={r}/state
SlurmdSpoolDir={r}/spool
SlurmctldPidFile={r}/slurmctld.pid
SlurmdPidFile={r}/slurmd.pid
SlurmctldLogFile={r}/log/slurmctld.log
SlurmdLogFile={r}/log/slurmd.log
ProctrackType=proctrack/pgid
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
MpiDefault=none
SchedulerType=sched/backfill
SchedulerParameters=sched_interval=2,bf_interval=1
ReturnToService=2
MinJobAge=600
KillWait=30
NodeName={name} NodeAddr=127.0.0.1 CPUs={cpus} RealMemory={mem} State=UNKNOWN
PartitionName=test Nodes={name} Default=YES MaxTime=INFINITE State=UP
{self.extra_conf}"""
        with open(self.conf, "w") as f:
            f.write(conf)
        self._daemon("slurmctld", [_sbin("slurmctld"), "-f", self.conf, "-i"], f"{r}/slurmctld.pid")
        self._daemon("slurmd", [_sbin("slurmd"), "-f", self.conf], f"{r}/slurmd.pid")
        t0 = time.monotonic()
        while time.monotonic() - t0 < 60:
            out = self.run("sinfo", "-h", "-o", "%T", check=False).stdout.split()
            if out and out[0] in ("idle", "mixed", "allocated"):
                return self
            time.sleep(0.5)
        raise RuntimeError("the test cluster's node did not come up:\n" + self.logs())

    def _daemon(self, name, argv, pid_file):
        r = subprocess.run(argv, capture_output=True, text=True, env=self.env())
        if r.returncode != 0:
            raise RuntimeError(f"{name} did not start (exit {r.returncode}): {r.stderr.strip()}\n{self.logs()}")
        t0 = time.monotonic()
        while time.monotonic() - t0 < 10:
            try:
                self.pids[name] = int(open(pid_file).read().split()[0])
                return
            except (OSError, ValueError, IndexError):
                time.sleep(0.1)
        raise RuntimeError(f"{name} wrote no pid file {pid_file}")

    def logs(self):
        text = []
        for p in ("log/slurmctld.log", "log/slurmd.log", "munge/munged.log"):
            try:
                text.append(f"--- {p}\n" + "".join(open(os.path.join(self.root, p)).readlines()[-20:]))
            except OSError:
                pass
        return "\n".join(text)

    def jobs(self):
        return self.run("squeue", "-h", "-o", "%i %T", check=False).stdout.split("\n")

    def stop(self):
        """Cancels every job, waits for the queue to empty, and ends the daemons it started."""
        if "slurmctld" in self.pids:
            self.run("scancel", "--user", "root", check=False)
            t0 = time.monotonic()
            while time.monotonic() - t0 < 45 and self.run("squeue", "-h", check=False).stdout.strip():
                time.sleep(0.5)
        for name in ("slurmd", "slurmctld", "munged"):
            pid = self.pids.pop(name, None)
            if pid is None:
                continue
            try:
                os.kill(pid, signal.SIGTERM)
            except ProcessLookupError:
                continue
            t0 = time.monotonic()
            while time.monotonic() - t0 < 15:
                try:
                    os.kill(pid, 0)
                except ProcessLookupError:
                    break
                time.sleep(0.1)
            else:
                os.kill(pid, signal.SIGKILL)
