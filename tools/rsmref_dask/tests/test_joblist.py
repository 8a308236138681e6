"""The job list: both job forms, the flags the driver owns, which flags take a value (rsmref's own table), errors
that name the file, outputs that would overwrite an input or another job's output, and job identity by content."""
import json
import os
import shutil
import unittest

from rsmref_dask import joblist
import support
from support import CORNELL, temp_dir

FLAGS = joblist.reference_flags(support.RSMREF) if support.have_rsmref() else None


@unittest.skipUnless(FLAGS, f"no rsmref binary at {support.RSMREF} (build it first): the job parser reads its flags")
class JobList(unittest.TestCase):
    def write(self, text, name="jobs.json"):
        path = os.path.join(self.dir, name)
        with open(path, "w", encoding="utf-8") as f:
            f.write(text)
        return path

    def setUp(self):
        self.dir = temp_dir(self)

    def test_mapping_and_command_forms_give_the_same_job(self):
        path = self.write(json.dumps({"jobs": [
            {"name": "a", "scene": "scenes/box", "setup": "s.json", "args": ["--rsm-size", 64, "--no-disc-term"],
             "output": "out/a.exr", "slices": 3},
            {"name": "b", "command": "rsmref reference scenes/box --setup=s.json --rsm-size 64 --no-disc-term "
                                     "-oout/b.exr", "slices": 3}]}))
        a, b = joblist.load_jobs(path, 8, FLAGS)
        self.assertEqual(a.scene, os.path.join(self.dir, "scenes", "box"))
        self.assertEqual(a.setup, os.path.join(self.dir, "s.json"))
        self.assertEqual(a.output, os.path.join(self.dir, "out", "a.exr"))
        self.assertEqual(b.output, os.path.join(self.dir, "out", "b.exr"))
        self.assertEqual(a.reference_argv(), b.reference_argv())
        self.assertEqual(a.reference_argv(), ["reference", a.scene, "--setup", a.setup, "--rsm-size", "64",
                                              "--no-disc-term"])

    def test_defaults_name_from_the_output_and_slices_from_the_driver(self):
        [job] = joblist.load_jobs(self.write('[{"output": "x/cornell-64.exr"}]'), 5, FLAGS)
        self.assertEqual((job.name, job.slices, job.scene), ("cornell-64", 5, None))
        self.assertEqual(job.reference_argv(), ["reference"])

    def test_yaml(self):
        try:
            import yaml  # noqa: F401
        except ImportError:
            self.skipTest("PyYAML is not installed")
        [job] = joblist.load_jobs(self.write("jobs:\n  - scene: s\n    args: --rsm-size 32\n    output: o.exr\n",
                                             "j.yaml"), 2, FLAGS)
        self.assertEqual(job.flags, ["--rsm-size", "32"])

    def assertRefused(self, text, *needles):
        path = self.write(text)
        with self.assertRaises(joblist.JobListError) as e:
            joblist.load_jobs(path, 2, FLAGS)
        message = str(e.exception)
        self.assertTrue(message.startswith(path + ":"), message)
        for n in needles:
            self.assertIn(n, message)

    def test_bad_job_lists_are_refused_naming_the_file_and_job(self):
        self.assertRefused("{not json", "not valid JSON")
        self.assertRefused("[]", "non-empty list")
        self.assertRefused('[{"scene": "s"}]', "job 1", "no output")
        self.assertRefused('[{"output": "a.exr"}, {"output": "b.exr", "args": ["--tile", "0/2"]}]',
                           "job 2", "--tile")
        self.assertRefused('[{"output": "a.exr", "args": "--checkpoint c"}]', "--checkpoint")
        self.assertRefused('[{"output": "a.exr", "args": "--points p.json"}]', "--points")
        self.assertRefused('[{"output": "a.exr", "args": "--threads 4"}]', "--slice-threads")
        self.assertRefused('[{"command": "rsmref estimate -o a.exr"}]', "rsmref reference")
        self.assertRefused('[{"command": "rsmref reference a b -o a.exr"}]', "two scenes")
        self.assertRefused('[{"command": "rsmref reference --rsm-size"}]', "--rsm-size needs a value")
        self.assertRefused('[{"output": "a.exr", "args": "-o b.exr"}]', "not inside 'args'")
        self.assertRefused('[{"output": "a.exr", "slices": 0}]', "slices")
        self.assertRefused('[{"output": "a.exr", "name": "../x"}]', "name")
        self.assertRefused('[{"output": "a.exr", "name": ".."}]', "name '..' must be a plain file name")
        self.assertRefused('[{"output": "a.exr", "name": "."}]', "name '.' must be a plain file name")
        self.assertRefused('[{"output": "a.exr", "args": "--rsm-sise 32"}]', "--rsm-sise is not an option")
        self.assertRefused('[{"output": "a.exr", "args": "--dry-run"}]', "--dry-run is not allowed")
        self.assertRefused('[{"output": "a.exr", "args": "--per-light-layers=1"}]', "--per-light-layers takes no value")
        self.assertRefused('[{"output": "a.exr", "speed": 1}]', "unknown key 'speed'")
        self.assertRefused('[{"output": "a.exr"}, {"output": "a.exr", "name": "b"}]', "same output")
        self.assertRefused('[{"output": "a.exr"}, {"output": "b.exr", "name": "a"}]', "same name")

    def test_valueless_flags_come_from_rsmrefs_own_table(self):
        self.assertEqual((FLAGS["--per-light-layers"], FLAGS["--quiet"], FLAGS["-q"], FLAGS["--no-disc-term"]),
                         (False, False, False, False))
        self.assertEqual((FLAGS["--rsm-size"], FLAGS["-o"], FLAGS["--setup"], FLAGS["--eye"]), (True,) * 4)
        path = self.write(json.dumps([
            {"name": "a", "command": "rsmref reference --per-light-layers scene -o a.exr"},
            {"name": "b", "args": ["--per-light-layers", "--eye", "-1,2,3", "-q"], "output": "b.exr"}]))
        a, b = joblist.load_jobs(path, 2, FLAGS)
        self.assertEqual((a.scene, a.flags), (os.path.join(self.dir, "scene"), ["--per-light-layers"]))
        self.assertEqual(b.flags, ["--per-light-layers", "--eye", "-1,2,3", "-q"])

    def test_identity_follows_content_not_path_spelling(self):
        copy = os.path.join(self.dir, "copy")
        shutil.copytree(CORNELL, copy)
        link = os.path.join(self.dir, "link")
        os.symlink(CORNELL, link)
        job = lambda scene, flags=(): joblist.Job("j", scene, None, list(flags), "/o.exr", 4)
        original = job(CORNELL).identity()
        self.assertEqual(job(link).identity(), original)
        self.assertEqual(job(copy).identity(), original)
        self.assertEqual(job(os.path.join(copy, "cornell-box.gltf")).identity(), original)
        self.assertNotEqual(job(copy, ["--rsm-size", "64"]).identity(), original)
        bins = [n for n in os.listdir(copy) if n.endswith(".bin")]
        self.assertTrue(bins, "the bundled Cornell box has a .bin buffer")
        with open(os.path.join(copy, bins[0]), "r+b") as f:  # one byte of the geometry changed
            first = f.read(1)
            f.seek(0)
            f.write(bytes([first[0] ^ 1]))
        self.assertNotEqual(job(copy).identity(), original)


