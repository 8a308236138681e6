// `rsmref compare` on images rsmref did not write (docs/compare.md): NVIDIA's own FLIP means on PNG and EXR pairs
// (tests/data/flip-nvidia.json, precomputed by scripts/crosscheck-flip with PyPI flip-evaluator 1.7), a plain
// half-float RGBA capture against an rsmref reference with no channel flags, the input transfer function, the
// fitted scale, and the refusals.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <OpenImageIO/imageio.h>
#include <nlohmann/json.hpp>

#include "common/core/color.h"
#include "common/core/image.h"
#include "tests/support.h"

using namespace rsmref;
namespace fs = std::filesystem;

namespace {

std::string q(const std::string& s) { return test::shellQuote(s); }
std::string source(const std::string& rel) { return std::string(RSMREF_SOURCE_DIR) + "/" + rel; }

test::CommandResult compare(const std::string& test, const std::string& ref, const std::string& out,
                            const std::string& extra = "") {
  return test::runCommand(test::rsmrefBinary() + " compare " + q(test) + " " + q(ref) + " -o " + q(out) + " " + extra);
}

nlohmann::json report(const std::string& dir) {
  return nlohmann::json::parse(test::readFileBytes(dir + "/report.json"));
}

// A half-float RGBA EXR written by OpenImageIO directly: channels R, G, B, A as an engine's capture has them.
void writeCapture(const std::string& path, int w, int h, const std::vector<float>& rgba) {
  OIIO::ImageSpec spec(w, h, 4, OIIO::TypeDesc::HALF);
  spec.channelnames = {"R", "G", "B", "A"};
  auto out = OIIO::ImageOutput::create(path);
  ASSERT_TRUE(out && out->open(path, spec) && out->write_image(OIIO::TypeDesc::FLOAT, rgba.data()) && out->close());
}

}  // namespace

// Every pair of tests/data/flip-nvidia.json through the CLI with its arguments (plain R,G,B names or none, PNG,
// JPEG, TIFF and EXR inputs): the FLIP mean within 1e-3 of NVIDIA's, the variant auto picks, and for HDR-FLIP the
// exposure range NVIDIA used.
TEST(CliCompareFormats, FlipMeansMatchNvidiasFlipEvaluator) {
  const auto table = nlohmann::json::parse(test::readFileBytes(source("tests/data/flip-nvidia.json")));
  const double tolerance = table["tolerance"].get<double>();
  ASSERT_EQ(tolerance, 1e-3);
  ASSERT_GE(table["pairs"].size(), 6u);
  const std::string dir = test::makeTempDir("cli-compare-nvidia");
  int ldr = 0, hdr = 0;
  for (const auto& pair : table["pairs"]) {
    const std::string name = pair["name"].get<std::string>();
    std::string args = "--json-only";
    for (const auto& a : pair["args"]) {
      args += ' ';  // appended, not " " + …: GCC 12 gives a false -Wrestrict for that chain
      args += q(a.get<std::string>());
    }
    const auto r = compare(source(pair["test"].get<std::string>()), source(pair["reference"].get<std::string>()),
                           dir + "/" + name, args);
    ASSERT_EQ(r.exitCode, 0) << name << ": " << r.err;
    const auto j = report(dir + "/" + name);
    const std::string mode = pair["mode"].get<std::string>();
    EXPECT_EQ(j["flip"]["mode"].get<std::string>(), mode == "LDR" ? "ldr" : "hdr") << name;
    const double nvidia = pair["mean"].get<double>(), mine = j["flip"]["mean"].get<double>();
    EXPECT_NEAR(mine, nvidia, tolerance) << name << " (" << pair["note"].get<std::string>() << ")";
    if (mode == "HDR") {
      ++hdr;
      EXPECT_NEAR(j["flip"]["exposures"]["start"].get<double>(), pair["exposures"]["start"].get<double>(), 1e-4)
          << name;
      // NVIDIA's C++ evaluator takes the luminance at index n/2 as the median, its flip_api.py (and rsmref) NumPy's
      // median; the script stores the stop of both (docs/results.md).
      EXPECT_NEAR(j["flip"]["exposures"]["stop"].get<double>(), pair["exposures"]["stopNumpyMedian"].get<double>(),
                  1e-4)
          << name;
    } else {
      ++ldr;
    }
  }
  EXPECT_GE(ldr, 3);
  EXPECT_GE(hdr, 3);
}

// The issue's uniform pair with plain R,G,B names is a colour triplet, not grey: LDR-FLIP of the linear values
// 0.2823 (NVIDIA, inputsRGB=False; rsmref gave 0.0715 when it took the names as grey).
TEST(CliCompareFormats, PlainRgbNamesAreComparedAsColour) {
  const auto table = nlohmann::json::parse(test::readFileBytes(source("tests/data/flip-nvidia.json")));
  const std::string dir = test::makeTempDir("cli-compare-nvidia");
  for (const auto& pair : table["pairs"]) {
    if (pair["name"] != "uniform-rgb-exr-ldr") continue;
    EXPECT_NEAR(pair["mean"].get<double>(), 0.2823, 1e-4);
    const auto r = compare(source(pair["test"].get<std::string>()), source(pair["reference"].get<std::string>()),
                           dir + "/u", "--json-only --channels R,G,B --flip ldr");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const auto j = report(dir + "/u");
    EXPECT_NEAR(j["flip"]["mean"].get<double>(), 0.2823, 1e-3);
    EXPECT_EQ(j["parameters"]["pixelScalar"].get<std::string>().rfind("luminance", 0), 0u);
    return;
  }
  FAIL() << "tests/data/flip-nvidia.json has no pair uniform-rgb-exr-ldr";
}

