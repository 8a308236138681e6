// readExr's own header check (docs/hardening.md): absurd, deep, truncated or malformed headers are refused with
// a message naming the file and the problem before OpenEXR sees the file. The inputs are the hand-made ones of
// tests/fuzz-regressions/exr (fuzz/make_exr_regressions.py), byte-patched copies of a valid 4x3 dump.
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
  EXPECT_EQ(problemOf(input("data-window-1x2e9.exr")), "the data window is 1x2000000001, over the limit of 268435456 pixels");
  EXPECT_EQ(problemOf(input("data-window-int-overflow.exr")),
            "the data window is 4294967295x3, over the limit of 268435456 pixels");
  EXPECT_EQ(problemOf(input("data-window-inverted.exr")), "the data window is empty or inverted");
  // The limit is the caller's: the valid 4x3 file is refused under 11 pixels.
  EXPECT_EQ(problemOf(input("ok-4x3-flux.exr"), 11), "the data window is 4x3, over the limit of 11 pixels");
  EXPECT_EQ(problemOf(input("ok-4x3-flux.exr"), 12), "");
}

TEST(ExrHeader, ChunkTableLargerThanTheFileIsRefused) {
  // A 1 x 2^27 window passes the pixel limit but needs 2^27 offset-table entries (1 GiB) in a 903-byte file.
  const std::string dir = test::makeTempDir("exrheader");
  std::ifstream in(input("data-window-1x2e9.exr"), std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t at = bytes.find(std::string("dataWindow\0box2i\0", 17)) + 17 + 4 + 12;
  const int32_t yMax = (1 << 27) - 1;
  bytes.replace(at, 4, reinterpret_cast<const char*>(&yMax), 4);
  std::ofstream(dir + "/tall.exr", std::ios::binary) << bytes;
  EXPECT_EQ(problemOf(dir + "/tall.exr"), "truncated: the header needs 134217728 chunks but the file has only 903 bytes");
}

TEST(ExrHeader, MalformedHeadersAreRefused) {
  EXPECT_EQ(problemOf(input("deep-flag.exr")), "deep OpenEXR files are not supported (a dump is a flat image)");
  EXPECT_EQ(problemOf(input("truncated-header.exr")), "truncated or malformed OpenEXR header");
  EXPECT_EQ(problemOf(input("attribute-size-negative.exr")), "attribute 'channels' has a negative size");
  EXPECT_EQ(problemOf(input("attribute-size-past-end.exr")), "truncated or malformed OpenEXR header");
  EXPECT_EQ(problemOf(input("empty.exr")), "not an OpenEXR file (no EXR magic number)");
  EXPECT_EQ(problemOf(input("not-exr.exr")), "not an OpenEXR file (no EXR magic number)");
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
            "channel list 's': channel 'E_ind.B' is subsampled, which is not supported");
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
    EXPECT_EQ(std::string(e.what()), wide + ": needs about 2.02 GiB (OpenImageIO's conversion buffer 2 GiB, "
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
