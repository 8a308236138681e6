// readExr's own header check (docs/hardening.md, "The EXR header check"): what OpenEXR 3.1 misses itself (huge
// allocations, headers it reads out of step, misleading messages) is refused with a message naming the file and
// the problem before OpenEXR sees the file; the rest is left to OpenEXR, whose refusals are one line naming the
// file too. The inputs are the hand-made ones of tests/fuzz-regressions/exr (fuzz/make_exr_regressions.py).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "common/core/error.h"
#include "common/core/image.h"
#include "common/core/resources.h"
#include "tests/support.h"

using namespace rsmref;

namespace {

std::string input(const std::string& name) {
  return std::string(RSMREF_SOURCE_DIR) + "/tests/fuzz-regressions/exr/" + name;
}

// The problem readExr reports for a file ("" when it reads).
std::string problemOf(const std::string& path, int64_t maxPixels = int64_t(1) << 28) {
  try {
    readExr(path, maxPixels);
    return "";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << "one line: " << e.what();
    return e.problem();
  }
}

}  // namespace

TEST(ExrHeader, ValidDumpReads) {
  const Image img = readExr(input("ok-4x3-flux.exr"));
  EXPECT_EQ(img.width, 4);
  EXPECT_EQ(img.height, 3);
  EXPECT_EQ(img.at(3, 2, img.requireChannel("flux.R")), 1.0f);
  EXPECT_EQ(img.at(0, 0, img.requireChannel("flux.B")), 0.25f);
}

TEST(ExrHeader, AbsurdDataWindowsAreRefusedBeforeOpening) {
  EXPECT_EQ(problemOf(input("data-window-2e9-square.exr")),
            "the data window is 2000000001x2000000001, over the limit of 268435456 pixels");
  EXPECT_EQ(problemOf(input("data-window-1x2e9.exr")),
            "the data window is 1x2000000001, over the limit of 268435456 pixels");
  EXPECT_EQ(problemOf(input("data-window-int-overflow.exr")),
            "the data window is 4294967295x3, over the limit of 268435456 pixels");
  // OpenEXR allocates its scan line buffers from the window when it opens the file: over 1 GiB for this 1-line file.
  EXPECT_EQ(problemOf(input("oom-window-268435457x1-scanline-buffer.exr")),
            "the data window is 268435457x1, over the limit of 268435456 pixels");
  // An inverted window is OpenEXR's to refuse.
  EXPECT_NE(problemOf(input("data-window-inverted.exr")).find("Invalid data window in image header"),
            std::string::npos);
  // The limit is the caller's: the valid 4x3 file is refused under 11 pixels.
  EXPECT_EQ(problemOf(input("ok-4x3-flux.exr"), 11), "the data window is 4x3, over the limit of 11 pixels");
  EXPECT_EQ(problemOf(input("ok-4x3-flux.exr"), 12), "");
}

TEST(ExrHeader, ChunkTablesLargerThanTheFileAreOpenEXRsToRefuse) {
  // A 1 x 2^27 window passes the pixel limit but needs 2^27 offset-table entries (1 GiB) in a 1-line file: OpenEXR
  // 3.1.5 checks the table against the file before it allocates (measured under ASan, issue 19).
  EXPECT_NE(problemOf(input("window-1x134217728-chunk-table-past-end.exr")).find("Unexpected end of file"),
            std::string::npos);
}

TEST(ExrHeader, MalformedHeadersAreRefused) {
  EXPECT_EQ(problemOf(input("deep-flag.exr")), "deep OpenEXR files are not supported (a dump is a flat image)");
  EXPECT_EQ(problemOf(input("truncated-header.exr")), "truncated or malformed OpenEXR header");
  EXPECT_EQ(problemOf(input("attribute-size-negative.exr")), "attribute 'channels' has a negative size");
  EXPECT_EQ(problemOf(input("attribute-size-past-end.exr")), "truncated or malformed OpenEXR header");
  EXPECT_EQ(problemOf(input("empty.exr")), "not an OpenEXR file (no EXR magic number)");
  EXPECT_EQ(problemOf(input("not-exr.exr")), "not an OpenEXR file (no EXR magic number)");
  // A real deep file (OpenImageIO's write_deep_image): OpenImageIO would say "called OpenEXRInput::
  // read_native_scanlines without an open file".
  EXPECT_EQ(problemOf(input("deep-scanline-4x3.exr")), "deep OpenEXR files are not supported (a dump is a flat image)");
  // OpenEXR reads them, but compare then took over 30 s on 20,000 channels of 4x3 pixels.
  EXPECT_EQ(problemOf(input("chlist-1025-channels.exr")), "the channel list has more than 1024 channels");
  // OpenEXR's "Unexpected end of file" would be about a whole file.
  EXPECT_EQ(problemOf(input("no-data-window.exr")), "the header has no dataWindow");
  // A string value that runs past the end: OpenEXR allocates the declared 1 GiB before it finds the end.
  EXPECT_EQ(problemOf(input("oom-string-size-1GiB-past-end.exr")), "truncated or malformed OpenEXR header");
  // The header is fine, the pixels are cut off: OpenEXR's own error, still one line naming the file.
  EXPECT_NE(problemOf(input("truncated-pixels.exr")).find("cannot read pixels"), std::string::npos);
}

