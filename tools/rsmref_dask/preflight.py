"""The pre-flight check: `rsmref reference ... --dry-run` of every job before anything is submitted. rsmref loads
the scene and setup file, rasterizes the RSM and G-buffer and checks every flag as the render would, then prints
the pixel lights, tiles and (pixel, light) pairs (the gather's cost) and the files it reads; a job it refuses fails
at once, with rsmref's message, instead of after slices x attempts renders on the cluster."""
import json
import os
import subprocess
from concurrent.futures import ThreadPoolExecutor


class Checked:
    """What the dry run said of one job: info (vpls, tiles, pairs, inputs) or error (rsmref's message)."""

    def __init__(self, info=None, error=None):
        self.info, self.error = info, error


def dry_run(rsmref, job, timeout=600):
    argv = [rsmref] + job.reference_argv() + ["--dry-run", "--threads", "1"]
    try:
        done = subprocess.run(argv, stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return Checked(error=f"rsmref reference --dry-run took more than {timeout} s")
    if done.returncode != 0:
        lines = done.stderr.strip().splitlines()
        return Checked(error=lines[-1] if lines else f"rsmref reference --dry-run exited {done.returncode}")
    try:
        return Checked(info=json.loads(done.stdout.strip().splitlines()[-1]))
    except (ValueError, IndexError):
        return Checked(error=f"rsmref reference --dry-run printed no JSON: {done.stdout[:200]!r}")


def check_jobs(rsmref, jobs):
    """Checked per job, in job order (the dry runs run side by side, one thread of rsmref each)."""
    with ThreadPoolExecutor(max_workers=max(1, min(len(jobs), os.cpu_count() or 1))) as pool:
        return list(pool.map(lambda job: dry_run(rsmref, job), jobs))
