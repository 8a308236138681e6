"""What a Dask worker runs for one slice: `rsmref reference ... --tile i/N --checkpoint F -o PART.exr`.

Standard library only (and distributed, to name the worker). Dask sends run_slice by reference (module and
name), so a worker imports this module: the Slurm job script puts this checkout's tools/ on PYTHONPATH
(cli.worker_python_path), and workers need that folder, rsmref and the work folder. Every attempt appends a `start` and an `end` line (JSON) to the slice's
log, so retries and CPU seconds survive a lost worker and a restarted driver.
"""
import ctypes
import fcntl
import json
import os
import signal
import socket
import struct
import subprocess
import time

_PR_SET_PDEATHSIG = 1
_STDERR_TAIL = 4000
_CHECKPOINT_HEADER = 48
_CHECKPOINT_RECORD_FIXED = 56  # u32 x 4, u64 x 4, then 24 bytes per pixel, then a u64 checksum


class SliceFailed(Exception):
    """rsmref exited non-zero; the message carries its exit status and the tail of its stderr."""


class SliceLocked(Exception):
    """Another process (a worker thought lost, still running) holds the slice."""


def slice_paths(job_dir, index, count):
    stem = os.path.join(job_dir, f"slice-{index:05d}-of-{count:05d}")
    return {k: f"{stem}.{k}" for k in ("exr", "ck", "log", "stderr", "lock")}


def checkpoint_tiles(path):
    """Tiles a checkpoint holds (complete records only; rsmref drops a torn one the same way on resume)."""
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError:
        return 0
    pos, tiles = _CHECKPOINT_HEADER, 0
    while pos + 16 <= len(data):
        magic, _, pixels = struct.unpack_from("<4sII", data, pos)
        size = _CHECKPOINT_RECORD_FIXED + 24 * pixels
        if magic != b"TILE" or pos + size > len(data):
            break
        pos, tiles = pos + size, tiles + 1
    return tiles


def _die_with_parent():
    # The rsmref process must not outlive a killed worker: its retry elsewhere appends to the same checkpoint.
    ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)


def _worker_address():
    try:
        from distributed import get_worker
        return get_worker().address
    except (ImportError, ValueError):
        return None


def _lock(path, wait_seconds):
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    deadline = time.monotonic() + wait_seconds
    while True:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return fd
        except BlockingIOError:
            if time.monotonic() > deadline:
                os.close(fd)
                raise SliceLocked(f"{path}: another process still renders this slice") from None
            time.sleep(0.5)


def _log(path, event):
    with open(path, "a", encoding="utf-8") as f:
        f.write(json.dumps(event) + "\n")
        f.flush()
        os.fsync(f.fileno())


def _tail(path):
    try:
        with open(path, "rb") as f:
            f.seek(0, os.SEEK_END)
            f.seek(max(0, f.tell() - _STDERR_TAIL))
            return f.read().decode("utf-8", "replace").strip()
    except OSError:
        return ""


def run_slice(rsmref, argv, job_dir, index, count, threads, attempt, lock_wait_seconds=60.0):
    """Renders slice index/count of `rsmref <argv>` into job_dir; returns what the attempt measured."""
    paths = slice_paths(job_dir, index, count)
    lock_fd = _lock(paths["lock"], lock_wait_seconds)
    try:
        if os.path.exists(paths["exr"]):  # finished by an attempt whose result was lost with its worker
            return {"index": index, "attempt": attempt, "reused": True}
        resumed = checkpoint_tiles(paths["ck"])
        command = [rsmref] + argv + ["--tile", f"{index}/{count}", "--checkpoint", paths["ck"], "--quiet",
                                     "-o", paths["exr"]] + (["--threads", str(threads)] if threads else [])
        _log(paths["log"], {"event": "start", "attempt": attempt, "host": socket.gethostname(),
                            "worker": _worker_address(), "workerPid": os.getpid(), "time": time.time(),
                            "slurmJob": os.environ.get("SLURM_JOB_ID"),
                            "checkpointTiles": resumed})
        start = time.monotonic()
        with open(paths["stderr"], "ab") as err:
            err.write(f"--- attempt {attempt} on {socket.gethostname()}\n".encode())
            err.flush()
            child = subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=err,
                                     preexec_fn=_die_with_parent, pass_fds=(lock_fd,))
            _log(paths["log"], {"event": "spawn", "attempt": attempt, "pid": child.pid})
            _, status, usage = os.wait4(child.pid, 0)
            child.returncode = os.waitstatus_to_exitcode(status)
        result = {"index": index, "attempt": attempt, "host": socket.gethostname(), "exitCode": child.returncode,
                  "wallSeconds": time.monotonic() - start, "cpuSeconds": usage.ru_utime + usage.ru_stime,
                  "checkpointTiles": resumed, "reused": False}
        _log(paths["log"], dict(result, event="end"))
        if child.returncode != 0:
            raise SliceFailed(f"rsmref exited with status {child.returncode}: "
                              f"{_tail(paths['stderr']).splitlines()[-1] if _tail(paths['stderr']) else ''}")
        return result
    finally:
        os.close(lock_fd)


def read_log(path):
    """The events of a slice's log (a line cut short by a kill is skipped)."""
    events = []
    try:
        with open(path, encoding="utf-8") as f:
            for line in f:
                try:
                    events.append(json.loads(line))
                except ValueError:
                    pass
    except OSError:
        pass
    return events


def stderr_tail(job_dir, index, count):
    return _tail(slice_paths(job_dir, index, count)["stderr"])
