"""Shared by the driver's tests: the rsmref binary, bundled scenes, unsliced renders and driver runs."""
import json
import os
import signal
import subprocess
import sys
import tempfile
import time

from rsmref_dask.slice_task import checkpoint_tiles

TOOLS = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ROOT = os.path.dirname(TOOLS)
RSMREF = os.environ.get("RSMREF_BINARY", os.path.join(ROOT, "build", "reference", "rsmref"))
CORNELL = os.path.join(ROOT, "data", "cornell-box")
LEAK_WALL = os.path.join(ROOT, "data", "leak-wall")


def have_rsmref():
    return os.path.isfile(RSMREF) and os.access(RSMREF, os.X_OK)


def render_unsliced(argv, output):
    """One plain `rsmref reference` of the same command: what every merged job must equal bit for bit."""
    subprocess.run([RSMREF, "reference"] + argv + ["--quiet", "-o", output], check=True, stdin=subprocess.DEVNULL)
    return output


def write_jobs(folder, jobs, name="jobs.json"):
    path = os.path.join(folder, name)
    with open(path, "w", encoding="utf-8") as f:
        json.dump({"jobs": jobs}, f, indent=1)
    return path


def driver_command(jobs_path, *extra):
    return [sys.executable, "-m", "rsmref_dask", jobs_path, "--rsmref", RSMREF, "--no-progress"] + list(extra)


def driver_env(extra=None):
    env = dict(os.environ, **(extra or {}))
    env["PYTHONPATH"] = TOOLS + os.pathsep + env.get("PYTHONPATH", "")
    return env


def run_driver(jobs_path, *extra, timeout=300, env=None):
    return subprocess.run(driver_command(jobs_path, *extra), env=driver_env(env), stdin=subprocess.DEVNULL,
                          capture_output=True, text=True, timeout=timeout)


def start_driver(jobs_path, *extra, env=None):
    """The driver in a session of its own, so that a test can kill it with its LocalCluster like a crash."""
    return subprocess.Popen(driver_command(jobs_path, *extra), env=driver_env(env), stdin=subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)


def read_summary(work_dir):
    with open(os.path.join(work_dir, "summary.json"), encoding="utf-8") as f:
        return {j["name"]: j for j in json.load(f)["jobs"]}


def wait_for(predicate, timeout, what):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.02)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def temp_dir(test):
    d = tempfile.TemporaryDirectory(prefix="rsmref-dask-")
    test.addCleanup(d.cleanup)
    return d.name


def process_gone(pid):
    """True when pid has exited (a zombie counts: it runs no more)."""
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as f:
            return f.read().rsplit(")", 1)[1].split()[0] == "Z"
    except OSError:
        return True


def rsmref_pids_with(argument):
    """The running rsmref processes with `argument` among their arguments (e.g. a slice's checkpoint path)."""
    pids = []
    for name in os.listdir("/proc"):
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/cmdline", "rb") as f:
                argv = [os.fsdecode(a) for a in f.read().split(b"\0")]
            cwd = os.readlink(f"/proc/{name}/cwd")
        except OSError:
            continue
        if os.path.basename(argv[0]) != "rsmref":
            continue
        # A path argument as the process spelled it: relative to its working folder, maybe through a link.
        if any(os.path.realpath(os.path.join(cwd, a)) == os.path.realpath(argument) for a in argv[1:] if a):
            pids.append(int(name))
    return pids


def freeze_at(pid, checkpoint, at_least):
    """Stops pid (SIGSTOP), then counts its checkpoint's tiles: at `at_least` or more it stays stopped and the count
    is returned; else it runs on and None is returned. Frozen, a slice cannot finish between the count and the kill
    that follows it, however fast its tiles are rendered: the kill tests hold on any machine."""
    try:
        os.kill(pid, signal.SIGSTOP)
    except ProcessLookupError:
        return None
    tiles = checkpoint_tiles(checkpoint)
    if tiles >= at_least:
        return tiles
    os.kill(pid, signal.SIGCONT)
    return None
