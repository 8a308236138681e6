"""Schedules the slices of every job on a Dask cluster, retries failed slices, merges each job when its last
slice lands, and writes the summary. State lives in the work folder (shared with the workers):

    WORK/JOB/job.json                      the job's identity (flags, slice count, scene and setup by content)
    WORK/JOB/slice-00003-of-00008.exr      a finished slice (rsmref writes it atomically)
    WORK/JOB/slice-00003-of-00008.ck       its checkpoint: a retry resumes from it
    WORK/JOB/slice-00003-of-00008.log      one JSON line per attempt's start and end
    WORK/JOB/slice-00003-of-00008.stderr   rsmref's stderr of every attempt
    WORK/JOB/slice-00003-of-00008.lock     held by rsmref while an attempt runs
    WORK/JOB/parts.txt                     the slices, one per line, for `rsmref merge --parts-from`
    WORK/JOB/merged.json                   the merged output's SHA-256 and the job's summary

(after a merge only job.json and merged.json stay, unless --keep-slices)

so a driver run after a crash reuses every finished slice and merged output of an unchanged job.
"""
import hashlib
import json
import os
import subprocess
import time
import uuid

from . import exr, slice_task
from .slice_task import slice_paths

MAX_ATTEMPTS = 3
POLL_SECONDS = 0.5  # how often the driver, with nothing finished, looks whether the cluster still has a worker