@unittest.skipUnless(FLAGS, f"no rsmref binary at {support.RSMREF} (build it first)")
class OutputsThatWouldOverwrite(unittest.TestCase):
    """check_paths: an output that resolves (after symlinks) to an input, the job list, the work folder or another
    job's output is refused, as is a job folder that holds an input."""

    def setUp(self):
        self.dir = temp_dir(self)
        self.scene = os.path.join(self.dir, "sc")
        shutil.copytree(CORNELL, self.scene)
        os.makedirs(os.path.join(self.dir, "outreal"))
        os.symlink("outreal", os.path.join(self.dir, "outlink"))
        with open(os.path.join(self.dir, "setup.json"), "w", encoding="utf-8") as f:
            f.write("{}")
        self.work = os.path.join(self.dir, "jobs.work")

    def check(self, jobs, work=None):
        path = support.write_jobs(self.dir, jobs)
        joblist.check_paths(joblist.load_jobs(path, 2, FLAGS), path, work or self.work)
        return path

    def assertRefused(self, jobs, needle, work=None):
        with self.assertRaises(joblist.JobListError) as e:
            self.check(jobs, work)
        self.assertIn(needle, str(e.exception))
        self.assertTrue(str(e.exception).startswith(os.path.join(self.dir, "jobs.json") + ": job "), str(e.exception))

    def test_outputs_onto_inputs_the_job_list_or_each_other_are_refused(self):
        scene_job = {"name": "a", "scene": "sc"}
        gltf = [n for n in os.listdir(self.scene) if n.endswith(".gltf")][0]
        binary = [n for n in os.listdir(self.scene) if n.endswith(".bin")][0]
        self.assertRefused([dict(scene_job, output=f"sc/{gltf}")], "is an input of job 1 ('a')")
        self.assertRefused([dict(scene_job, output=f"sc/{binary}")], "refusing to overwrite it")
        self.assertRefused([{"name": "a", "output": "x.exr"}, dict(scene_job, name="b", output=f"sc/{gltf}")],
                           "job 2 ('b')")
        self.assertRefused([{"name": "a", "setup": "setup.json", "output": "setup.json"}], "is an input")
        self.assertRefused([{"name": "a", "output": "jobs.json"}], "is the job list")
        self.assertRefused([{"name": "a", "output": "jobs.work/a.exr"}], "in the work folder")
        self.assertRefused([{"name": "a", "output": "outreal/x.exr"}, {"name": "b", "output": "outlink/x.exr"}],
                           "the same file as job 1's output")
        self.assertRefused([{"name": "a", "output": "outreal"}], "is a folder")
        # A work folder whose job folder is the scene's folder (job 'sc' in the job list's folder).
        elsewhere = os.path.join(temp_dir(self), "x.exr")
        self.assertRefused([{"name": "sc", "scene": "sc", "output": elsewhere}], "holds an input of job 1",
                           work=self.dir)
        # An input through a symlink is the same file.
        os.symlink(os.path.join(self.scene, gltf), os.path.join(self.dir, "alias.gltf"))
        self.assertRefused([dict(scene_job, output="alias.gltf")], "is an input of job 1")

    def test_distinct_outputs_pass(self):
        self.check([{"name": "a", "scene": "sc", "output": "outreal/a.exr"},
                    {"name": "b", "scene": "sc", "setup": "setup.json", "output": "outlink/b.exr"}])


if __name__ == "__main__":
    unittest.main()
