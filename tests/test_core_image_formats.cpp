// readAnyImage, compare's reader for images rsmref did not write (docs/compare.md, "Inputs"): the format by the
// first bytes, unassociated PNG alpha, exact 8- and 16-bit code values, grey images, multi-part and layered EXRs,
// and one-line refusals of everything else.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include <OpenImageIO/imageio.h>

#include "common/core/error.h"
#include "common/core/image.h"
#include "tests/support.h"

using namespace rsmref;
namespace fs = std::filesystem;

namespace {

std::string source(const std::string& rel) { return std::string(RSMREF_SOURCE_DIR) + "/" + rel; }

// Writes code values with OpenImageIO's PNG writer (uint8 or uint16), alpha unassociated.
template <typename T>
void writePng(const std::string& path, int w, int h, int nc, const std::vector<T>& codes) {
  const OIIO::TypeDesc type = sizeof(T) == 1 ? OIIO::TypeDesc::UINT8 : OIIO::TypeDesc::UINT16;
  OIIO::ImageSpec spec(w, h, nc, type);
  spec.attribute("oiio:UnassociatedAlpha", 1);
  auto out = OIIO::ImageOutput::create(path);
  ASSERT_TRUE(out && out->open(path, spec) && out->write_image(type, codes.data()) && out->close());
}

std::string problemOf(const std::string& path) {
  try {
    readAnyImage(path);
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), path);
    return e.what();
  }
  return "";
}

}  // namespace

TEST(ImageFormats, RgbaPngKeepsItsColourUnderLowAlpha) {
  const std::string dir = test::makeTempDir("image-formats");
  // Pixel 0: colour 200 under alpha 10; premultiplied it would come back as 200 · 10/255.
  writePng<uint8_t>(dir + "/a.png", 2, 1, 4, {200, 100, 50, 10, 0, 255, 128, 255});
  const Image img = readAnyImage(dir + "/a.png");
  ASSERT_EQ(img.channels, (std::vector<std::string>{"R", "G", "B", "A"}));
  EXPECT_FLOAT_EQ(img.at(0, 0, 0), 200 / 255.0f);
  EXPECT_FLOAT_EQ(img.at(0, 0, 3), 10 / 255.0f);
  EXPECT_FLOAT_EQ(img.at(1, 0, 2), 128 / 255.0f);
  EXPECT_EQ(img.encoding.format, "png");
  EXPECT_EQ(img.encoding.dataType, "uint8");
  EXPECT_TRUE(img.encoding.displayReferred);
  EXPECT_EQ(img.encoding.transfer, "linear");  // decoding is the comparison's (decodeInputTransfer)
}

TEST(ImageFormats, SixteenBitPngAndGreyPngGiveTheirCodeValues) {
  const std::string dir = test::makeTempDir("image-formats");
  writePng<uint16_t>(dir + "/g.png", 4, 1, 1, {0, 1, 30000, 65535});
  const Image g = readAnyImage(dir + "/g.png");
  ASSERT_EQ(g.channels, (std::vector<std::string>{"Y"}));
  EXPECT_EQ(g.encoding.dataType, "uint16");
  EXPECT_EQ(g.at(1, 0, 0), static_cast<float>(1 / 65535.0));
  EXPECT_EQ(g.at(2, 0, 0), static_cast<float>(30000 / 65535.0));
  EXPECT_EQ(g.at(3, 0, 0), 1.0f);
}

TEST(ImageFormats, JpegTiffAndRadianceHdrAreReadByContent) {
  const std::string dir = source("tests/fuzz-regressions/image/");
  // oiiotool --fill:color=0.8,0.4,0.2 (fuzz/make_image_regressions.py).
  const Image tif = readAnyImage(dir + "ok-rgb16-4x3.tif");
  EXPECT_EQ(tif.encoding.format, "tiff");
  EXPECT_TRUE(tif.encoding.displayReferred);
  EXPECT_EQ(tif.at(3, 2, tif.requireChannel("R")), static_cast<float>(52428 / 65535.0));  // round(0.8 · 65535)
  const Image jpg = readAnyImage(dir + "ok-rgb-4x3.jpg");
  EXPECT_EQ(jpg.encoding.format, "jpeg");
  EXPECT_NEAR(jpg.at(1, 1, jpg.requireChannel("G")), 0.4, 2.5 / 255);
  const Image hdr = readAnyImage(dir + "ok-rgb-4x3.hdr");
  EXPECT_EQ(hdr.encoding.format, "hdr");
  EXPECT_FALSE(hdr.encoding.displayReferred);
  EXPECT_NEAR(hdr.at(0, 0, hdr.requireChannel("B")), 0.2, 0.2 / 128);  // RGBE: 8-bit mantissa
  // A copy under another extension is read the same: the content decides.
  const std::string renamed = test::makeTempDir("image-formats") + "/x.png";
  fs::copy_file(dir + "ok-rgb16-4x3.tif", renamed);
  EXPECT_EQ(readAnyImage(renamed).encoding.format, "tiff");
}

TEST(ImageFormats, MultiPartExrPartsAreMergedAndLayersKept) {
  const Image mp = readAnyImage(source("tests/fuzz-regressions/image/ok-two-parts-4x3.exr"));
  EXPECT_EQ(mp.encoding.parts, 2);
  ASSERT_TRUE(mp.hasChannel("Z"));
  ASSERT_TRUE(mp.hasChannel("R"));
  EXPECT_EQ(mp.at(2, 1, mp.requireChannel("Z")), 2.0f);
  EXPECT_FLOAT_EQ(mp.at(2, 1, mp.requireChannel("G")), 0.4f);
  const Image layers = readAnyImage(source("tests/data/flip-nvidia/layers-ref.exr"));
  EXPECT_EQ(layers.encoding.dataType, "half");
  EXPECT_FALSE(layers.encoding.displayReferred);
  for (const char* n : {"diffuse.R", "diffuse.G", "diffuse.B", "specular.R", "Z"})
    EXPECT_TRUE(layers.hasChannel(n)) << n;
}

