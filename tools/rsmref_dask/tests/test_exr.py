"""The EXR reader that the driver and its tests use (the OpenEXR module): it tells different pixels apart, reads
rsmref's headers, and names the file when the input is not an EXR or is cut short."""
import os
import unittest

from rsmref_dask import exr
import support
from support import CORNELL


@unittest.skipUnless(support.have_rsmref(), f"no rsmref binary at {support.RSMREF} (build it first)")
class ExrChunks(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        import tempfile
        cls.tmp = tempfile.TemporaryDirectory(prefix="rsmref-exr-")
        render = lambda name, flags: support.render_unsliced([CORNELL, "--resolution", "32x32"] + flags,
                                                            os.path.join(cls.tmp.name, name))
        cls.a = render("a.exr", ["--rsm-size", "16"])
        cls.a_again = render("a2.exr", ["--rsm-size", "16", "--threads", "1"])
        cls.b = render("b.exr", ["--rsm-size", "16", "--light-intensity", "10.5"])

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_same_render_same_pixels_other_render_other_pixels(self):
        self.assertTrue(exr.same_pixels(self.a, self.a_again))
        self.assertFalse(exr.same_pixels(self.a, self.b))

    def test_reads_rsmrefs_header(self):
        stats = exr.read_stats(self.a)
        self.assertGreater(stats["raysCast"], 0)
        self.assertIn("rsmref:params", exr.read_string_attributes(self.a))
        window, channels = exr.pixels(self.a)
        self.assertEqual(window, (0, 0, 31, 31))
        self.assertIn("E_ind.R", channels)
        self.assertEqual(len(channels["E_ind.R"]), 32 * 32 * 4)

    def test_one_flipped_bit_is_other_pixels(self):
        import shutil
        import OpenEXR
        import numpy as np
        flipped = os.path.join(self.tmp.name, "flipped.exr")
        f = OpenEXR.File(self.a, separate_channels=True)
        e = f.channels()["E_ind.R"].pixels
        e.view(np.uint32)[7, 5] ^= 1
        f.write(flipped)
        self.assertFalse(exr.same_pixels(self.a, flipped))
        shutil.copyfile(self.a, flipped)
        self.assertTrue(exr.same_pixels(self.a, flipped))

    def test_not_an_exr_and_truncated_files_are_named(self):
        bad = os.path.join(self.tmp.name, "bad.exr")
        with open(bad, "wb") as f:
            f.write(b"P6\n1 1\n255\n\0\0\0")
        with self.assertRaisesRegex(exr.ExrError, "bad.exr: not an OpenEXR file"):
            exr.pixels(bad)
        with open(self.a, "rb") as f:
            data = f.read()
        for cut in (12, len(data) // 3, len(data) - 5):
            with open(bad, "wb") as f:
                f.write(data[:cut])
            with self.assertRaisesRegex(exr.ExrError, "bad.exr: "):
                exr.pixels(bad)


if __name__ == "__main__":
    unittest.main()
