"""A throw-away single-node SLURM cluster on this machine, for the cluster test.

Everything lives in one temporary folder: a munge key and its munged (own socket, PID, log
and seed files), a generated ``slurm.conf`` with its own StateSaveLocation, SlurmdSpoolDir,
PID and log files and free ports, and slurmctld and slurmd on localhost with the node's real
CPUs and memory. There is no slurmdbd: ``AccountingStorageType=accounting_storage/none``, and
``JobCompType=jobcomp/filetxt`` lists every finished job in ``jobcomp.txt``; the SLURM
executor then has to query job states with ``squeue`` (``MinJobAge`` keeps finished jobs
there for 5 minutes). Commands see the cluster through ``SLURM_CONF`` (:attr:`env`); since
the executor's job step (snakemake-executor-plugin-slurm-jobstep 0.6) strips every
``SLURM_*`` variable but the job's ids before it calls ``srun``, ``bin/srun`` in the folder,
first on :attr:`env`'s PATH, sets ``SLURM_CONF`` again (a real cluster's commands find
/etc/slurm/slurm.conf or their configless cache).

Needs root (SlurmUser=root) and Debian's ``slurm-wlm`` and ``munge``; :meth:`start` raises
:class:`Unavailable` with the reason when something is missing or a daemon does not come up.
"""

import os
import re
import shutil
import signal
import socket
import subprocess
import time
from pathlib import Path

DAEMONS = ("munged", "slurmctld", "slurmd")
COMMANDS = ("sbatch", "squeue", "scontrol", "scancel", "srun", "sinfo")


class Unavailable(RuntimeError):
    """The cluster cannot be started here (the message says why)."""


def _free_ports(n):
    socks, ports = [], []
    for _ in range(n):
        s = socket.socket()
        s.bind(("127.0.0.1", 0))
        socks.append(s)
        ports.append(s.getsockname()[1])
    for s in socks:
        s.close()
    return ports


def _node_hardware():
    """``{CPUs, Boards, SocketsPerBoard, CoresPerSocket, ThreadsPerCore, RealMemory}`` as
    slurmd sees this machine (``slurmd -C``), else from os and /proc/meminfo."""
    try:
        out = subprocess.run(["slurmd", "-C"], capture_output=True, text=True,
                             timeout=30).stdout
        hw = dict(re.findall(r"(\w+)=(\S+)", out.splitlines()[0]))
        keys = ("CPUs", "Boards", "SocketsPerBoard", "CoresPerSocket", "ThreadsPerCore",
                "RealMemory")
        if all(k in hw for k in keys):
            return {k: hw[k] for k in keys}
    except (OSError, IndexError, subprocess.SubprocessError):
        pass
    mem = 1024
    with open("/proc/meminfo") as fh:
        for line in fh:
            if line.startswith("MemTotal:"):
                mem = int(line.split()[1]) // 1024
    return {"CPUs": str(os.cpu_count() or 1), "RealMemory": str(mem)}


