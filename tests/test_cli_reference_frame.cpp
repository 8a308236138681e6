// rsmref reference, issue 30: non-finite results refused before anything is written (a light whose power
// overflows a float, named up front; every output channel checked at the end), the exact frame (E_dir_traced,
// L_dir_traced, final_traced), and --pixel-samples (area-averaged pixels, the same bits at any thread count).
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "common/core/image.h"
#include "common/core/vpl_kernel.h"
#include "tests/support.h"

namespace rsmref {
namespace {

namespace fs = std::filesystem;
std::string rsmref() { return test::rsmrefBinary(); }
const std::string kSmall = " --rsm-size 16 --resolution 16x16 --quiet";

TEST(CliReferenceFrame, ALightWhosePowerOverflowsIsRefusedUpFrontByName) {
  const std::string dir = test::makeTempDir("cliref-overflow");
  // 3e38 W/sr is a float, but its cone's power (10π·3e38/10... = 9.4e38 W) is not: it wrote 21 inf pixels.
  test::expectRefusal(rsmref() + " reference" + kSmall + " --light-intensity 3e38 -o " + dir + "/a.exr",
                      {"light 0", "beyond a float's range", "lower its intensity"});
  EXPECT_FALSE(fs::exists(dir + "/a.exr"));
  // A setup light whose intensity and colour are each a float but whose product is not: 768 non-finite values.
  const std::string setup = dir + "/setup.json";
  std::ofstream(setup) << R"({"lights": [{"name": "huge", "type": "point", "position": [0, 1, 0],
                              "intensity": 1e38, "color": [1e38, 1e38, 1e38]}]})";
  test::expectRefusal(rsmref() + " reference" + kSmall + " --setup " + setup + " -o " + dir + "/b.exr",
                      {"light 1 ('huge')", "beyond a float's range"});
  EXPECT_FALSE(fs::exists(dir + "/b.exr"));
  test::expectRefusal(
      rsmref() + " reference" + kSmall + " --setup " + setup + " --points " + dir + "/p.csv -o " + dir + "/p.json",
      {"light 1 ('huge')"});
}

TEST(CliReferenceFrame, AFinitePowerThatOverflowsAnOutputChannelIsRefusedBeforeWriting) {
  // 1e37 W/sr emits 3.1e37 W (a float), but E_dir = I/d² is 1e43 at the floor point 1 mm below the light, which
  // the odd-sized image's centre pixel looks at: the check of every channel before writing catches it.
  const std::string dir = test::makeTempDir("cliref-overflow2");
  const std::string setup = dir + "/setup.json";
  std::ofstream(setup) << R"({"camera": {"eye": [0, 1, 0], "target": [0, 0, 0], "up": [0, 0, -1]},
                              "light": {"position": [0, 0.001, 0], "intensity": 1e37}})";
  test::expectRefusal(
      rsmref() + " reference --rsm-size 16 --resolution 15x15 --quiet --setup " + setup + " -o " + dir + "/a.exr",
      {"reference: the reference's pixel", "is +Inf", "nothing written"});
  EXPECT_FALSE(fs::exists(dir + "/a.exr"));
}

TEST(CliReferenceFrame, TracedFrameIsTheTracedDirectLightPlusTheSameIndirect) {
  const std::string dir = test::makeTempDir("cliref-traced");
  const auto r = test::runCommand(
      rsmref() + " reference --rsm-size 256 --resolution 32x32 --visibility off --quiet -o " + dir + "/r.exr");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const Image im = readExr(dir + "/r.exr");
  const auto eDir = im.plane("E_dir.R"), eTr = im.plane("E_dir_traced.R"), lTr = im.plane("L_dir_traced.R"),
             fin = im.plane("final_traced.R"), lInd = im.plane("L_ind.R"), rho = im.plane("albedo.R"),
             mask = im.plane("mask");
  int lit = 0, shadowed = 0, agree = 0, pixels = 0;
  for (size_t i = 0; i < eTr.size(); ++i) {
    if (!(mask[i] > 0.0f)) continue;
    ++pixels;
    EXPECT_FLOAT_EQ(lTr[i], rho[i] * float(kInvPi) * eTr[i]);
    EXPECT_FLOAT_EQ(fin[i], lTr[i] + lInd[i]);
    lit += eTr[i] > 0.0f;
    shadowed += eTr[i] == 0.0f && eDir[i] == 0.0f;
    // Algorithm 4 at RSM 256 agrees with the traced shadow but along shadow edges and in its blotches.
    agree += std::abs(eTr[i] - eDir[i]) <= 1e-3f * std::max(eTr[i], eDir[i]);
  }
  EXPECT_GT(lit, pixels / 2);
  EXPECT_GT(shadowed, pixels / 20);
  EXPECT_GT(agree, pixels / 2);
}

TEST(CliReferenceFrame, PixelSamplesAverageStrataWithTheSameBitsAtAnyThreadCount) {
  const std::string dir = test::makeTempDir("cliref-pixels");
  const std::string base = rsmref() + " reference --rsm-size 16 --resolution 24x24 --quiet";
  const auto a = test::runCommand(base + " --pixel-samples 4 --threads 1 -o " + dir + "/a.exr");
  ASSERT_EQ(a.exitCode, 0) << a.err;
  const auto b = test::runCommand(base + " --pixel-samples 4 --threads 2 -o " + dir + "/b.exr");
  ASSERT_EQ(b.exitCode, 0) << b.err;
  const auto c = test::runCommand(base + " -o " + dir + "/c.exr");
  ASSERT_EQ(c.exitCode, 0) << c.err;
  const Image ia = readExr(dir + "/a.exr"), ib = readExr(dir + "/b.exr"), ic = readExr(dir + "/c.exr");
  for (const auto& ch : ia.channels) {
    const auto pa = ia.plane(ch), pb = ib.plane(ch);
    EXPECT_EQ(std::memcmp(pa.data(), pb.data(), pa.size() * 4), 0) << ch;
  }
  // Smooth regions keep the centre's value to within the change across a pixel; edges are averages.
  const auto ea = ia.plane("E_ind.R"), ec = ic.plane("E_ind.R"), ma = ia.plane("mask");
  int close = 0, differ = 0;
  for (size_t i = 0; i < ea.size(); ++i) {
    EXPECT_GE(ma[i], 0.0f);
    EXPECT_LE(ma[i], 1.0f);
    close += std::abs(ea[i] - ec[i]) < 0.05f * ec[i];
    differ += ea[i] != ec[i];
  }
  EXPECT_GT(close, int(0.8 * ea.size()));
  EXPECT_GT(differ, int(0.8 * ea.size()));  // they are other points
  EXPECT_NE(ia.strings.at("rsmref:params").find("\"pixelSamples\":4"), std::string::npos);
  EXPECT_EQ(ic.strings.at("rsmref:params").find("pixelSamples"), std::string::npos);
  test::expectRefusal(base + " --pixel-samples 3 -o " + dir + "/d.exr", {"not a square"});
  test::expectRefusal(base + " --pixel-samples 4 --tile 0/2 -o " + dir + "/d.exr", {"--pixel-samples", "--tile"});
}

}  // namespace
}  // namespace rsmref
