// The fault catalogue in statistical mode (docs/port-contract.md §18): the GL port with its own random numbers
// (`rsmref-gl --seed N`, N not a golden seed) validated with `rsmref validate --statistical` against a golden with
// 16 seeds at the size §18 recommends (256², the `spot-tilted` configuration). The faithful port must pass the
// statistical family with two seeds; a handful of catalogued faults whose effect on the mean is ≥ 1 % must fail
// at their stage; the case (the slot off by one on the shipped 64² golden) must fail too; and the output
// must state the bias the test could have missed. The whole catalogue at three sizes and the false-alarm rate over
// 100 seeds are scripts/statistical-faults (too slow for the suite).
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/gl_port_support.h"
#include "tests/support.h"

namespace rsmref::test {
namespace {

using nlohmann::json;

// data/golden/sets.txt's spot-tilted line, without its size.
const std::string kSpotTilted =
    "--rsm-size 64 --light-position 0.3,1.8,0.25 --light-direction -0.35,-1,-0.45 "
    "--eye 0.55,1.25,0.9 --target -0.3,0.7,-0.7 --rmax 0.5";
constexpr int kRecommendedSize = 256;

struct Outcome {
  int exitCode = -1;
  std::string blamed, out;
  json report;
};

// The golden at the recommended size, written once per test binary.
const std::string& recommendedGolden() {
  static const std::string dir = [] {
    const std::string d = makeTempDir("statistical-golden") + "/g";
    const CommandResult r =
        runCommand(rsmrefBinary() + " golden " + dataDir() + "/cornell-box " + kSpotTilted + " --resolution " +
                   std::to_string(kRecommendedSize) + "x" + std::to_string(kRecommendedSize) + " --seeds 16 -o " + d);
    EXPECT_EQ(r.exitCode, 0) << r.err;
    return d;
  }();
  return dir;
}

Outcome runPort(const std::string& golden, int size, const std::string& fault, int seed) {
  Outcome o;
  const std::string dir = makeTempDir("statistical-" + (fault.empty() ? std::string("none") : fault));
  const CommandResult port =
      runCommand(kGl + " " + dataDir() + "/cornell-box " + kSpotTilted + " --resolution " + std::to_string(size) + "x" +
                 std::to_string(size) + " --seed " + std::to_string(seed) + " --dump " + dir +
                 (fault.empty() ? "" : " --fault " + fault));
  if (port.exitCode != 0) {
    ADD_FAILURE() << fault << ": rsmref-gl failed: " << port.err;
    return o;
  }
  const CommandResult v = runCommand(rsmrefBinary() + " validate --statistical --no-maps --port " + dir + " --golden " +
                                     golden + " -o " + dir + "/v");
  o.exitCode = v.exitCode;
  o.out = v.out;
  std::ifstream f(dir + "/v/validate.json");
  if (!f) {
    ADD_FAILURE() << fault << ": no validate.json (exit " << v.exitCode << "): " << v.out << v.err;
    return o;
  }
  o.report = json::parse(f);
  if (o.report.at("firstFailingStage").is_string()) o.blamed = o.report.at("firstFailingStage").get<std::string>();
  return o;
}

TEST(PortStatistical, FaithfulPortPassesWithOtherSeeds) {
  RSMREF_REQUIRE_GL_PORT();
  for (int seed : {1, 2}) {
    const Outcome o = runPort(recommendedGolden(), kRecommendedSize, "", seed);
    // rsm and gbuffer are still compared texel by texel and may warn (single pixels); the statistical family rejects
    // nothing.
    EXPECT_LE(o.exitCode, 1) << o.out;
    EXPECT_EQ(o.blamed, "") << o.out;
    ASSERT_TRUE(o.report.contains("statisticalTest")) << o.out;
    const json& st = o.report.at("statisticalTest");
    EXPECT_EQ(st.at("rejected").get<int>(), 0) << o.out;
    EXPECT_EQ(st.at("seeds").get<int>(), 16);
    // The family: the image, 2 materials, 4 depth bands, 256 tiles, the means of indirect and final.
    EXPECT_EQ(st.at("family").get<int>(), 1 + 2 + 4 + 256 + 2) << o.out;
    // What it could have missed, in both outputs: at 256² a global bias of 1 % is found with ≥ 90 % power.
    EXPECT_NE(o.out.find("could have missed"), std::string::npos) << o.out;
    const json& d = st.at("detectable");
    EXPECT_LT(d.at("globalRelativeBias").get<double>(), 0.01);
    EXPECT_GT(d.at("globalPowerAtOnePercentBias").get<double>(), 0.9);
    EXPECT_GT(d.at("localRelativeBiasWorst").get<double>(), d.at("globalRelativeBias").get<double>());
  }
}

struct Expected {
  const char* fault;
  const char* stage;
};
void PrintTo(const Expected& e, std::ostream* os) { *os << e.fault << " -> " << e.stage; }

class PortStatisticalFault : public ::testing::TestWithParam<Expected> {};

// Faults whose effect on the mean is ≥ 1 % (docs/port-contract.md §18's table) fail at their stage.
TEST_P(PortStatisticalFault, FailsAtTheRecommendedSize) {
  RSMREF_REQUIRE_GL_PORT();
  const Outcome o = runPort(recommendedGolden(), kRecommendedSize, GetParam().fault, 5);
  EXPECT_EQ(o.exitCode, 2) << o.out;
  EXPECT_EQ(o.blamed, GetParam().stage) << o.out;
}

INSTANTIATE_TEST_SUITE_P(Catalogue, PortStatisticalFault,
                         ::testing::Values(Expected{"slot-off-by-one", "indirect_raw"},
                                           Expected{"world-elevation", "indirect_raw"},
                                           Expected{"missing-inv-pi", "indirect_raw"},
                                           Expected{"blur-unnormalized", "indirect"},
                                           Expected{"direct-twice", "final"}),
                         [](const auto& info) {
                           std::string n = info.param.fault;
                           for (char& c : n)
                             if (c == '-') c = '_';
                           return n;
                         });

// The case: the slot off by one changes the image mean by a few per cent and passed the per-tile tests
// alone; the pooled tests find it on the shipped 64² golden.
TEST(PortStatistical, SlotOffByOneFailsOnTheShippedGolden) {
  RSMREF_REQUIRE_GL_PORT();
  const Outcome o = runPort(dataDir() + "/golden/spot-tilted", 64, "slot-off-by-one", 5);
  EXPECT_EQ(o.exitCode, 2) << o.out;
  EXPECT_EQ(o.blamed, "indirect_raw") << o.out;
  bool imageRejected = false;
  for (const json& t : o.report.at("statisticalTest").at("tests"))
    if (t.at("family") == "image") imageRejected = t.at("rejected").get<bool>();
  EXPECT_TRUE(imageRejected) << o.out;
}

}  // namespace
}  // namespace rsmref::test
