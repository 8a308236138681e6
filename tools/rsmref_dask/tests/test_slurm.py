"""The driver on a real one-node Slurm (slurm_node.OneNodeSlurm: munged, slurmctld, slurmd from Debian's packages,
started for this module and stopped after it, also when a test fails): the `--sbatch-array` scripts through the real
sbatch and merged; `--slurm` through dask-jobqueue with 2 Slurm jobs as workers; a Slurm job cancelled (scancel)
mid-slice and the slice resumed from its checkpoint on the other. Every result has the bits of an unsliced render.
Skips, saying why, where Slurm is not installed or cannot start."""
import json
import os
import re
import signal
import subprocess
import time
import unittest

from rsmref_dask import exr
from rsmref_dask.slice_task import read_log, slice_paths
import slurm_node
import support
from support import CORNELL

SLURM = None
WHY_NOT = None
TIMINGS = {}  # printed at the end: the wall times docs/results.md quotes


def setUpModule():
    global SLURM, WHY_NOT
    if not support.have_rsmref():
        WHY_NOT = f"no rsmref binary at {support.RSMREF} (build it first)"
        return
    node = slurm_node.OneNodeSlurm()
    try:
        SLURM = node.__enter__()
    except slurm_node.Unavailable as e:
        WHY_NOT = f"no one-node Slurm here: {e}"


def tearDownModule():
    if SLURM is not None:
        SLURM.stop()
    if TIMINGS:
        print("\nrsmref-dask on Slurm, wall seconds:", json.dumps(TIMINGS, sort_keys=True), flush=True)


class OnSlurm(unittest.TestCase):
    def setUp(self):
        if SLURM is None:
            self.skipTest(WHY_NOT)
        self.assertTrue(SLURM.wait_idle(30), f"jobs of an earlier test still queued: {SLURM.jobs()}")

    def unsliced(self, d, flags):
        start = time.monotonic()
        out = support.render_unsliced([CORNELL] + flags, os.path.join(d, "unsliced.exr"))
        return out, time.monotonic() - start

    def slurm_driver(self, jobs, work, jobs_count=2):
        # The workers get no PYTHONPATH: they import distributed from the venv, never rsmref_dask (its slice code
        # travels pickled by value), as on a cluster whose nodes see only the venv.
        return ["--slurm", "--slurm-jobs", str(jobs_count), "--slurm-cores", "1", "--slurm-memory", "1GB",
                "--slurm-walltime", "00:10:00", "--work-dir", work, "--slurm-prologue", "unset PYTHONPATH"]