class SlurmCluster:
    """slurmctld + slurmd (+ munged) in ``root``; :meth:`start`, then :meth:`stop` (always)."""

    def __init__(self, root):
        self.root = Path(root)
        self.node = socket.gethostname().split(".")[0]
        self.conf = self.root / "slurm.conf"
        self.jobcomp = self.root / "jobcomp.txt"
        self.munge_socket = self.root / "munge" / "munge.socket"
        self.pidfiles = {d: self.root / "run" / f"{d}.pid" for d in DAEMONS}
        self.logs = {d: self.root / "log" / f"{d}.log" for d in DAEMONS}
        self.env = {**os.environ, "SLURM_CONF": str(self.conf)}
        for k in [k for k in self.env if k.startswith(("SLURM_", "SBATCH_", "SRUN_"))]:
            if k != "SLURM_CONF":
                del self.env[k]
        self.started = []

    # ------------------------------------------------------------------ set-up

    def check_prerequisites(self):
        if os.geteuid() != 0:
            raise Unavailable("the test cluster runs its daemons as root (SlurmUser=root); "
                              f"this process runs as uid {os.geteuid()}")
        missing = [c for c in DAEMONS + COMMANDS if shutil.which(c) is None
                   and not Path("/usr/sbin", c).exists()]
        if missing:
            raise Unavailable(f"SLURM/munge not installed (missing {', '.join(missing)}): "
                              "apt-get install slurm-wlm munge")

    def _write_srun_wrapper(self):
        real = shutil.which("srun")
        wrapper = self.root / "bin" / "srun"
        wrapper.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
        wrapper.write_text(f'#!/bin/sh\nSLURM_CONF="{self.conf}" exec "{real}" "$@"\n')
        wrapper.chmod(0o700)
        self.env["PATH"] = f"{wrapper.parent}{os.pathsep}{self.env.get('PATH', '')}"

    def _write_munge_key(self):
        key = self.root / "munge" / "munge.key"
        key.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
        with open(os.open(key, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o400), "wb") as fh:
            fh.write(os.urandom(1024))
        return key

    def write_config(self):
        for d in ("state", "spool", "run", "log"):
            (self.root / d).mkdir(mode=0o700, parents=True, exist_ok=True)
        ctld_port, slurmd_port = _free_ports(2)
        hw = " ".join(f"{k}={v}" for k, v in _node_hardware().items())
        lines = {
            "ClusterName": "granulartest",
            "SlurmctldHost": "localhost",
            "SlurmctldPort": ctld_port,
            "SlurmdPort": slurmd_port,
            "SlurmUser": "root",
            "SlurmdUser": "root",
            "AuthType": "auth/munge",
            "CredType": "cred/munge",
            "AuthInfo": f"socket={self.munge_socket}",
            "StateSaveLocation": self.root / "state",
            "SlurmdSpoolDir": self.root / "spool",
            "SlurmctldPidFile": self.pidfiles["slurmctld"],
            "SlurmdPidFile": self.pidfiles["slurmd"],
            "SlurmctldLogFile": self.logs["slurmctld"],
            "SlurmdLogFile": self.logs["slurmd"],
            "SlurmctldDebug": "info",
            "SlurmdDebug": "info",
            "ProctrackType": "proctrack/linuxproc",
            "TaskPlugin": "task/none",
            "JobAcctGatherType": "jobacct_gather/none",
            "AccountingStorageType": "accounting_storage/none",
            "JobCompType": "jobcomp/filetxt",
            "JobCompLoc": self.jobcomp,
            "MpiDefault": "none",
            "SwitchType": "switch/none",
            "SchedulerType": "sched/backfill",
            "SelectType": "select/cons_tres",
            "SelectTypeParameters": "CR_Core_Memory",
            "ReturnToService": 2,
            "MinJobAge": 300,
            "KillWait": 5,
            "InactiveLimit": 0,
            "SlurmctldTimeout": 30,
            "SlurmdTimeout": 30,
            "PlugStackConfig": self.root / "plugstack.conf",
        }
        (self.root / "plugstack.conf").write_text("")
        text = "".join(f"{k}={v}\n" for k, v in lines.items())
        text += f"NodeName={self.node} NodeAddr=127.0.0.1 {hw} State=UNKNOWN\n"
        text += f"PartitionName=test Nodes={self.node} Default=YES MaxTime=INFINITE State=UP\n"
        self.conf.write_text(text)

    def _spawn(self, name, argv):
        log = open(self.root / "log" / f"{name}.out", "wb")
        proc = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, env=self.env,
                                start_new_session=True)
        self.started.append((name, proc))
        return proc

    def _wait_for(self, what, test, proc, timeout):
        end = time.time() + timeout
        while time.time() < end:
            if test():
                return
            if proc is not None and proc.poll() is not None:
                break
            time.sleep(0.2)
        raise Unavailable(f"{what} did not come up within {timeout} s:\n{self.diagnostics()}")

    def start(self, timeout=60):
        self.check_prerequisites()
        self.root.mkdir(parents=True, exist_ok=True)
        self.write_config()
        self._write_srun_wrapper()
        key = self._write_munge_key()
        munged = shutil.which("munged") or "/usr/sbin/munged"
        proc = self._spawn("munged", [
            munged, "--foreground", "--force", f"--socket={self.munge_socket}",
            f"--key-file={key}", f"--pid-file={self.pidfiles['munged']}",
            f"--log-file={self.logs['munged']}", f"--seed-file={self.root / 'munge' / 'seed'}"])
        self._wait_for("munged", self.munge_socket.exists, proc, timeout)
        ctld = self._spawn("slurmctld", [shutil.which("slurmctld") or "/usr/sbin/slurmctld",
                                         "-D", "-c", "-i", "-f", str(self.conf)])
        self._wait_for("slurmctld", lambda: self.run("scontrol", "ping", check=False)
                       .stdout.count("UP") >= 1, ctld, timeout)
        slurmd = self._spawn("slurmd", [shutil.which("slurmd") or "/usr/sbin/slurmd", "-D",
                                        "-N", self.node, "-f", str(self.conf)])
        self._wait_for("slurmd (node idle)", self._node_idle, slurmd, timeout)
        return self

    def _node_idle(self):
        out = self.run("sinfo", "-h", "-N", "-o", "%T", check=False).stdout.strip()
        return out.startswith("idle") or out.startswith("mixed")

    # ------------------------------------------------------------------ use

    def run(self, *argv, check=True, timeout=30):
        proc = subprocess.run(argv, capture_output=True, text=True, env=self.env,
                              timeout=timeout)
        if check and proc.returncode != 0:
            raise RuntimeError(f"{' '.join(argv)} failed: {proc.stdout}{proc.stderr}")
        return proc

    def queue(self):
        """``[(job id, comment, state)]`` of the jobs squeue still knows (finished ones too)."""
        out = self.run("squeue", "-h", "--states=all", "-o", "%i|%k|%T", check=False).stdout
        return [tuple(line.split("|", 2)) for line in out.splitlines() if line.count("|") == 2]

    def completed_jobs(self):
        """Every finished job from the job-completion file: a list of dicts of its fields
        (JobId, Name, JobState, TimeLimit, ...)."""
        if not self.jobcomp.exists():
            return []
        return [dict(re.findall(r"(\w+)=(\S*)", line))
                for line in self.jobcomp.read_text().splitlines() if line.strip()]

    def diagnostics(self):
        parts = []
        for f in sorted((self.root / "log").glob("*")):
            text = f.read_text(errors="replace")
            parts.append(f"--- {f.name} (last lines)\n" + "\n".join(text.splitlines()[-15:]))
        return "\n".join(parts)

    # ------------------------------------------------------------------ tear-down

    def _pids(self):
        """PIDs to end: those of the PID files, and those of the processes started here."""
        pids = {}
        for name, f in self.pidfiles.items():
            try:
                pid = int(f.read_text().split()[0])
                with open(f"/proc/{pid}/cmdline", "rb") as fh:
                    mine = name.encode() in fh.read()
            except (OSError, ValueError, IndexError):
                continue
            if mine:          # not a PID reused by another program since
                pids[pid] = name
        for name, proc in self.started:
            if proc.poll() is None:
                pids[proc.pid] = name
        return pids

    def stop(self, timeout=15):
        """Cancel the jobs left, then end slurmd, slurmctld and munged by their PIDs."""
        if self.conf.exists() and any(n == "slurmctld" for n, _ in self.started):
            self.run("scancel", "--full", "--user", "root", check=False)
            end = time.time() + 10
            while time.time() < end and any(s in ("RUNNING", "PENDING", "COMPLETING")
                                            for *_, s in self.queue()):
                time.sleep(0.3)
        by_name = {}
        for pid, name in self._pids().items():
            by_name.setdefault(name, set()).add(pid)
        for name in ("slurmd", "slurmctld", "munged"):
            pids = by_name.get(name, set())
            for pid in pids:
                try:
                    os.kill(pid, signal.SIGTERM)
                except ProcessLookupError:
                    pass
            end = time.time() + timeout
            for pid in pids:
                while time.time() < end and _alive(pid):
                    time.sleep(0.1)
                if _alive(pid):
                    try:
                        os.kill(pid, signal.SIGKILL)
                    except ProcessLookupError:
                        pass
        for _, proc in self.started:
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                pass
        self.started = []


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:   # a zombie of ours counts as gone
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False
