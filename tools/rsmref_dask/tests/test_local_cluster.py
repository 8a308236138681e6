"""The driver on a LocalCluster of 2 workers (issue 18's tests): a job list of three references (two scenes, one at
two RSM sizes) merges to the bits of unsliced renders and a broken job fails alone in its pre-flight, running
nothing; a worker SIGKILLed mid-slice is retried and resumes from its checkpoint; a driver killed and rerun redoes
no finished slice; a driver whose cluster lost every worker gives up after --no-worker-timeout in one line."""
import json
import os
import signal
import subprocess
import sys
import time
import unittest

from rsmref_dask import exr
from rsmref_dask.slice_task import read_log, slice_paths
import support
from support import CORNELL, LEAK_WALL


def starts(work_dir, job, count):
    """Per slice, how many attempts have started (from the slices' logs)."""
    return [sum(e.get("event") == "start" for e in read_log(slice_paths(os.path.join(work_dir, job), i, count)["log"]))
            for i in range(count)]


@unittest.skipUnless(support.have_rsmref(), f"no rsmref binary at {support.RSMREF} (build it first)")
class ThreeJobsAndABrokenOne(unittest.TestCase):
    JOBS = {"cornell-rsm32": (CORNELL, ["--rsm-size", "32", "--resolution", "64x48"]),
            "cornell-rsm64": (CORNELL, ["--rsm-size", "64", "--resolution", "64x48"]),
            "leak-wall": (LEAK_WALL, ["--rsm-size", "32", "--resolution", "48x48", "--tile-size", "8"])}

    @classmethod
    def setUpClass(cls):
        import tempfile
        cls.tmp = tempfile.TemporaryDirectory(prefix="rsmref-dask-")
        d = cls.tmp.name
        cls.unsliced = {name: support.render_unsliced([scene] + flags, os.path.join(d, f"{name}-unsliced.exr"))
                        for name, (scene, flags) in cls.JOBS.items()}
        jobs = [{"name": name, "scene": scene, "args": flags, "output": f"out/{name}.exr", "slices": 3}
                for name, (scene, flags) in cls.JOBS.items()]
        jobs.insert(1, {"name": "broken", "scene": "no-such-scene", "output": "out/broken.exr", "slices": 2})
        cls.work = os.path.join(d, "work")
        cls.result = support.run_driver(support.write_jobs(d, jobs), "--local", "2", "--work-dir", cls.work)
        assert os.path.exists(os.path.join(cls.work, "summary.json")), cls.result.stderr
        cls.summary = support.read_summary(cls.work)
        cls.dir = d

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_exit_status_names_the_failed_job(self):
        self.assertEqual(self.result.returncode, 1, self.result.stderr)
        self.assertIn("3 of 4 jobs done; failed: broken", self.result.stderr)

    def test_every_good_job_merges_to_the_unsliced_bits(self):
        for name in self.JOBS:
            with self.subTest(job=name):
                self.assertEqual(self.summary[name]["status"], "merged")
                merged = os.path.join(self.dir, "out", f"{name}.exr")
                self.assertTrue(exr.same_pixels(merged, self.unsliced[name]))
                self.assertEqual(exr.read_string_attributes(merged)["rsmref:params"],
                                 exr.read_string_attributes(self.unsliced[name])["rsmref:params"])

    def test_the_slices_rays_add_up_to_the_unsliced_render(self):
        for name in self.JOBS:
            with self.subTest(job=name):
                unsliced = exr.read_stats(self.unsliced[name])
                job = self.summary[name]
                self.assertGreater(unsliced["raysCast"], 0)
                self.assertEqual(job["raysCast"], unsliced["raysCast"])
                self.assertEqual(sum(s["pairs"] for s in job["slices"]), unsliced["pairs"])
                self.assertEqual(sum(s["culled"] for s in job["slices"]), unsliced["culled"])
                self.assertTrue(all(s["cpuSeconds"] > 0 and s["attempts"] == 1 for s in job["slices"]))
                self.assertEqual(job["retries"], 0)

    def test_the_broken_job_fails_alone_in_its_pre_flight_with_rsmrefs_error(self):
        broken = self.summary["broken"]
        self.assertEqual(broken["status"], "failed")
        self.assertEqual(broken["error"]["stage"], "pre-flight")
        self.assertIn("no-such-scene: no such file or folder", broken["error"]["message"])
        self.assertEqual([s["attempts"] for s in broken["slices"]], [0, 0])  # no slice ran
        self.assertFalse(os.path.exists(os.path.join(self.work, "broken")))
        self.assertFalse(os.path.exists(os.path.join(self.dir, "out", "broken.exr")))
        self.assertIn("broken: pre-flight failed: ", self.result.stderr)

    def test_the_pre_flight_gives_each_jobs_pairs(self):
        for name in self.JOBS:
            with self.subTest(job=name):
                unsliced = exr.read_stats(self.unsliced[name])
                pre = self.summary[name]["preflight"]
                self.assertEqual(pre["pairs"], unsliced["pairs"])  # every (pixel, light) pair the gather met
                self.assertEqual(pre["vpls"], unsliced["vpls"])

    def test_merged_jobs_leave_only_their_identity_and_marker(self):
        for name in self.JOBS:
            self.assertEqual(sorted(os.listdir(os.path.join(self.work, name))), ["job.json", "merged.json"], name)

    def test_the_summary_table_on_stdout_has_a_row_per_job(self):
        lines = self.result.stdout.splitlines()
        self.assertEqual(lines[0].split()[:4], ["job", "status", "slices", "retries"])
        rows = {line.split()[0]: line.split() for line in lines[1:5]}
        self.assertEqual({k: r[1] for k, r in rows.items()},
                         {"cornell-rsm32": "merged", "cornell-rsm64": "merged", "leak-wall": "merged",
                          "broken": "failed"})
        self.assertEqual(rows["cornell-rsm32"][2], "3/3")
        self.assertEqual(rows["cornell-rsm32"][5], f"{self.summary['cornell-rsm32']['raysCast']:,}")
        self.assertTrue(any(line.startswith("broken: pre-flight: ") for line in lines[5:]), lines)


