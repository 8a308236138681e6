// `rsmref golden --seeds K` and `rsmref validate --statistical` through the command line (docs/port-contract.md
// §18): the seeds file and its manifest entry, a port of rsmref's own pipeline with another seed passing against
// it (with --golden and with SCENE), a biased one failing with the detectable-bias statement, and the refusals: a
// seeds file changed after golden wrote it (exit 4), --seeds 1.
#include <cmath>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/contract/statistical.h"
#include "common/core/image.h"
#include "tests/support.h"

namespace rsmref::test {
namespace {

using nlohmann::json;

// The setup (validate takes it with SCENE) and the pipeline flags (validate takes them from the port's manifest).
const std::string kSetup = " --resolution 64x64 --light-position 0.3,1.8,0.25 --light-direction -0.35,-1,-0.45";
const std::string kArgs = kSetup + " --rsm-size 32 --rmax 0.5";

std::string golden(const std::string& dir, const std::string& extra) {
  const CommandResult r =
      runCommand(rsmrefBinary() + " golden " + dataDir() + "/cornell-box" + kArgs + " " + extra + " -o " + dir);
  EXPECT_EQ(r.exitCode, 0) << r.err;
  return dir;
}

json readJson(const std::string& path) { return json::parse(readFileBytes(path)); }

struct Fixture {
  std::string root, goldenDir, port;
};
const Fixture& fixture() {
  static const Fixture f = [] {
    Fixture x;
    x.root = makeTempDir("cli-statistical");
    x.goldenDir = golden(x.root + "/golden", "--seeds 6");
    x.port = golden(x.root + "/port-seed3", "--seed 3");
    return x;
  }();
  return f;
}

TEST(CliStatistical, GoldenSeedsFileAndManifest) {
  const json m = readJson(fixture().goldenDir + "/manifest.json");
  ASSERT_TRUE(m.contains("seeds"));
  EXPECT_EQ(m["seeds"]["count"], 6);
  // seed_k = (0 XOR 0x9E3779B9) + k.
  EXPECT_EQ(m["seeds"]["seeds"][0].get<uint32_t>(), 0x9E3779B9u);
  EXPECT_EQ(m["seeds"]["seeds"][5].get<uint32_t>(), 0x9E3779B9u + 5);
  EXPECT_EQ(m["seeds"]["imageMeans"]["final"].size(), 6u);
  ASSERT_TRUE(m["files"].contains(analysis::kGoldenSeedsFile));
  const Image s = readImage(fixture().goldenDir + "/" + analysis::kGoldenSeedsFile);
  EXPECT_EQ(s.width, 32);  // the indirect resolution
  EXPECT_EQ(analysis::seedCount(s), 6);
  // The seeds' mean is near the golden's own indirect_raw (another seed), and their variance positive where lit.
  const Image raw = readImage(fixture().goldenDir + "/indirect_raw.exr");
  const double seedsMean = analysis::meanLuminance(
      [&] {
        Image y(s.width, s.height, {"E_ind.R", "E_ind.G", "E_ind.B", "mask"});
        for (int p = 0; p < s.width * s.height; ++p) {
          for (int c = 0; c < 3; ++c) y.pixels[p * 4 + c] = s.pixels[p * 3 + s.requireChannel("Y_mean")];
          y.pixels[p * 4 + 3] = s.pixels[p * 3 + s.requireChannel("mask")];
        }
        return y;
      }(),
      "E_ind");
  EXPECT_NEAR(seedsMean / analysis::meanLuminance(raw, "E_ind"), 1.0, 0.05);
}

TEST(CliStatistical, AnotherSeedPassesABiasedPortFails) {
  const Fixture& f = fixture();
  const std::string out = f.root + "/v-pass";
  CommandResult r = runCommand(rsmrefBinary() + " validate --statistical --no-maps --port " + f.port + " --golden " +
                               f.goldenDir + " -o " + out);
  EXPECT_EQ(r.exitCode, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("could have missed"), std::string::npos) << r.out;
  const json st = readJson(out + "/validate.json").at("statisticalTest");
  EXPECT_EQ(st.at("seeds"), 6);
  EXPECT_EQ(st.at("variance"), "golden seeds");
  const double global = st.at("detectable").at("globalRelativeBias").get<double>();
  EXPECT_GT(global, 0.0);
  EXPECT_LT(global, 0.2);

  // E_ind scaled by 1 + 3 × the stated global bound: the image test must reject it.
  const std::string biased = f.root + "/port-biased";
  runCommand("cp -r " + f.port + " " + biased);
  Image raw = readImage(biased + "/indirect_raw.exr");
  for (const char* c : {"E_ind.R", "E_ind.G", "E_ind.B"}) {
    std::vector<float> v = raw.plane(c);
    for (float& x : v) x *= static_cast<float>(1 + 3 * global);
    raw.setPlane(c, v);
  }
  writeExr(biased + "/indirect_raw.exr", raw);
  r = runCommand(rsmrefBinary() + " validate --statistical --no-maps --port " + biased + " --golden " + f.goldenDir +
                 " -o " + f.root + "/v-fail");
  EXPECT_EQ(r.exitCode, 2) << r.out << r.err;
  bool imageRejected = false;
  const json failed = readJson(f.root + "/v-fail/validate.json");
  for (const json& t : failed.at("statisticalTest").at("tests"))
    if (t.at("family") == "image") imageRejected = t.at("rejected").get<bool>();
  EXPECT_TRUE(imageRejected) << r.out;
}

// The stages after indirect_raw hold no random numbers: they are replayed from the port's own indirect_raw and
// compared texel by texel (issue 37). A post-process bug that keeps the means (the blur with 9 taps where the
// parameters say 17, like an outside port's blur with its depth tolerance in metres) passed the image-mean tests
// of indirect and final alone; it fails at indirect, against the replay. The faithful port passes those rows.
TEST(CliStatistical, PostProcessBugFailsAgainstTheReplay) {
  const Fixture& f = fixture();
  const auto replayRows = [](const json& stage) {
    int rows = 0, failing = 0;
    for (const json& m : stage.at("metrics"))
      if (m.value("against", "golden") == "replay") {
        ++rows;
        failing += m.at("verdict") == "FAIL";
      }
    return std::make_pair(rows, failing);
  };
  CommandResult r = runCommand(rsmrefBinary() + " validate --statistical --no-maps --port " + f.port + " --golden " +
                               f.goldenDir + " -o " + f.root + "/v-replay-pass");
  EXPECT_EQ(r.exitCode, 0) << r.out << r.err;
  // The document outlives the loop: a range-for over a member of a temporary reads freed memory (ASan).
  const json passed = readJson(f.root + "/v-replay-pass/validate.json");
  for (const json& s : passed.at("stages"))
    if (s.at("stage") == "indirect" || s.at("stage") == "final") {
      const auto [rows, failing] = replayRows(s);
      EXPECT_GT(rows, 0) << s.dump();
      EXPECT_EQ(failing, 0) << s.dump();
    }

  // The same port with the blur of 9 taps: same seed, so the same indirect_raw; only indirect and final change.
  const std::string narrow = golden(f.root + "/port-seed3-blur9", "--seed 3 --blur-size 9");
  const std::string faulty = f.root + "/port-blur-fault";
  runCommand("cp -r " + f.port + " " + faulty);
  for (const char* stage : {"/indirect.exr", "/final.exr"}) runCommand("cp " + narrow + stage + " " + faulty + stage);
  r = runCommand(rsmrefBinary() + " validate --statistical --no-maps --port " + faulty + " --golden " + f.goldenDir +
                 " -o " + f.root + "/v-replay-fail");
  EXPECT_EQ(r.exitCode, 2) << r.out << r.err;
  const json report = readJson(f.root + "/v-replay-fail/validate.json");
  EXPECT_EQ(report.at("firstFailingStage"), "indirect") << r.out;
  EXPECT_EQ(report.at("statisticalTest").at("rejected"), 0) << r.out;  // the means alone do not see it
  for (const json& s : report.at("stages"))
    if (s.at("stage") == "indirect") {
      EXPECT_GT(replayRows(s).second, 0) << s.dump();
    }
}

TEST(CliStatistical, SceneModeRendersItsOwnSeeds) {
  const Fixture& f = fixture();
  const CommandResult r = runCommand(rsmrefBinary() + " validate --statistical --no-maps --seeds 4 --port " + f.port +
                                     " " + dataDir() + "/cornell-box" + kSetup + " -o " + f.root + "/v-scene");
  EXPECT_EQ(r.exitCode, 0) << r.out << r.err;
  const json st = readJson(f.root + "/v-scene/validate.json").at("statisticalTest");
  EXPECT_EQ(st.at("seeds"), 4);
  int stages = 0;
  for (const json& t : st.at("tests")) stages += t.at("family") == "stage";
  EXPECT_EQ(stages, 2);  // indirect and final
}

TEST(CliStatistical, RefusesChangedSeedsAndOneSeed) {
  const Fixture& f = fixture();
  const std::string g = f.root + "/golden-changed";
  runCommand("cp -r " + f.goldenDir + " " + g);
  Image s = readImage(g + "/" + analysis::kGoldenSeedsFile);
  s.pixels[0] += 1.0f;
  writeExr(g + "/" + analysis::kGoldenSeedsFile, s);
  CommandResult r = runCommand(rsmrefBinary() + " validate --statistical --no-maps --port " + f.port + " --golden " +
                               g + " -o " + f.root + "/v-changed");
  EXPECT_EQ(r.exitCode, 4) << r.out << r.err;
  EXPECT_NE(r.err.find(analysis::kGoldenSeedsFile), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("checksum"), std::string::npos) << r.err;

  r = runCommand(rsmrefBinary() + " golden " + dataDir() + "/cornell-box" + kArgs + " --seeds 1 -o " + f.root + "/one");
  EXPECT_NE(r.exitCode, 0);
  EXPECT_NE(r.err.find("--seeds 1"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace rsmref::test