class SbatchArrayOnSlurm(OnSlurm):
    def test_the_array_scripts_run_on_slurm_and_merge_to_the_unsliced_bits(self):
        d = support.temp_dir(self)
        flags = ["--rsm-size", "24", "--resolution", "48x48", "--tile-size", "8"]
        unsliced, alone = self.unsliced(d, flags)
        jobs = support.write_jobs(d, [{"name": "cb", "scene": CORNELL, "args": flags, "output": "out/cb.exr",
                                       "slices": 3}])
        work = os.path.join(d, "work 50% $(x)")  # a space, a Slurm %-pattern and shell syntax in the path
        scripts = os.path.join(d, "sbatch")
        made = support.run_driver(jobs, "--sbatch-array", scripts, "--work-dir", work, "--slurm-cores", "1",
                                  "--slurm-memory", "500M", "--slurm-walltime", "00:05:00", env=SLURM.env)
        self.assertEqual(made.returncode, 0, made.stderr)
        start = time.monotonic()
        submitted = SLURM.run(["bash", os.path.join(scripts, "submit.sh")])
        merge_id = submitted.stdout.split()[0]
        self.assertTrue(SLURM.wait_idle(120), f"still queued: {SLURM.jobs()}")
        TIMINGS["sbatchArray"] = {"slurm": round(time.monotonic() - start, 2), "unsliced": round(alone, 2)}
        merged = os.path.join(d, "out", "cb.exr")
        self.assertTrue(os.path.exists(merged), self.slurm_logs(work))
        self.assertTrue(exr.same_pixels(merged, unsliced))
        self.assertEqual(exr.read_stats(merged)["raysCast"], exr.read_stats(unsliced)["raysCast"])
        # Slurm wrote each task's log where the #SBATCH --output line said, % and all.
        logs = sorted(n for n in os.listdir(os.path.join(work, "cb")) if n.startswith("slurm-"))
        self.assertEqual(logs, ["slurm-merge.out", "slurm-slice-0.out", "slurm-slice-1.out", "slurm-slice-2.out"])
        self.assertTrue(merge_id.isdigit(), submitted.stdout)

    def test_a_requeued_array_task_resumes_from_its_checkpoint(self):
        d = support.temp_dir(self)
        flags = ["--rsm-size", "96", "--resolution", "160x160", "--tile-size", "8"]
        unsliced, _ = self.unsliced(d, flags)
        jobs = support.write_jobs(d, [{"name": "cb", "scene": CORNELL, "args": flags, "output": "cb.exr",
                                       "slices": 2}])
        work, scripts = os.path.join(d, "work"), os.path.join(d, "sbatch")
        made = support.run_driver(jobs, "--sbatch-array", scripts, "--work-dir", work, "--slurm-cores", "1",
                                  "--slurm-memory", "500M", env=SLURM.env)
        self.assertEqual(made.returncode, 0, made.stderr)
        # The array alone: after a requeue Slurm 22.05 may hold the merge's afterok dependency as never satisfied
        # (2 runs of 4 here), so the merge job is submitted once the array is done (docs/distributed.md).
        SLURM.run(["sbatch", os.path.join(scripts, "cb.slices.sbatch")])
        checkpoint = slice_paths(os.path.join(work, "cb"), 0, 2)["ck"]
        def frozen_task():
            # Frozen at 8 tiles or more, the task is still unfinished when Slurm requeues (kills) it.
            for pid in support.rsmref_pids_with(checkpoint):
                tiles = support.freeze_at(pid, checkpoint, 8)
                if tiles is not None:
                    return pid, tiles
            return None
        frozen = support.wait_for(frozen_task, 120, "8 tiles in slice 0's checkpoint")
        self.addCleanup(lambda: support.process_gone(frozen[0]) or os.kill(frozen[0], signal.SIGKILL))
        tiles_at_requeue = frozen[1]
        task = support.wait_for(lambda: [j for j, s in SLURM.jobs().items() if j.endswith("_0") and s == "RUNNING"],
                                30, "array task 0 running")[0]
        SLURM.run(["scontrol", "requeue", task])
        # Slurm holds a requeued job back for a while (its begin time); start it again at once.
        support.wait_for(lambda: SLURM.jobs().get(task) == "PENDING", 30, "the requeued task pending")
        SLURM.run(["scontrol", "update", f"JobId={task}", "StartTime=now"])
        self.assertTrue(SLURM.wait_idle(180), f"still queued: {SLURM.jobs()}")
        log_path = os.path.join(work, "cb", "slurm-slice-0.out")
        if not os.path.exists(slice_paths(os.path.join(work, "cb"), 0, 2)["exr"]):
            # Slurm 22.05 under load sometimes drops a requeued array task instead of running it again (seen 2 of
            # 5 runs with other tests beside it). What is tested is the resume, so the task is submitted again.
            with open(log_path, encoding="utf-8", errors="replace") as f:
                self.assertNotIn("resuming from", f.read())
            SLURM.run(["sbatch", "--array=0", os.path.join(scripts, "cb.slices.sbatch")])
            self.assertTrue(SLURM.wait_idle(180), f"still queued: {SLURM.jobs()}")
        SLURM.run(["sbatch", os.path.join(scripts, "cb.merge.sbatch")])
        self.assertTrue(SLURM.wait_idle(60), f"still queued: {SLURM.jobs()}")
        self.assertTrue(os.path.exists(os.path.join(d, "cb.exr")), self.slurm_logs(work))
        self.assertTrue(exr.same_pixels(os.path.join(d, "cb.exr"), unsliced))
        with open(os.path.join(work, "cb", "slurm-slice-0.out"), encoding="utf-8", errors="replace") as f:
            log = f.read()
        resumed = re.findall(r"resuming from \S+ \((\d+) tiles done", log)
        self.assertEqual(len(resumed), 1, log[-2000:])  # the second run of the task, in the appended log
        self.assertGreaterEqual(int(resumed[0]), tiles_at_requeue)
        self.assertLess(int(resumed[0]), 400 // 2)
        TIMINGS["requeued"] = {"tilesAtRequeue": tiles_at_requeue, "resumedTiles": int(resumed[0]), "sliceTiles": 200}

    def slurm_logs(self, work):
        text = []
        for root, _, names in os.walk(work):
            for n in names:
                if n.endswith(".out"):
                    with open(os.path.join(root, n), encoding="utf-8", errors="replace") as f:
                        text.append(f"{n}: {f.read()[-500:]}")
        return "\n".join(text) or "(no Slurm logs)"


class DaskJobqueueOnSlurm(OnSlurm):
    def test_a_slurm_that_cannot_be_reached_is_exit_status_2(self):
        d = support.temp_dir(self)
        jobs = support.write_jobs(d, [{"scene": CORNELL, "args": ["--rsm-size", "16"], "output": "x.exr"}])
        conf = os.path.join(d, "slurm.conf")  # a controller on a port nothing listens on
        with open(SLURM.env["SLURM_CONF"], encoding="utf-8") as f:
            text = f.read()
        with open(conf, "w", encoding="utf-8") as f:
            f.write(re.sub(r"SlurmctldPort=\d+", f"SlurmctldPort={slurm_node._free_port()}", text))
        done = support.run_driver(jobs, *self.slurm_driver(jobs, os.path.join(d, "work")), timeout=120,
                                  env=dict(SLURM.env, SLURM_CONF=conf))
        self.assertEqual(done.returncode, 2, done.stderr)
        self.assertIn("cannot reach Slurm", done.stderr)

    def test_two_slurm_jobs_as_workers_merge_to_the_unsliced_bits(self):
        d = support.temp_dir(self)
        flags = ["--rsm-size", "48", "--resolution", "96x96", "--tile-size", "8"]
        unsliced, alone = self.unsliced(d, flags)
        jobs = support.write_jobs(d, [{"name": "cb", "scene": CORNELL, "args": flags, "output": "cb.exr",
                                       "slices": 6}])
        work = os.path.join(d, "work")
        start = time.monotonic()
        # --min-workers 2: no slice starts before both Slurm jobs have joined, so each runs one of the first two
        # (a slice lasts 0.3 s, less than the second job takes to start).
        done = support.run_driver(jobs, *self.slurm_driver(jobs, work), "--min-workers", "2", timeout=240,
                                  env=SLURM.env)
        TIMINGS["daskJobqueue"] = {"slurm": round(time.monotonic() - start, 2), "unsliced": round(alone, 2)}
        self.assertEqual(done.returncode, 0, done.stderr)
        self.assertTrue(exr.same_pixels(os.path.join(d, "cb.exr"), unsliced))
        job = support.read_summary(work)["cb"]
        slurm_jobs = {s["slurmJobs"][0] for s in job["slices"]}
        self.assertEqual(len(slurm_jobs), 2, job["slices"])  # both Slurm jobs rendered slices
        self.assertTrue(all(j and j.isdigit() for j in slurm_jobs), slurm_jobs)
        self.assertEqual(job["raysCast"], exr.read_stats(unsliced)["raysCast"])
        self.assertTrue(SLURM.wait_idle(60), f"the driver left Slurm jobs behind: {SLURM.jobs()}")


class CancelledSlurmJob(OnSlurm):
    def test_a_slurm_job_cancelled_mid_slice_is_resumed_from_its_checkpoint_by_the_other(self):
        d = support.temp_dir(self)
        flags = ["--rsm-size", "64", "--resolution", "128x128", "--tile-size", "8"]
        unsliced, alone = self.unsliced(d, flags)
        jobs = support.write_jobs(d, [{"name": "cb", "scene": CORNELL, "args": flags, "output": "cb.exr",
                                       "slices": 2}])
        work = os.path.join(d, "work")
        start = time.monotonic()
        driver = support.start_driver(jobs, *self.slurm_driver(jobs, work), env=SLURM.env)
        self.addCleanup(lambda: driver.poll() is None and os.killpg(driver.pid, signal.SIGKILL))
        job_dir = os.path.join(work, "cb")

        def running_slice():
            for i in range(2):
                p = slice_paths(job_dir, i, 2)
                events = read_log(p["log"])
                starts = [e for e in events if e["event"] == "start"]
                spawned = [e for e in events if e["event"] == "spawn"]
                if not starts or not spawned or any(e["event"] == "end" for e in events):
                    continue
                # Frozen at 8 tiles or more, the slice is still unfinished when its Slurm job is cancelled.
                tiles = support.freeze_at(spawned[-1]["pid"], p["ck"], 8)
                if tiles is not None:
                    return i, starts[-1]["slurmJob"], spawned[-1]["pid"], tiles
            return None
        index, slurm_job, rsmref_pid, tiles_at_cancel = support.wait_for(running_slice, 180,
                                                                         "a slice with 8 tiles in its checkpoint")
        self.addCleanup(lambda: support.process_gone(rsmref_pid) or os.kill(rsmref_pid, signal.SIGKILL))
        SLURM.run(["scancel", slurm_job])
        out, _ = driver.communicate(timeout=240)
        TIMINGS["cancelled"] = {"slurm": round(time.monotonic() - start, 2), "unsliced": round(alone, 2)}
        self.assertEqual(driver.returncode, 0, out)
        self.assertTrue(exr.same_pixels(os.path.join(d, "cb.exr"), unsliced))
        job = support.read_summary(work)["cb"]
        cancelled = job["slices"][index]
        self.assertEqual((cancelled["attempts"], cancelled["retries"]), (2, 1), cancelled)
        self.assertEqual(cancelled["slurmJobs"][0], slurm_job)
        self.assertNotEqual(cancelled["slurmJobs"][1], slurm_job)  # the other Slurm job took it over
        resumed = cancelled["resumedTiles"][0]
        self.assertGreaterEqual(resumed, tiles_at_cancel)
        self.assertLess(resumed, 128 * 128 // 64 // 2)  # not finished when cancelled: the retry rendered the rest
        self.assertEqual(job["raysCast"], exr.read_stats(unsliced)["raysCast"])
        TIMINGS["cancelled"].update(tilesAtCancel=tiles_at_cancel, resumedTiles=resumed,
                                    sliceTiles=128 * 128 // 64 // 2)


if __name__ == "__main__":
    unittest.main()
