"""The Slurm recipes without Slurm: the plain `sbatch --array` scripts, run here task by task as Slurm would run
them, merge to the unsliced bits (and a rerun of a finished task renders nothing); the SLURMCluster job script
carries the options given."""
import os
import subprocess
import sys
import unittest

from rsmref_dask import exr
import support
from support import CORNELL


@unittest.skipUnless(support.have_rsmref(), f"no rsmref binary at {support.RSMREF} (build it first)")
class SbatchArray(unittest.TestCase):
    def test_array_tasks_then_the_merge_job_give_the_unsliced_bits(self):
        d = support.temp_dir(self)
        flags = ["--rsm-size", "32", "--resolution", "64x64", "--tile-size", "8"]
        unsliced = support.render_unsliced([CORNELL] + flags, os.path.join(d, "unsliced.exr"))
        jobs = support.write_jobs(d, [{"name": "cb", "scene": CORNELL, "args": flags, "output": "out/cb.exr",
                                       "slices": 3}])
        scripts = os.path.join(d, "sbatch")
        made = support.run_driver(jobs, "--sbatch-array", scripts, "--work-dir", os.path.join(d, "work"),
                                  "--slurm-cores", "2", "--slurm-queue", "render", "--slurm-account", "lab",
                                  "--slurm-directive=--constraint=avx2")
        self.assertEqual(made.returncode, 0, made.stderr)
        with open(os.path.join(scripts, "cb.slices.sbatch"), encoding="utf-8") as f:
            array = f.read()
        for line in ('#SBATCH --array="0-2"', '#SBATCH --cpus-per-task="2"', '#SBATCH --partition="render"',
                     '#SBATCH --account="lab"', "#SBATCH --constraint=avx2", "#SBATCH --requeue"):
            self.assertIn(line + "\n", array)
        with open(os.path.join(scripts, "submit.sh"), encoding="utf-8") as f:
            self.assertIn("--dependency=afterok:", f.read())
        env = dict(os.environ, SLURM_CPUS_PER_TASK="1")
        for task in (2, 0, 1, 1):  # the last one: a requeued task whose slice is done exits at once
            done = subprocess.run(["bash", os.path.join(scripts, "cb.slices.sbatch")], capture_output=True,
                                  text=True, env=dict(env, SLURM_ARRAY_TASK_ID=str(task)))
            self.assertEqual(done.returncode, 0, done.stderr)
        merge = subprocess.run(["bash", os.path.join(scripts, "cb.merge.sbatch")], capture_output=True, text=True)
        self.assertEqual(merge.returncode, 0, merge.stderr)
        self.assertTrue(exr.same_pixels(os.path.join(d, "out", "cb.exr"), unsliced))
        without_task = subprocess.run(["bash", os.path.join(scripts, "cb.slices.sbatch")], capture_output=True,
                                      text=True)
        self.assertNotEqual(without_task.returncode, 0)
        self.assertIn("SLURM_ARRAY_TASK_ID", without_task.stderr)

    def test_a_merge_with_a_slice_missing_names_it_in_one_line_and_writes_nothing(self):
        d = support.temp_dir(self)
        flags = ["--rsm-size", "16", "--resolution", "32x32", "--tile-size", "8"]
        jobs = support.write_jobs(d, [{"name": "cb", "scene": CORNELL, "args": flags, "output": "out/cb.exr",
                                       "slices": 3}])
        scripts, work = os.path.join(d, "sbatch"), os.path.join(d, "work")
        made = support.run_driver(jobs, "--sbatch-array", scripts, "--work-dir", work)
        self.assertEqual(made.returncode, 0, made.stderr)
        for task in (0, 2):  # task 1 failed (or never ran)
            done = subprocess.run(["bash", os.path.join(scripts, "cb.slices.sbatch")], capture_output=True, text=True,
                                  env=dict(os.environ, SLURM_ARRAY_TASK_ID=str(task), SLURM_CPUS_PER_TASK="1"))
            self.assertEqual(done.returncode, 0, done.stderr)
        merge = subprocess.run(["bash", os.path.join(scripts, "cb.merge.sbatch")], capture_output=True, text=True)
        self.assertEqual(merge.returncode, 1, merge.stderr)
        self.assertEqual(len(merge.stderr.splitlines()), 1, merge.stderr)
        missing = os.path.join(work, "cb", "slice-00001-of-00003.exr")
        self.assertIn(f"rsmref-merge cb: slices missing of 3: 1 ({missing}); their array tasks did not finish",
                      merge.stderr)
        self.assertIn("run submit.sh again", merge.stderr)
        self.assertFalse(os.path.exists(os.path.join(d, "out")))

    def test_every_value_is_quoted_and_values_sbatch_cannot_hold_are_refused(self):
        d = support.temp_dir(self)
        flags = ["--rsm-size", "16", "--resolution", "32x32", "--tile-size", "8"]
        unsliced = support.render_unsliced([CORNELL] + flags, os.path.join(d, "unsliced.exr"))
        jobs = support.write_jobs(d, [{"name": "cb", "scene": CORNELL, "args": flags, "output": "o u t/cb.exr",
                                       "slices": 2}])
        work = os.path.join(d, "w o%rk $(touch PWNED) ;x")  # a space, a Slurm pattern, shell syntax
        scripts = os.path.join(d, "s c")
        made = support.run_driver(jobs, "--sbatch-array", scripts, "--work-dir", work, "--slurm-memory", "1 GB")
        self.assertEqual(made.returncode, 0, made.stderr)
        with open(os.path.join(scripts, "cb.slices.sbatch"), encoding="utf-8") as f:
            text = f.read()
        self.assertIn('#SBATCH --mem="1 GB"\n', text)
        self.assertIn(f'#SBATCH --output="{os.path.join(d, "w o%%rk $(touch PWNED) ;x", "cb", "slurm-slice-%a.out")}"',
                      text)
        for task in (0, 1):
            done = subprocess.run(["bash", os.path.join(scripts, "cb.slices.sbatch")], capture_output=True,
                                  text=True, env=dict(os.environ, SLURM_ARRAY_TASK_ID=str(task), SLURM_CPUS_PER_TASK="1"),
                                  cwd=d)
            self.assertEqual(done.returncode, 0, done.stderr)
        merge = subprocess.run(["bash", os.path.join(scripts, "cb.merge.sbatch")], capture_output=True, text=True,
                               cwd=d)
        self.assertEqual(merge.returncode, 0, merge.stderr)
        self.assertTrue(exr.same_pixels(os.path.join(d, "o u t", "cb.exr"), unsliced))
        self.assertFalse(os.path.exists(os.path.join(d, "PWNED")))
        for option, value in (("--work-dir", os.path.join(d, "a\n#SBATCH --x")), ("--slurm-memory", "1G\nrm -rf ~"),
                              ("--slurm-queue", 'a"b'), ("--slurm-directive", "--x\nid")):
            with self.subTest(option=option):
                bad = support.run_driver(jobs, "--sbatch-array", scripts, "--work-dir", work, f"{option}={value}")
                self.assertEqual(bad.returncode, 2, bad.stderr)
                self.assertIn(f"rsmref-dask: {option} ", bad.stderr)
                self.assertIn("cannot hold a newline or a double quote", bad.stderr)


