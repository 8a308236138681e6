"""Slices of one scene rendered under different path spellings (another mount point, a copy of the scene folder)
merge and resume: the driver identifies the scene by content, and so must rsmref's checkpoints and merge."""
import os
import shutil
import unittest

from rsmref_dask import exr
from rsmref_dask.slice_task import checkpoint_tiles, read_log, slice_paths
import support
from support import CORNELL

CHECKPOINT_HEADER = 48


def truncate_checkpoint(path, keep_tiles):
    """Cuts a checkpoint back to its first keep_tiles records, as a kill mid-slice leaves it."""
    with open(path, "rb") as f:
        data = f.read()
    pos = CHECKPOINT_HEADER
    for _ in range(keep_tiles):
        pixels = int.from_bytes(data[pos + 8:pos + 12], "little")
        pos += 56 + 24 * pixels
    with open(path, "r+b") as f:
        f.truncate(pos)


@unittest.skipUnless(support.have_rsmref(), f"no rsmref binary at {support.RSMREF} (build it first)")
class PathSpellings(unittest.TestCase):
    def test_slices_from_a_copied_scene_folder_resume_and_merge_with_the_originals(self):
        d = support.temp_dir(self)
        flags = ["--rsm-size", "32", "--resolution", "64x64", "--tile-size", "8"]
        unsliced = support.render_unsliced([CORNELL] + flags, os.path.join(d, "unsliced.exr"))
        copy = os.path.join(d, "mnt", "scenes", "cornell-box")
        shutil.copytree(CORNELL, copy)
        job = lambda scene: support.write_jobs(d, [{"name": "c", "scene": scene, "args": flags,
                                                    "output": "c.exr", "slices": 3}], f"jobs-{len(scene)}.json")
        work = os.path.join(d, "work")
        first = support.run_driver(job(CORNELL), "--local", "2", "--work-dir", work, "--keep-slices")
        self.assertEqual(first.returncode, 0, first.stderr)
        # As if the first run had died: slice 1 finished only in its checkpoint, slice 2 half done.
        paths = [slice_paths(os.path.join(work, "c"), i, 3) for i in range(3)]
        os.remove(os.path.join(d, "c.exr"))
        os.remove(os.path.join(work, "c", "merged.json"))
        os.remove(paths[1]["exr"])
        os.remove(paths[2]["exr"])
        tiles = checkpoint_tiles(paths[2]["ck"])
        truncate_checkpoint(paths[2]["ck"], tiles // 2)

        second = support.run_driver(job(copy), "--local", "2", "--work-dir", work, "--keep-slices")
        self.assertEqual(second.returncode, 0, second.stderr)
        self.assertNotIn("job changed", second.stderr)
        starts = [[e for e in read_log(p["log"]) if e["event"] == "start"] for p in paths]
        self.assertEqual([len(s) for s in starts], [1, 2, 2])
        self.assertEqual([s[-1]["checkpointTiles"] for s in starts[1:]], [checkpoint_tiles(paths[1]["ck"]), tiles // 2])
        self.assertTrue(exr.same_pixels(os.path.join(d, "c.exr"), unsliced))


if __name__ == "__main__":
    unittest.main()