// The issue's "done when": an engine capture (half RGBA EXR, R,G,B,A) against an rsmref reference (E_ind and a
// mask) with no channel flags, in other units (2x); --scale auto finds K = 1/2 and the report shows it.
TEST(CliCompareFormats, HalfRgbaCaptureAgainstAnRsmrefReferenceWithNoFlags) {
  const std::string dir = test::makeTempDir("cli-compare-capture");
  const int W = 24, H = 16;
  Image ref(W, H, {"E_ind.R", "E_ind.G", "E_ind.B", "mask"});
  std::vector<float> capture(static_cast<size_t>(W) * H * 4);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const float e[3] = {(1 + x) / 16.0f, (1 + y) / 32.0f, x < W / 2 ? 0.25f : 1.5f};  // exact in half
      for (int c = 0; c < 3; ++c) {
        ref.at(x, y, c) = e[c];
        capture[(static_cast<size_t>(y) * W + x) * 4 + c] = 2.0f * e[c];
      }
      ref.at(x, y, 3) = y < H - 2 ? 1.0f : 0.0f;  // the last two rows are not valid
      capture[(static_cast<size_t>(y) * W + x) * 4 + 3] = 0.5f;
    }
  writeExr(dir + "/reference.exr", ref);
  writeCapture(dir + "/capture.exr", W, H, capture);

  auto r = compare(dir + "/capture.exr", dir + "/reference.exr", dir + "/plain");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  auto j = report(dir + "/plain");
  EXPECT_EQ(j["parameters"]["testChannels"], (nlohmann::json{"R", "G", "B"}));
  EXPECT_EQ(j["parameters"]["channels"], (nlohmann::json{"E_ind.R", "E_ind.G", "E_ind.B"}));
  EXPECT_EQ(j["flip"]["mode"], "hdr");
  EXPECT_EQ(j["test"]["encoding"]["dataType"], "half");
  EXPECT_EQ(j["metrics"]["validPixels"].get<int>(), W * (H - 2));
  EXPECT_NEAR(j["metrics"]["energyRatio"].get<double>(), 2.0, 1e-9);  // a unit mismatch: the test is twice as bright
  EXPECT_EQ(j["scale"]["k"].get<double>(), 1.0);
  EXPECT_EQ(test::readFileBytes(dir + "/plain/report.html").find("id=\"scale\""),
            std::string::npos);  // no section for K = 1

  r = compare(dir + "/capture.exr", dir + "/reference.exr", dir + "/scaled", "--scale auto");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  j = report(dir + "/scaled");
  EXPECT_DOUBLE_EQ(j["scale"]["k"].get<double>(), 0.5);
  EXPECT_TRUE(j["scale"]["fitted"].get<bool>());
  EXPECT_EQ(j["metrics"]["rmse"].get<double>(), 0.0);
  EXPECT_EQ(j["flip"]["mean"].get<double>(), 0.0);
  // Before scaling |2e − e| = e: MAE is the mean of the reference over the valid pixels and channels.
  double meanRef = 0;
  for (int y = 0; y < H - 2; ++y)
    for (int x = 0; x < W; ++x)
      for (int c = 0; c < 3; ++c) meanRef += ref.at(x, y, c);
  meanRef /= 3.0 * W * (H - 2);
  EXPECT_NEAR(j["scale"]["metricsBeforeScale"]["mae"].get<double>(), meanRef, 1e-6);
  EXPECT_NE(r.out.find("scale K"), std::string::npos) << r.out;
  const std::string html = test::readFileBytes(dir + "/scaled/report.html");
  EXPECT_NE(html.find("id=\"scale\">test &times; K, K = <b>0.5</b>"), std::string::npos);
  EXPECT_NE(html.find("<th>before scaling</th>"), std::string::npos);

  // A fixed K is applied as given.
  r = compare(dir + "/capture.exr", dir + "/reference.exr", dir + "/fixed", "--scale 0.25 --json-only --flip off");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NEAR(report(dir + "/fixed")["metrics"]["energyRatio"].get<double>(), 0.5, 1e-9);
}