class SlurmCluster(unittest.TestCase):
    def test_the_job_script_carries_the_slurm_options(self):
        d = support.temp_dir(self)
        jobs = support.write_jobs(d, [{"output": "a.exr"}])
        shown = support.run_driver(jobs, "--slurm", "--print-job-script", "--slurm-cores", "16",
                                   "--slurm-memory", "32GB", "--slurm-walltime", "04:00:00", "--slurm-queue", "cpu",
                                   "--slurm-account", "lab", "--slurm-directive=--exclusive",
                                   "--slurm-prologue", "module load embree", timeout=120)
        self.assertEqual(shown.returncode, 0, shown.stderr)
        script = shown.stdout
        for line in ("#SBATCH -p cpu", "#SBATCH -A lab", "#SBATCH -n 1", "#SBATCH --cpus-per-task=16",
                     "#SBATCH -t 04:00:00", "#SBATCH --exclusive", "module load embree"):
            self.assertIn(line, script)
        self.assertIn(sys.executable, script)
        self.assertIn("--resources rsmref_slice=1", script)
        # The worker imports rsmref_dask from this checkout's tools/, set after the site's prologue lines.
        export = f"export PYTHONPATH={support.TOOLS}${{PYTHONPATH:+:$PYTHONPATH}}"
        self.assertIn(export, script)
        self.assertGreater(script.index(export), script.index("module load embree"))  # one slice at a time per job, on all its cores


if __name__ == "__main__":
    unittest.main()
