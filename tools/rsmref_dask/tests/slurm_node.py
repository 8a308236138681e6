"""A real one-node Slurm cluster for the driver's tests: munged, slurmctld and slurmd from Debian's `munge` and
`slurm-wlm` packages, started from a generated slurm.conf in a temp folder (private munge key and socket, free
ports, state and logs all in that folder) and stopped afterwards, also when a test fails.

    with OneNodeSlurm() as slurm:        # raises Unavailable (a reason to skip) where it cannot start
        subprocess.run(["sbatch", ...], env=slurm.env)

Every Slurm command must run with slurm.env (SLURM_CONF points at the generated file). The recipe is the one in
docs/distributed.md ("Try it on a one-node Slurm"), which a user can follow by hand.
"""
import os
import shutil
import signal
import socket
import subprocess
import tempfile
import time

DAEMONS = ("munged", "slurmctld", "slurmd")
COMMANDS = ("sbatch", "squeue", "scancel", "sinfo", "scontrol")


class Unavailable(Exception):
    """Why a one-node Slurm cannot run here (the tests skip with this message)."""


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _find(name):
    for folder in ("/usr/sbin", "/usr/bin", "/sbin", "/bin"):
        path = os.path.join(folder, name)
        if os.access(path, os.X_OK):
            return path
    return shutil.which(name)


def _memory_mib():
    with open("/proc/meminfo", encoding="ascii") as f:
        for line in f:
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) // 1024
    return 1024


def _pid_alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def slurm_conf(folder, host, cpus, memory_mib, ctld_port, slurmd_port, munge_socket):
    """The minimal slurm.conf of a one-node cluster whose state, logs and pid files all live in folder."""
    j = lambda name: os.path.join(folder, name)
    return "\n".join([
        "ClusterName=rsmreftest", f"SlurmctldHost={host}(127.0.0.1)", "SlurmUser=root", "SlurmdUser=root",
        f"SlurmctldPort={ctld_port}", f"SlurmdPort={slurmd_port}",
        f"AuthType=auth/munge", f"AuthInfo=socket={munge_socket}", "CredType=cred/munge",
        f"StateSaveLocation={j('state')}", f"SlurmdSpoolDir={j('spool')}",
        f"SlurmctldPidFile={j('slurmctld.pid')}", f"SlurmdPidFile={j('slurmd.pid')}",
        f"SlurmctldLogFile={j('slurmctld.log')}", f"SlurmdLogFile={j('slurmd.log')}",
        "ProctrackType=proctrack/linuxproc", "TaskPlugin=task/none", "SelectType=select/cons_tres",
        "SelectTypeParameters=CR_Core", "ReturnToService=2", "MpiDefault=none", "JobAcctGatherType=jobacct_gather/none",
        "SchedulerType=sched/backfill", "SlurmctldTimeout=30", "SlurmdTimeout=30", "InactiveLimit=0", "KillWait=2",
        "MinJobAge=300", "SchedulerParameters=sched_interval=1",
        f"NodeName={host} NodeAddr=127.0.0.1 CPUs={cpus} RealMemory={memory_mib} State=UNKNOWN",
        f"PartitionName=debug Nodes={host} Default=YES MaxTime=INFINITE State=UP", ""])