// 8-bit PNGs are sRGB-decoded (default) or taken as they are (--input-transfer linear): MAE of uniform code 128 vs
// code 64 is EOTF(128/255) − EOTF(64/255), or 64/255.
TEST(CliCompareFormats, InputTransferDecidesHowPngCodesAreRead) {
  const std::string dir = test::makeTempDir("cli-compare-png");
  writePng8(dir + "/a.png", 8, 8, 3, std::vector<uint8_t>(8 * 8 * 3, 128));
  writePng8(dir + "/b.png", 8, 8, 3, std::vector<uint8_t>(8 * 8 * 3, 64));
  auto r = compare(dir + "/a.png", dir + "/b.png", dir + "/srgb", "--json-only");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  auto j = report(dir + "/srgb");
  EXPECT_NEAR(j["metrics"]["mae"].get<double>(), srgbToLinear(128 / 255.0) - srgbToLinear(64 / 255.0), 1e-7);
  EXPECT_EQ(j["flip"]["mode"], "ldr");
  EXPECT_EQ(j["test"]["encoding"]["transfer"], "srgb");
  EXPECT_EQ(j["reference"]["encoding"]["format"], "png");
  r = compare(dir + "/a.png", dir + "/b.png", dir + "/lin", "--json-only --input-transfer linear");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  j = report(dir + "/lin");
  EXPECT_NEAR(j["metrics"]["mae"].get<double>(), 64 / 255.0, 1e-7);
  EXPECT_EQ(j["test"]["encoding"]["transfer"], "linear");
  // --flip hdr overrides auto.
  r = compare(dir + "/a.png", dir + "/b.png", dir + "/h", "--json-only --flip hdr");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_EQ(report(dir + "/h")["flip"]["mode"], "hdr");
}

TEST(CliCompareFormats, BadInputsAndOptionsAreRefusedInOneLine) {
  const std::string dir = test::makeTempDir("cli-compare-bad");
  const std::string bad = source("tests/fuzz-regressions/image/");
  writePng8(dir + "/rgb.png", 8, 6, 3, std::vector<uint8_t>(8 * 6 * 3, 100));
  writePng8(dir + "/grey.png", 8, 6, 1, std::vector<uint8_t>(8 * 6, 100));
  writePng8(dir + "/black.png", 8, 6, 3, std::vector<uint8_t>(8 * 6 * 3, 0));
  auto oneLine = [](const test::CommandResult& r) { return std::count(r.err.begin(), r.err.end(), '\n') == 1; };

  for (const char* f : {"png-truncated-idat.png", "png-ihdr-2e30-square.png", "bmp-not-read.bmp", "tiff-dims-2e31.tif",
                        "jpeg-soi-only.jpg", "jpeg-truncated.jpg", "hdr-resolution-1e9-square.hdr"}) {
    const auto r = compare(bad + f, dir + "/rgb.png", dir + "/o-" + f);
    EXPECT_EQ(r.exitCode, 4) << f << ": " << r.err;
    EXPECT_NE(r.err.find(f), std::string::npos) << r.err;
    EXPECT_TRUE(oneLine(r)) << r.err;
    EXPECT_FALSE(fs::exists(dir + "/o-" + std::string(f)));
  }
  auto r = compare(dir + "/grey.png", dir + "/rgb.png", dir + "/o1");
  EXPECT_EQ(r.exitCode, 3) << r.err;
  EXPECT_NE(r.err.find("grey.png's channels Y and"), std::string::npos) << r.err;
  Image xyz(8, 6, {"P.X", "P.Y", "P.Z"});
  writeExr(dir + "/p.exr", xyz);
  r = compare(dir + "/p.exr", dir + "/p.exr", dir + "/o2");
  EXPECT_EQ(r.exitCode, 3) << r.err;
  EXPECT_NE(r.err.find("channels: P.X, P.Y, P.Z"), std::string::npos) << r.err;
  EXPECT_TRUE(oneLine(r)) << r.err;
  r = compare(dir + "/black.png", dir + "/rgb.png", dir + "/o3", "--scale auto");
  EXPECT_EQ(r.exitCode, 1) << r.err;
  EXPECT_NE(r.err.find("--scale auto: the test is 0"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/o3/report.json"));
  for (const char* opt : {"--scale 0", "--scale -1", "--scale k", "--input-transfer gamma", "--flip sdr"}) {
    r = compare(dir + "/rgb.png", dir + "/rgb.png", dir + "/o4", opt);
    EXPECT_EQ(r.exitCode, 1) << opt << ": " << r.err;
    EXPECT_TRUE(oneLine(r)) << r.err;
  }
}

// fuzz_image's finding (docs/hardening.md, 6): an EXR channel name that is not UTF-8 made the JSON writer throw;
// the report now shows U+FFFD for the bad byte.
TEST(CliCompareFormats, ChannelNamesThatAreNotUtf8StillGiveAReport) {
  const std::string dir = test::makeTempDir("cli-compare-utf8");
  const std::string f = source("tests/fuzz-regressions/image/ok-exr-string-not-utf8.exr");
  const auto r = compare(f, f, dir + "/o", "--flip off");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto j = report(dir + "/o");
  bool replaced = false;
  for (const auto& c : j["test"]["channels"])
    replaced = replaced || c.get<std::string>().find("\xEF\xBF\xBD") != std::string::npos;
  EXPECT_TRUE(replaced);
  EXPECT_EQ(j["parameters"]["channels"], (nlohmann::json{"diffuse.R", "diffuse.G", "diffuse.B"}));
  EXPECT_TRUE(fs::exists(dir + "/o/report.html"));
}