// Parts "beauty" and "other" both R,G,B (the second gets its part's name as prefix), and a 2x2 part that is
// left out (fuzz/make_image_regressions.py, oiiotool).
TEST(ImageFormats, MultiPartNamesThatCollideGetTheirPartsName) {
  const std::string path = source("tests/fuzz-regressions/image/ok-three-parts-colliding-names.exr");
  const Image img = readAnyImage(path);
  EXPECT_EQ(img.encoding.parts, 2);
  EXPECT_EQ(img.encoding.dataType, "float,half");
  ASSERT_EQ(img.channelCount(), 6);
  EXPECT_EQ(img.at(3, 2, img.requireChannel("G")), 0.25f);
  EXPECT_EQ(img.at(3, 2, img.requireChannel("other.G")), 0.5f);
  EXPECT_FALSE(img.hasChannel("Z"));
}

TEST(ImageFormats, OtherContentIsRefusedInOneLine) {
  const std::string dir = source("tests/fuzz-regressions/image/");
  for (const char* f : {"bmp-not-read.bmp", "ppm-not-read.ppm", "text.txt", "empty.png"}) {
    const std::string p = problemOf(dir + f);
    EXPECT_NE(p.find("not an image compare reads (OpenEXR, PNG, JPEG, TIFF or Radiance HDR"), std::string::npos)
        << f << ": " << p;
  }
  EXPECT_NE(problemOf(dir + "png-truncated-idat.png").find("a truncated or malformed PNG (its chunk 'IDAT'"),
            std::string::npos);
  EXPECT_NE(problemOf(dir + "png-no-iend.png").find("a truncated PNG (it ends before its IEND chunk)"),
            std::string::npos);
  // Pixels that the image data cannot hold (deflate expands at most 1032-fold) are refused before libpng reads
  // the header (issue 35); libpng would refuse sides over 10^6 itself ("Invalid IHDR data"), and the pixel limit
  // 10^5 squared, but only after the walk.
  EXPECT_NE(problemOf(dir + "png-ihdr-2e30-square.png").find("it declares 1073741824x1073741824 pixels"),
            std::string::npos)
      << problemOf(dir + "png-ihdr-2e30-square.png");
  EXPECT_NE(problemOf(dir + "png-ihdr-1e5-square.png").find("it declares 100000x100000 pixels"), std::string::npos)
      << problemOf(dir + "png-ihdr-1e5-square.png");
  EXPECT_NE(problemOf(dir + "jpeg-truncated.jpg").find("a truncated JPEG"), std::string::npos);
  EXPECT_NE(problemOf(dir + "missing.png").find("no such file"), std::string::npos);
  for (const char* f : {"png-ihdr-zero-width.png", "tiff-dims-2e31.tif", "tiff-truncated.tif", "jpeg-soi-only.jpg",
                        "hdr-resolution-1e9-square.hdr"}) {
    const std::string p = problemOf(dir + f);
    EXPECT_FALSE(p.empty()) << f;
    EXPECT_EQ(p.find('\n'), std::string::npos) << f << ": " << p;
  }
}

// Issue 17: an EXR whose data window is shifted inside its display window was read as if at (0, 0), so an image
// moved by (+10, +10) compared as identical. Refused, naming both windows; a matching pair still reads.
TEST(ImageFormats, DataWindowsOtherThanTheDisplayWindowAreRefused) {
  const std::string dir = test::makeTempDir("image-formats");
  auto writeExrWindow = [](const std::string& path, int x, int y, int w, int h, int fullW, int fullH) {
    OIIO::ImageSpec spec(w, h, 3, OIIO::TypeDesc::FLOAT);
    spec.x = x;
    spec.y = y;
    spec.full_x = spec.full_y = 0;
    spec.full_width = fullW;
    spec.full_height = fullH;
    const std::vector<float> pixels(size_t(w) * h * 3, 0.25f);
    auto out = OIIO::ImageOutput::create(path);
    ASSERT_TRUE(out && out->open(path, spec) && out->write_image(OIIO::TypeDesc::FLOAT, pixels.data()) && out->close());
  };
  writeExrWindow(dir + "/shifted.exr", 10, 10, 54, 54, 64, 64);
  EXPECT_NE(problemOf(dir + "/shifted.exr").find("data window (10,10)-(63,63) is not its display window (0,0)-(63,63)"),
            std::string::npos)
      << problemOf(dir + "/shifted.exr");
  writeExrWindow(dir + "/whole.exr", 0, 0, 64, 64, 64, 64);
  const Image whole = readAnyImage(dir + "/whole.exr");
  EXPECT_EQ(whole.width, 64);
  EXPECT_EQ(whole.at(63, 63, 0), 0.25f);
}

// Issue 17: estimates that produce non-finite pixels are errors, never outputs (rsmref estimate checks its image
// with nonFiniteProblem before writing; validate its port dumps).
TEST(ImageFormats, NonFiniteProblemNamesTheFirstBadValue) {
  Image img(4, 3, {"E_ind.R", "E_ind.G", "E_ind.B"});
  for (float& v : img.pixels) v = 0.5f;
  EXPECT_EQ(nonFiniteProblem(img), "");
  img.at(2, 1, 1) = std::numeric_limits<float>::infinity();
  img.at(3, 2, 0) = std::nanf("");
  EXPECT_EQ(nonFiniteProblem(img), "pixel (2, 1) channel 'E_ind.G' is +Inf (and 1 more non-finite values)");
}
