"""The EXR header and pixel-chunk reader that the driver and its tests use: it tells different pixels apart, reads
rsmref's headers, and names the file when the input is not a scanline EXR."""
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
        channels, window, chunks = exr.pixel_chunks(self.a)
        self.assertEqual(window, (0, 0, 31, 31))
        self.assertIn(b"E_ind.R\0", channels)
        self.assertEqual(sum(1 for _ in chunks), len({y for y, _ in chunks}))

    def test_not_an_exr_and_truncated_files_are_named(self):
        bad = os.path.join(self.tmp.name, "bad.exr")
        with open(bad, "wb") as f:
            f.write(b"P6\n1 1\n255\n\0\0\0")
        with self.assertRaisesRegex(exr.ExrError, "bad.exr: not an OpenEXR file"):
            exr.pixel_chunks(bad)
        with open(self.a, "rb") as f:
            data = f.read()
        for cut in (12, len(data) // 3, len(data) - 5):
            with open(bad, "wb") as f:
                f.write(data[:cut])
            with self.assertRaisesRegex(exr.ExrError, "bad.exr: "):
                exr.pixel_chunks(bad)


if __name__ == "__main__":
    unittest.main()