class OneNodeSlurm:
    def __init__(self, start_timeout=30.0):
        self.start_timeout = start_timeout
        self.dir = None
        self.env = None
        self._pids = {}

    def __enter__(self):
        missing = [n for n in DAEMONS + COMMANDS if not _find(n)]
        if missing:
            raise Unavailable(f"no {', '.join(missing)} here (Debian packages slurm-wlm and munge; ./scripts/test "
                              "installs them when apt can, as optional packages)")
        if os.geteuid() != 0:
            raise Unavailable("a one-node Slurm needs root here (slurmd runs jobs as their users)")
        self.dir = tempfile.mkdtemp(prefix="rsmref-slurm-")
        try:
            self._start()
        except BaseException:
            self.stop()
            raise
        return self

    def __exit__(self, *exc):
        self.stop()
        return False

    def path(self, name):
        return os.path.join(self.dir, name)

    def _log_tail(self, name, lines=8):
        try:
            with open(self.path(name), encoding="utf-8", errors="replace") as f:
                return " | ".join(f.read().strip().splitlines()[-lines:])
        except OSError:
            return "(no log)"

    def _start(self):
        os.chmod(self.dir, 0o755)  # munged refuses a socket folder that others can write
        for sub in ("state", "spool", "munge"):
            os.makedirs(self.path(sub), mode=0o700)
        key = self.path("munge/munge.key")
        with open(key, "wb") as f:
            f.write(os.urandom(1024))
        os.chmod(key, 0o400)
        munge_socket = self.path("munge/munge.socket")
        subprocess.run([_find("munged"), "--force", f"--socket={munge_socket}", f"--key-file={key}",
                        f"--pid-file={self.path('munge/munged.pid')}", f"--log-file={self.path('munged.log')}",
                        f"--seed-file={self.path('munge/munged.seed')}"],
                       check=False, stdin=subprocess.DEVNULL, capture_output=True, timeout=20)
        self._pids["munged"] = self._read_pid("munge/munged.pid", "munged", "munged.log")
        host = socket.gethostname().split(".")[0]
        conf = self.path("slurm.conf")
        with open(conf, "w", encoding="utf-8") as f:
            f.write(slurm_conf(self.dir, host, os.cpu_count() or 1, max(256, _memory_mib() - 1024), _free_port(),
                               _free_port(), munge_socket))
        self.env = dict(os.environ, SLURM_CONF=conf)
        for daemon in ("slurmctld", "slurmd"):
            done = subprocess.run([_find(daemon), "-f", conf], env=self.env, stdin=subprocess.DEVNULL,
                                  capture_output=True, text=True, timeout=30)
            if done.returncode != 0:
                raise Unavailable(f"{daemon} did not start (exit {done.returncode}): "
                                  f"{(done.stderr or self._log_tail(daemon + '.log')).strip()[-400:]}")
            self._pids[daemon] = self._read_pid(f"{daemon}.pid", daemon, f"{daemon}.log")
        deadline = time.monotonic() + self.start_timeout
        while time.monotonic() < deadline:
            state = self.run(["sinfo", "-h", "-o", "%T"], check=False).stdout.strip()
            if state in ("idle", "mixed", "allocated"):
                return
            time.sleep(0.3)
        raise Unavailable(f"the node did not become idle in {self.start_timeout:.0f} s (sinfo: '{state}'); "
                          f"slurmd: {self._log_tail('slurmd.log')}")

    def _read_pid(self, name, daemon, log):
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            try:
                with open(self.path(name), encoding="ascii") as f:
                    pid = int(f.read().strip())
                if _pid_alive(pid):
                    return pid
            except (OSError, ValueError):
                pass
            time.sleep(0.1)
        raise Unavailable(f"{daemon} did not start: {self._log_tail(log)}")

    def run(self, argv, check=True, timeout=30):
        done = subprocess.run(argv, env=self.env, stdin=subprocess.DEVNULL, capture_output=True, text=True,
                              timeout=timeout)
        if check and done.returncode != 0:
            raise RuntimeError(f"{' '.join(argv)} exited {done.returncode}: {done.stderr.strip()}")
        return done

    def jobs(self):
        """{job id: state} of the jobs Slurm still lists (array tasks as ID_TASK)."""
        return self._queue() or {}

    def _queue(self):
        """{job id: state}, or None when squeue failed (a busy slurmctld under load): not the same as empty."""
        try:
            done = self.run(["squeue", "-h", "-o", "%i %T"], check=False)
        except subprocess.TimeoutExpired:
            return None
        if done.returncode != 0:
            return None
        return dict(line.split(None, 1) for line in done.stdout.splitlines() if line.strip())

    def wait_idle(self, timeout):
        """Waits until no job is pending or running; True when it came."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self._queue() == {}:
                return True
            time.sleep(0.3)
        return False

    def stop(self):
        """Cancels every job, then stops slurmd, slurmctld and munged by their PIDs, and removes the folder."""
        if self.env and "slurmctld" in self._pids:
            try:
                self.run(["scancel", "--full", "--user", "root"], check=False, timeout=10)
                self.wait_idle(15)
            except (OSError, subprocess.TimeoutExpired):
                pass
        for daemon in ("slurmd", "slurmctld", "munged"):
            pid = self._pids.pop(daemon, None)
            if pid is None:
                continue
            try:
                os.kill(pid, signal.SIGTERM)
            except ProcessLookupError:
                continue
            deadline = time.monotonic() + 10
            while _pid_alive(pid) and time.monotonic() < deadline:
                time.sleep(0.1)
            if _pid_alive(pid):
                os.kill(pid, signal.SIGKILL)
        if self.dir:
            shutil.rmtree(self.dir, ignore_errors=True)
            self.dir = None
