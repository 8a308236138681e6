"""The job list: both job forms, the flags the driver owns, errors that name the file, and job identity by content."""
import json
import os
import shutil
import unittest

from rsmref_dask import joblist
from support import CORNELL, temp_dir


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
        a, b = joblist.load_jobs(path, default_slices=8)
        self.assertEqual(a.scene, os.path.join(self.dir, "scenes", "box"))
        self.assertEqual(a.setup, os.path.join(self.dir, "s.json"))
        self.assertEqual(a.output, os.path.join(self.dir, "out", "a.exr"))
        self.assertEqual(b.output, os.path.join(self.dir, "out", "b.exr"))
        self.assertEqual(a.reference_argv(), b.reference_argv())
        self.assertEqual(a.reference_argv(), ["reference", a.scene, "--setup", a.setup, "--rsm-size", "64",
                                              "--no-disc-term"])

    def test_defaults_name_from_the_output_and_slices_from_the_driver(self):
        [job] = joblist.load_jobs(self.write('[{"output": "x/cornell-64.exr"}]'), default_slices=5)
        self.assertEqual((job.name, job.slices, job.scene), ("cornell-64", 5, None))
        self.assertEqual(job.reference_argv(), ["reference"])

    def test_yaml(self):
        try:
            import yaml  # noqa: F401
        except ImportError:
            self.skipTest("PyYAML is not installed")
        [job] = joblist.load_jobs(self.write("jobs:\n  - scene: s\n    args: --rsm-size 32\n    output: o.exr\n",
                                             "j.yaml"), default_slices=2)
        self.assertEqual(job.flags, ["--rsm-size", "32"])

    def assertRefused(self, text, *needles):
        path = self.write(text)
        with self.assertRaises(joblist.JobListError) as e:
            joblist.load_jobs(path, default_slices=2)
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
        self.assertRefused('[{"output": "a.exr", "speed": 1}]', "unknown key 'speed'")
        self.assertRefused('[{"output": "a.exr"}, {"output": "a.exr", "name": "b"}]', "same output")
        self.assertRefused('[{"output": "a.exr"}, {"output": "b.exr", "name": "a"}]', "same name")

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


if __name__ == "__main__":
    unittest.main()
