"""The driver's command line without a cluster: scripts/rsmref-dask respects --rsmref (no build), a missing rsmref
is exit status 2 as documented, a merge of 100,000 slices stays a short command line (--parts-from), and the
summary table."""
import os
import shutil
import stat
import subprocess
import sys
import unittest

from rsmref_dask import cli, driver
import support


def write_executable(path, text):
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)
    os.chmod(path, os.stat(path).st_mode | stat.S_IXUSR)


class WrapperScript(unittest.TestCase):
    """scripts/rsmref-dask in a copy of the checkout whose build/ is missing and whose scripts/build only records
    that it ran."""

    def setUp(self):
        self.root = support.temp_dir(self)
        os.makedirs(os.path.join(self.root, "scripts"))
        shutil.copy(os.path.join(support.ROOT, "scripts", "rsmref-dask"), os.path.join(self.root, "scripts"))
        os.symlink(support.TOOLS, os.path.join(self.root, "tools"))
        write_executable(os.path.join(self.root, "scripts", "venv"), f"#!/bin/sh\necho {sys.executable}\n")
        self.built = os.path.join(self.root, "built")
        write_executable(os.path.join(self.root, "scripts", "build"), f"#!/bin/sh\ntouch {self.built}\nexit 1\n")

    def run_wrapper(self, *args):
        env = {k: v for k, v in os.environ.items() if k != "RSMREF_BINARY"}
        return subprocess.run([os.path.join(self.root, "scripts", "rsmref-dask")] + list(args), env=env,
                              stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=120)

    def test_rsmref_given_builds_nothing_and_none_given_builds(self):
        jobs = support.write_jobs(self.root, [{"output": "a.exr"}])
        for form in (["--rsmref", "/nonexistent/rsmref"], ["--rsmref=/nonexistent/rsmref"]):
            with self.subTest(form=form):
                done = self.run_wrapper(jobs, *form)
                self.assertFalse(os.path.exists(self.built), "scripts/build ran although --rsmref was given")
                self.assertEqual(done.returncode, 2, done.stderr)  # the documented status for a missing binary
                self.assertIn("/nonexistent/rsmref: no rsmref binary there", done.stderr)
        self.run_wrapper(jobs)
        self.assertTrue(os.path.exists(self.built), "without --rsmref and build/ the wrapper builds")


@unittest.skipUnless(support.have_rsmref(), f"no rsmref binary at {support.RSMREF} (build it first)")
class RefusedBeforeAnythingRuns(unittest.TestCase):
    """Issue 36's data loss: jobs whose output is their own scene or the job list, and two outputs that are one
    file through a symlink, are refused with exit status 2 and every file is as it was."""

    def test_outputs_onto_the_scene_the_job_list_or_each_other(self):
        d = support.temp_dir(self)
        shutil.copytree(support.CORNELL, os.path.join(d, "sc"))
        os.makedirs(os.path.join(d, "outreal"))
        os.symlink("outreal", os.path.join(d, "outlink"))
        small = ["--rsm-size", "16", "--resolution", "16x16"]
        cases = {"scene": [{"name": "a", "scene": "sc", "args": small, "output": "sc/cornell-box.gltf"}],
                 "job list": [{"name": "a", "scene": "sc", "args": small, "output": "jobs.json"}],
                 "symlink": [{"name": "a", "scene": "sc", "args": small, "output": "outreal/x.exr"},
                             {"name": "b", "scene": "sc", "args": small, "output": "outlink/x.exr"}]}
        for case, jobs in cases.items():
            with self.subTest(case=case):
                path = support.write_jobs(d, jobs)
                before = {p: support_bytes(p) for p in (path, os.path.join(d, "sc", "cornell-box.gltf"))}
                done = support.run_driver(path, "--local", "1")
                self.assertEqual(done.returncode, 2, done.stderr)
                self.assertEqual(len(done.stderr.strip().splitlines()), 1, done.stderr)
                self.assertIn(f"{path}: job ", done.stderr)
                self.assertEqual({p: support_bytes(p) for p in before}, before)
                self.assertFalse(os.path.exists(os.path.join(d, "jobs.work")))
                self.assertEqual(os.listdir(os.path.join(d, "outreal")), [])


def support_bytes(path):
    with open(path, "rb") as f:
        return f.read()


class MergeCommand(unittest.TestCase):
    def test_a_merge_of_100000_slices_is_a_short_command_line(self):
        d = support.temp_dir(self)
        fake = os.path.join(d, "rsmref")
        write_executable(fake, f"#!/bin/sh\nprintf '%s\\n' \"$@\" > {d}/argv\n: > \"$5\"\n")
        parts = [os.path.join(d, "work", "j", f"slice-{i:05d}-of-100000.exr") for i in range(100000)]
        parts_file = os.path.join(d, "parts.txt")
        driver.write_parts_file(parts_file, parts)
        driver.run_merge(fake, parts_file, os.path.join(d, "out", "j.exr"))
        with open(os.path.join(d, "argv"), encoding="utf-8") as f:
            argv = f.read().splitlines()
        self.assertEqual(argv, ["merge", "--parts-from", parts_file, "-o", os.path.join(d, "out", "j.exr")])
        with open(parts_file, encoding="utf-8") as f:
            self.assertEqual(f.read().splitlines(), parts)


class SummaryTable(unittest.TestCase):
    def test_one_row_per_job_and_the_failures_below(self):
        jobs = [{"name": "cornell", "status": "merged", "slices": [{"done": True}] * 4, "retries": 1,
                 "raysCast": 1234567, "cpuSeconds": 12.34, "wallSeconds": 5.0, "output": "/o/cornell.exr",
                 "preflight": {"pairs": 9876543}},
                {"name": "x", "status": "failed", "slices": [{"done": False}] * 2, "retries": 0, "raysCast": 0,
                 "cpuSeconds": 0, "wallSeconds": 0.1, "output": "/o/x.exr",
                 "error": {"message": "pre-flight: rsmref: x: no such file or folder"}}]
        lines = cli.summary_table(jobs).splitlines()
        self.assertEqual(lines[0].split(), ["job", "status", "slices", "retries", "pairs", "rays", "CPU", "s",
                                            "wall", "s", "output"])
        self.assertEqual(lines[1].split(), ["cornell", "merged", "4/4", "1", "9,876,543", "1,234,567", "12.3", "5.0",
                                            "/o/cornell.exr"])
        self.assertEqual(lines[2].split(), ["x", "failed", "0/2", "0", "-", "0", "0.0", "0.1", "/o/x.exr"])
        self.assertEqual(lines[3], "x: pre-flight: rsmref: x: no such file or folder")
        self.assertEqual(lines[0].index("status"), lines[1].index("merged"))  # columns line up


if __name__ == "__main__":
    unittest.main()