TEST(ExrHeader, FixedSizeAttributesMustDeclareTheirSize) {
  // fuzz_exr: OpenEXR reads an m44f's 64 bytes whatever size is declared, then parses the rest of the header
  // out of step and allocated a 1.9 GB "attribute" from the bytes it landed on.
  EXPECT_EQ(problemOf(input("oom-m44f-declared-0-bytes.exr")),
            "attribute 'rsmref:cameraFromWorld' of type m44f declares 0 bytes, not 64");
  // fuzz_exr: the same with a channel list under another name, which OpenEXR reads up to its terminator.
  EXPECT_EQ(problemOf(input("oom-chlist-attribute-shorter-than-declared.exr")),
            "truncated or malformed OpenEXR header");
  // A float vector of 6 bytes: OpenEXR reads one float, takes the 2 bytes left and the next attribute's name and
  // type as an attribute of 1.3 GB, and allocated it.
  EXPECT_EQ(problemOf(input("oom-floatvector-6-bytes.exr")),
            "attribute 'fv' is a floatvector of 6 bytes, not a multiple of 4");
  // An ID manifest: OpenEXR misreads the header after it and reports "Unexpected end of file" for whole pixels.
  EXPECT_EQ(problemOf(input("idmanifest-pixels-whole.exr")),
            "attribute 'idm' is an ID manifest, which is not supported in a dump");
}

TEST(ExrHeader, TilesOverThePixelLimitAreRefusedBeforeOpenEXRAllocatesATileBuffer) {
  // 4000 x 4000 tiles of 8 float channels for a 4x3 image: OpenEXR reserved 512 MB a tile buffer when it opened it
  // (peak RSS 627 MB). Under the fuzz targets' limit of 2^20 pixels it is refused first.
  EXPECT_EQ(problemOf(input("tile-4000-square-8-channels.exr"), int64_t(1) << 20),
            "tile size 4000x4000 is over the limit of 1048576 pixels");
  EXPECT_EQ(problemOf(input("tile-2e30-square.exr")),
            "tile size 1073741824x1073741824 is over the limit of 268435456 pixels");
}

// Malformations OpenEXR (or OpenImageIO) refuses itself: the header check leaves them alone, and the refusal is
// still one line naming the file (problemOf checks both), with OpenEXR's reason.
TEST(ExrHeader, WhatOpenEXRRefusesItselfIsLeftToIt) {
  const std::pair<const char*, const char*> cases[] = {
      {"version-3.exr", "Cannot read version 3 image files"},
      {"version-flag-unknown.exr", "unrecognized flags"},
      {"preview-1e5-square-in-8-bytes.exr", "Mismatch between Preview Image Attribute size and dimensions"},
      {"stringvector-negative-length.exr", "Invalid size field reading stringvector attribute"},
      {"chlist-pixel-type-7.exr", "Pixel type of \"B\" image channel is invalid"},
      {"chlist-subsampled.exr", "subsampling factor"},
      {"chlist-empty.exr", "Missing or empty channel list in header"},
      {"compression-42.exr", "Unknown compression type in image header"},
      {"tiled-without-tiles.exr", "Tiled image has no tile description attribute"},
  };
  for (const auto& [file, reason] : cases)
    EXPECT_NE(problemOf(input(file)).find(reason), std::string::npos) << file << ": " << problemOf(input(file));
}

TEST(ExrHeader, OpenImageIOsConversionBufferCountsAgainstTheMemoryLimit) {
  // fuzz_exr: OpenImageIO 2.4 converts in chunks of at least 256 scan lines whatever the height, so this
  // 262150 x 1 file of 8 float channels made it allocate 2 GiB.
  const std::string wide = input("oom-262150x1-oiio-conversion-buffer.exr");
  setMemoryLimit("768M");
  try {
    readExr(wide);
    ADD_FAILURE() << "expected the memory limit to refuse " << wide;
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), wide +
                                         ": needs about 2.02 GiB (OpenImageIO's conversion buffer 2 GiB, "
                                         "262150x1x8 pixels 16 MiB), over the memory limit of 768 MiB (--max-memory "
                                         "768M); use smaller sizes, or raise the limit with --max-memory SIZE or "
                                         "RSMREF_MAX_MEMORY");
  }
  setMemoryLimit("4G");
  // Under 4 GiB the memory is granted (the 2 GiB are reserved, scarcely touched); what stops the file then is
  // its data window, which is not its 64x64 display window (issue 17: such a window once read as if at (0, 0)).
  EXPECT_EQ(problemOf(wide).rfind("its data window (0,0)-(262149,0) is not its display window (0,0)-(63,63)", 0), 0u)
      << problemOf(wide);
  setMemoryLimit("");
}