@unittest.skipUnless(support.have_rsmref(), f"no rsmref binary at {support.RSMREF} (build it first)")
class KilledWorker(unittest.TestCase):
    def test_a_worker_killed_mid_slice_is_retried_and_resumes_from_its_checkpoint(self):
        d = support.temp_dir(self)
        flags = ["--rsm-size", "128", "--resolution", "192x192", "--tile-size", "8"]
        unsliced = support.render_unsliced([CORNELL] + flags, os.path.join(d, "unsliced.exr"))
        work = os.path.join(d, "work")
        driver = support.start_driver(support.write_jobs(d, [{"name": "c", "scene": CORNELL, "args": flags,
                                                             "output": "c.exr", "slices": 2}]),
                                      "--local", "2", "--work-dir", work)
        self.addCleanup(lambda: driver.poll() is None and os.killpg(driver.pid, signal.SIGKILL))
        job_dir = os.path.join(work, "c")

        def running_slice():
            for i in range(2):
                p = slice_paths(job_dir, i, 2)
                events = read_log(p["log"])
                if any(e["event"] == "end" for e in events):
                    continue
                spawned = [e for e in events if e["event"] == "spawn"]
                if not spawned or support.process_gone(spawned[-1]["pid"]):
                    continue
                # Frozen at 8 tiles or more, the slice is still unfinished when its worker is killed.
                tiles = support.freeze_at(spawned[-1]["pid"], p["ck"], 8)
                if tiles is not None:
                    start = [e for e in events if e["event"] == "start"][-1]
                    return i, start["workerPid"], spawned[-1]["pid"], tiles
            return None
        index, worker_pid, rsmref_pid, tiles_at_kill = support.wait_for(running_slice, 120,
                                                                        "a slice with 8 tiles done")
        os.kill(worker_pid, signal.SIGKILL)
        support.wait_for(lambda: support.process_gone(rsmref_pid), 10, "the killed worker's rsmref to exit with it")
        out, _ = driver.communicate(timeout=300)
        self.assertEqual(driver.returncode, 0, out)
        self.assertTrue(exr.same_pixels(os.path.join(d, "c.exr"), unsliced))
        job = support.read_summary(work)["c"]
        killed = job["slices"][index]
        self.assertEqual((killed["attempts"], killed["retries"], job["retries"]), (2, 1, 1))
        self.assertNotEqual(killed["workers"][0], killed["workers"][1])  # the dead worker's address is gone
        self.assertGreaterEqual(killed["resumedTiles"][0], tiles_at_kill)
        self.assertLess(killed["resumedTiles"][0], 192 * 192 // 64 // 2)
        self.assertEqual(job["raysCast"], exr.read_stats(unsliced)["raysCast"])


@unittest.skipUnless(support.have_rsmref(), f"no rsmref binary at {support.RSMREF} (build it first)")
class KilledDriver(unittest.TestCase):
    def test_a_rerun_after_the_driver_was_killed_redoes_no_finished_slice(self):
        d = support.temp_dir(self)
        flags = {"a": ["--rsm-size", "64", "--resolution", "96x96", "--tile-size", "8"],
                 "b": ["--rsm-size", "48", "--resolution", "96x96", "--tile-size", "8"]}
        unsliced = {k: support.render_unsliced([CORNELL] + f, os.path.join(d, f"{k}-unsliced.exr"))
                    for k, f in flags.items()}
        jobs = support.write_jobs(d, [{"name": k, "scene": CORNELL, "args": f, "output": f"{k}.exr", "slices": 4}
                                      for k, f in flags.items()])
        work = os.path.join(d, "work")
        driver = support.start_driver(jobs, "--local", "2", "--work-dir", work)
        self.addCleanup(lambda: driver.poll() is None and os.killpg(driver.pid, signal.SIGKILL))
        part = lambda job, i: slice_paths(os.path.join(work, job), i, 4)["exr"]
        support.wait_for(lambda: any(os.path.exists(part("a", i)) for i in range(4)), 120, "a finished slice")
        os.killpg(driver.pid, signal.SIGKILL)  # the driver and its LocalCluster, as when its machine goes down
        driver.communicate(timeout=60)
        finished = {k: [os.path.exists(part(k, i)) for i in range(4)] for k in flags}
        self.assertFalse(os.path.exists(os.path.join(d, "a.exr")), "killed before job a could merge")
        before = {k: starts(work, k, 4) for k in flags}

        rerun = support.run_driver(jobs, "--local", "2", "--work-dir", work)
        self.assertEqual(rerun.returncode, 0, rerun.stderr)
        attempts = lambda: {k: [s["attempts"] for s in job["slices"]] for k, job in support.read_summary(work).items()}
        after = attempts()  # the slices' logs went with the merge; the summary counted them first
        for k in flags:
            self.assertTrue(exr.same_pixels(os.path.join(d, f"{k}.exr"), unsliced[k]), k)
            for i in range(4):
                if finished[k][i]:
                    self.assertEqual(after[k][i], before[k][i], f"finished slice {k}/{i} was rendered again")
                else:
                    self.assertEqual(after[k][i], before[k][i] + 1, f"slice {k}/{i}")
        self.assertGreater(sum(map(sum, finished.values())), 0)

        mtime = {k: os.stat(os.path.join(d, f"{k}.exr")).st_mtime_ns for k in flags}
        third = support.run_driver(jobs, "--local", "2", "--work-dir", work)
        self.assertEqual(third.returncode, 0, third.stderr)
        self.assertEqual(attempts(), after)
        self.assertEqual({k: s["status"] for k, s in support.read_summary(work).items()}, {"a": "skipped", "b": "skipped"})
        self.assertEqual({k: os.stat(os.path.join(d, f"{k}.exr")).st_mtime_ns for k in flags}, mtime)


def outside_cluster(test, folder, workers):
    """A scheduler and `workers` workers (no nanny: a killed one stays dead) started as their own processes, as a
    user's cluster is; stopped when the test ends. Returns the scheduler's address."""
    def start(argv, env=None):
        p = subprocess.Popen([sys.executable, "-m"] + argv, env=env, stdin=subprocess.DEVNULL,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        test.addCleanup(lambda: p.poll() is None and (os.killpg(p.pid, signal.SIGKILL), p.wait()))
    scheduler_file = os.path.join(folder, "scheduler.json")
    start(["distributed.cli.dask_scheduler", "--scheduler-file", scheduler_file, "--host", "127.0.0.1",
           "--port", "0", "--dashboard-address", ":0"])

    def address_of():
        try:
            with open(scheduler_file, encoding="utf-8") as f:
                return json.load(f).get("address")
        except (OSError, ValueError):  # not written yet, or half written
            return None
    address = support.wait_for(address_of, 60, "the scheduler's address")
    for _ in range(workers):
        start(["distributed.cli.dask_worker", address, "--no-nanny", "--nthreads", "1", "--memory-limit", "0"],
              env=support.driver_env())
    from distributed import Client
    with Client(address, timeout=60) as client:  # joined before the driver counts them
        client.wait_for_workers(n_workers=workers, timeout=60)
    return address


@unittest.skipUnless(support.have_rsmref(), f"no rsmref binary at {support.RSMREF} (build it first)")
class NoWorkerLeft(unittest.TestCase):
    """An outside scheduler whose one worker (no nanny to restart it) is SIGKILLed mid-slice: the scheduler keeps
    the slice waiting for a worker that never comes. The driver waited for ever; now it fails the job after
    --no-worker-timeout seconds without a worker, in one line, and exits 1."""

    def test_a_cluster_that_lost_every_worker_fails_its_jobs_in_one_line(self):
        d = support.temp_dir(self)
        address = outside_cluster(self, d, workers=1)
        flags = ["--rsm-size", "128", "--resolution", "192x192", "--tile-size", "8"]
        work = os.path.join(d, "work")
        driver = support.start_driver(support.write_jobs(d, [{"name": "c", "scene": CORNELL, "args": flags,
                                                             "output": "c.exr", "slices": 1}]),
                                      "--scheduler", address, "--work-dir", work, "--no-worker-timeout", "3")
        self.addCleanup(lambda: driver.poll() is None and os.killpg(driver.pid, signal.SIGKILL))

        def running():
            events = read_log(slice_paths(os.path.join(work, "c"), 0, 1)["log"])
            start = [e for e in events if e["event"] == "start"]
            return start and [e for e in events if e["event"] == "spawn"] and start[-1]["workerPid"]
        worker_pid = support.wait_for(running, 120, "the slice to start")
        os.kill(worker_pid, signal.SIGKILL)
        killed = time.monotonic()
        out, _ = driver.communicate(timeout=120)
        self.assertEqual(driver.returncode, 1, out)
        self.assertLess(time.monotonic() - killed, 60, out)
        lines = [line for line in out.splitlines() if line.startswith("rsmref-dask: no worker in the cluster")]
        self.assertEqual(len(lines), 1, out)
        self.assertIn("for 3 s with 1 task waiting", lines[0])
        job = support.read_summary(work)["c"]
        self.assertEqual(job["status"], "failed")
        self.assertIn("no worker in the cluster", job["error"]["message"])
        self.assertFalse(os.path.exists(os.path.join(d, "c.exr")))


@unittest.skipUnless(support.have_rsmref(), f"no rsmref binary at {support.RSMREF} (build it first)")
class FewerWorkersThanAskedFor(unittest.TestCase):
    def test_min_workers_not_reached_warns_once_and_goes_on_with_those_there(self):
        d = support.temp_dir(self)
        flags = ["--rsm-size", "16", "--resolution", "32x32", "--tile-size", "8"]
        unsliced = support.render_unsliced([CORNELL] + flags, os.path.join(d, "unsliced.exr"))
        jobs = support.write_jobs(d, [{"name": "c", "scene": CORNELL, "args": flags, "output": "c.exr",
                                       "slices": 2}])
        address = outside_cluster(self, d, workers=1)
        start = time.monotonic()
        done = support.run_driver(jobs, "--scheduler", address, "--min-workers", "3", "--no-worker-timeout", "2",
                                  "--work-dir", os.path.join(d, "work"), timeout=120)
        self.assertEqual(done.returncode, 0, done.stderr)
        self.assertGreaterEqual(time.monotonic() - start, 2.0)
        lines = [line for line in done.stderr.splitlines() if "--min-workers" in line]
        self.assertEqual(lines, ["rsmref-dask: warning: 1 of --min-workers 3 workers joined in 2 s; going on with 1 "
                                 "(--no-worker-timeout S waits longer)"], done.stderr)
        self.assertTrue(exr.same_pixels(os.path.join(d, "c.exr"), unsliced))

    def test_min_workers_above_the_local_cluster_is_refused_before_it_starts(self):
        d = support.temp_dir(self)
        jobs = support.write_jobs(d, [{"name": "c", "scene": CORNELL, "args": ["--rsm-size", "16"],
                                       "output": "c.exr", "slices": 2}])
        start = time.monotonic()
        done = support.run_driver(jobs, "--local", "2", "--min-workers", "3", "--work-dir", os.path.join(d, "w"))
        self.assertEqual(done.returncode, 2, done.stderr)
        self.assertLess(time.monotonic() - start, 30)  # not the no-worker timeout's 600 s wait
        self.assertEqual(done.stderr.strip().splitlines(),
                         ["rsmref-dask: --min-workers 3 exceeds --local 2: no more than 2 workers can join; ask "
                          "for at most 2, or for more workers"])
        self.assertFalse(os.path.exists(os.path.join(d, "w")))


if __name__ == "__main__":
    unittest.main()