def write_json_atomic(path, data):
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(data, f, indent=2)
        f.write("\n")
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _read_json(path):
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def sha256_file(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def run_merge(rsmref, parts_file, output):
    """`rsmref merge --parts-from` of a job's slices (runs on a worker; standard library only). The parts come
    from a file, so the command line stays short whatever the number of slices."""
    os.makedirs(os.path.dirname(output) or ".", exist_ok=True)
    done = subprocess.run([rsmref, "merge", "--parts-from", parts_file, "-o", output], stdin=subprocess.DEVNULL,
                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"rsmref merge exited with status {done.returncode}: {done.stderr.strip()}")
    return output


def write_parts_file(path, parts):
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write("".join(p + "\n" for p in parts))
    os.replace(tmp, path)


def _last_attempt_stderr(job_dir, index, count):
    text = slice_task.stderr_tail(job_dir, index, count)
    return text.rsplit("--- attempt", 1)[-1].split("\n", 1)[-1].strip() if "--- attempt" in text else text


class JobState:
    def __init__(self, job, work_dir, preflight=None):
        self.job = job
        self.preflight = preflight or {}
        self.dir = os.path.join(work_dir, job.name)
        self.identity = job.identity()
        self.finished = {}      # slice index -> rsmref:stats of its EXR
        self.failures = {}      # slice index -> failed attempts that started
        self.status = "pending"
        self.error = None
        self.started = time.monotonic()
        self.bar = None
        self.merged_summary = None

    def parts(self):
        return [slice_paths(self.dir, i, self.job.slices)["exr"] for i in range(self.job.slices)]

    def parts_file(self):
        return os.path.join(self.dir, "parts.txt")

    def merged_marker(self):
        return os.path.join(self.dir, "merged.json")

    def already_merged(self):
        marker = _read_json(self.merged_marker())
        return (marker is not None and marker.get("identity") == self.identity and os.path.isfile(self.job.output)
                and marker.get("sha256") == sha256_file(self.job.output)), marker

    def prepare(self, log):
        """Reads what earlier runs left: finished slices of the same job are kept, those of a changed one go."""
        os.makedirs(self.dir, exist_ok=True)
        manifest = os.path.join(self.dir, "job.json")
        old = _read_json(manifest)
        if old is not None and old.get("identity") != self.identity:
            stale = [n for n in os.listdir(self.dir) if n.startswith("slice-") or n == "merged.json"]
            log(f"{self.job.name}: the job changed since the last run; discarding {len(stale)} files of the old one")
            for n in stale:
                os.remove(os.path.join(self.dir, n))
        write_json_atomic(manifest, {"identity": self.identity, "argv": self.job.reference_argv(),
                                     "output": self.job.output})
        for i, part in enumerate(self.parts()):
            if os.path.isfile(part):
                self.finished[i] = self.slice_stats(i)

    def slice_stats(self, index):
        try:
            return exr.read_stats(slice_paths(self.dir, index, self.job.slices)["exr"])
        except (OSError, ValueError, exr.ExrError):
            return {}

    def slice_summary(self, index):
        events = slice_task.read_log(slice_paths(self.dir, index, self.job.slices)["log"])
        starts = [e for e in events if e.get("event") == "start"]
        ends = [e for e in events if e.get("event") == "end"]
        stats = self.finished.get(index, {})
        return {"index": index, "done": index in self.finished, "attempts": len(starts),
                "retries": max(0, len(starts) - 1),
                "resumedTiles": [e.get("checkpointTiles", 0) for e in starts[1:]],
                "hosts": sorted({e.get("host", "?") for e in starts}),
                "workers": [e.get("worker") for e in starts],
                "slurmJobs": [e.get("slurmJob") for e in starts],
                "cpuSeconds": round(sum(e.get("cpuSeconds", 0.0) for e in ends), 3),
                "wallSeconds": round(sum(e.get("wallSeconds", 0.0) for e in ends), 3),
                "raysCast": stats.get("raysCast"), "pairs": stats.get("pairs"), "culled": stats.get("culled"),
                "gatherCpuSeconds": stats.get("cpuSeconds")}

    def summary(self):
        slices = [self.slice_summary(i) for i in range(self.job.slices)]
        total = lambda key: sum(s[key] or 0 for s in slices)
        out = {"name": self.job.name, "output": self.job.output, "status": self.status,
               "command": ["rsmref"] + self.job.reference_argv() + ["-o", self.job.output],
               "slices": slices, "raysCast": total("raysCast"), "cpuSeconds": round(total("cpuSeconds"), 3),
               "retries": total("retries"), "wallSeconds": round(time.monotonic() - self.started, 3)}
        if self.preflight:
            out["preflight"] = {k: v for k, v in self.preflight.items() if k != "inputs"}
        if self.error:
            out["error"] = self.error
        return out


class Driver:
    def __init__(self, client, jobs, work_dir, rsmref, slice_threads, progress, keep_slices, log, resources=None,
                 preflight=None, no_worker_timeout=None):
        """preflight: per job, what its dry run printed, or {"error": rsmref's message} (the job then fails at
        once, running nothing). no_worker_timeout: seconds the cluster may have no worker while work waits before
        every unfinished job fails (every worker died, or none ever started); None or 0 waits for ever."""
        self.client, self.work_dir, self.rsmref, self.resources = client, work_dir, rsmref, resources
        self.slice_threads, self.progress, self.keep_slices, self.log = slice_threads, progress, keep_slices, log
        preflight = preflight or [None] * len(jobs)
        self.states = [JobState(j, work_dir, p) for j, p in zip(jobs, preflight)]
        self.pending = {}   # future key -> (kind, state, slice index, attempt)
        self.no_worker_timeout = no_worker_timeout
        self.no_worker_since = None  # time.monotonic() when the cluster was first seen without a worker

    def _submit_slice(self, futures, state, index, attempt):
        key = f"rsmref-slice-{state.job.name}-{index}-{attempt}-{uuid.uuid4().hex[:8]}"
        f = self.client.submit(slice_task.run_slice, self.rsmref, state.job.reference_argv(), state.dir, index,
                               state.job.slices, self.slice_threads, key, key=key, pure=False, retries=0,
                               resources=self.resources)
        self.pending[f.key] = ("slice", state, index, attempt)
        futures.add(f)

    def _submit_merge(self, futures, state):
        key = f"rsmref-merge-{state.job.name}-{uuid.uuid4().hex[:8]}"
        write_parts_file(state.parts_file(), state.parts())
        f = self.client.submit(run_merge, self.rsmref, state.parts_file(), state.job.output, key=key, pure=False)
        self.pending[f.key] = ("merge", state, None, 0)
        state.status = "merging"
        futures.add(f)

    def _started(self, state, index, attempt_key):
        events = slice_task.read_log(slice_paths(state.dir, index, state.job.slices)["log"])
        return any(e.get("event") == "start" and e.get("attempt") == attempt_key for e in events)

    def _fail_job(self, state, message, index=None):
        state.status, state.error = "failed", {"message": message}
        if index is not None:
            state.error.update(slice=index, stderr=_last_attempt_stderr(state.dir, index, state.job.slices))
        for key, (kind, other, _, _) in list(self.pending.items()):
            if other is state:
                self.client.cancel(key)
                del self.pending[key]
        self.log(f"{state.job.name}: failed: {message}")

    def _slice_done(self, futures, state, index):
        state.finished[index] = state.slice_stats(index)
        if state.bar:
            state.bar.update(1)
        if len(state.finished) == state.job.slices:
            self._submit_merge(futures, state)

    def _slice_error(self, futures, state, index, attempt, future):
        exc = future.exception()
        name = type(exc).__name__
        if name == "KilledWorker" and not self._started(state, index, future.key):
            self._submit_slice(futures, state, index, attempt + 1)  # lost before it began: costs no attempt
            return
        state.failures[index] = state.failures.get(index, 0) + 1
        reason = "its worker was lost" if name == "KilledWorker" else str(exc)
        if state.failures[index] >= MAX_ATTEMPTS:
            self._fail_job(state, f"slice {index}/{state.job.slices} failed {MAX_ATTEMPTS} times; last: {reason}",
                           index)
        else:
            self.log(f"{state.job.name}: slice {index}/{state.job.slices} failed ({reason}); retrying")
            self._submit_slice(futures, state, index, attempt + 1)

    def _merged(self, state):
        state.status = "merged"
        summary = state.merged_summary = state.summary()  # before the slices' logs go
        write_json_atomic(state.merged_marker(), {"identity": state.identity, "sha256": sha256_file(state.job.output),
                                                  "summary": summary})
        if not self.keep_slices:  # the summary above has read the logs; job.json and merged.json stay
            leftovers = [state.parts_file()] + [p for i in range(state.job.slices)
                                                for p in slice_paths(state.dir, i, state.job.slices).values()]
            for p in leftovers:
                if os.path.exists(p):
                    os.remove(p)
        if state.bar:
            state.bar.set_postfix_str("merged")
        self.log(f"{state.job.name}: merged -> {state.job.output}")

    def run(self):
        from distributed import as_completed
        futures = as_completed([], with_results=False)
        for position, state in enumerate(self.states):
            if "error" in state.preflight:
                state.status, state.error = "failed", {"message": f"pre-flight: {state.preflight['error']}",
                                                       "stage": "pre-flight"}
                continue
            merged, marker = state.already_merged()
            if merged:
                state.status = "skipped"
                self.log(f"{state.job.name}: {state.job.output} is already merged; skipped")
                continue
            state.prepare(self.log)
            if self.progress:
                from tqdm import tqdm
                state.bar = tqdm(total=state.job.slices, initial=len(state.finished), desc=state.job.name,
                                 unit="slice", position=position, leave=True, dynamic_ncols=True)
            if len(state.finished) == state.job.slices:
                self._submit_merge(futures, state)
            for i in range(state.job.slices):
                if i not in state.finished:
                    self._submit_slice(futures, state, i, 1)
        for future in self._completed(futures):
            entry = self.pending.pop(future.key, None)
            if entry is None:
                continue  # cancelled with its failed job
            kind, state, index, attempt = entry
            if future.status == "finished":
                if kind == "slice":
                    self._slice_done(futures, state, index)
                else:
                    self._merged(state)
            elif kind == "slice":
                self._slice_error(futures, state, index, attempt, future)
            else:
                self._fail_job(state, str(future.exception()))
        for state in self.states:
            if state.bar:
                state.bar.close()
        return self.summaries()

    def _completed(self, futures):
        """The futures as they complete, as iterating as_completed gives them, but ending (with every unfinished
        job failed) once the cluster has had no worker for no_worker_timeout seconds: as_completed alone waits for
        ever for tasks that no worker will run."""
        if not self.no_worker_timeout:
            yield from futures
            return
        while not futures.is_empty():
            if futures.has_ready():
                yield from futures.next_batch(block=False)
                continue
            if self._workers() > 0:
                self.no_worker_since = None
            elif self.no_worker_since is None:
                self.no_worker_since = time.monotonic()
            elif time.monotonic() - self.no_worker_since > self.no_worker_timeout:
                self._give_up(futures)
                return
            time.sleep(POLL_SECONDS)

    def _workers(self):
        try:
            return len(self.client.scheduler_info().get("workers", {}))
        except Exception:  # a scheduler that no longer answers has no worker to offer either
            return 0

    def _give_up(self, futures):
        waiting = len(self.pending)
        message = (f"no worker in the cluster for {self.no_worker_timeout:g} s with {waiting} "
                   f"task{'' if waiting == 1 else 's'} waiting (every worker died, or none started: see the "
                   f"workers' logs); gave up (--no-worker-timeout S waits longer, 0 for ever)")
        for state in self.states:
            if state.status not in ("merged", "skipped", "failed"):
                state.status, state.error = "failed", {"message": message}
        for key in list(self.pending):
            self.client.cancel(key)
        self.pending.clear()
        futures.clear()
        self.log(message)

    def summaries(self):
        out = []
        for state in self.states:
            if state.status == "skipped":
                marker = _read_json(state.merged_marker()) or {}
                out.append(dict(marker.get("summary", {}), status="skipped"))
            elif state.merged_summary is not None:
                out.append(state.merged_summary)
            else:
                out.append(state.summary())
        return out
