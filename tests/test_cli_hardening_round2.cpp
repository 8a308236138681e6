// Issue 17 (hardening, second round), end to end through the rsmref binary: option values checked at parse time
// by one rule (finite numbers, no empty values, readable bounds), FLIP's ppd range, a named mask channel that
// neither image has, slices and checkpoints of one scene spelt differently, non-UTF-8 file names, huge scene
// scales. docs/hardening.md lists each case.
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/core/image.h"
#include "tests/support.h"

namespace rsmref {
namespace {

namespace fs = std::filesystem;
using test::shellQuote;

std::string rsmref() { return test::rsmrefBinary(); }
const std::string kSmall = " --rsm-size 16 --resolution 16x16 --tile-size 8 --quiet";

int lineCount(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }

// A copy of the bundled Cornell box in dir/name (the glTF and its buffer).
std::string copyCornellBox(const std::string& dir, const std::string& name) {
  const fs::path to = fs::path(dir) / name;
  fs::create_directories(to);
  for (const char* f : {"cornell-box.gltf", "cornell-box.bin"})
    fs::copy_file(fs::path(test::dataDir()) / "cornell-box" / f, to / f);
  return to.string();
}

TEST(CliHardeningRound2, NonFiniteAndEmptyOptionValuesAreRefusedAtParseTime) {
  const std::string dir = test::makeTempDir("cli-hard-opts");
  struct Case {
    std::string args, needle;
  };
  const std::vector<Case> cases = {
      {"reference --shadow-bias nan", "--shadow-bias"},
      {"reference --thesis-min-distance inf", "--thesis-min-distance"},
      {"reference --ray-epsilon -inf", "--ray-epsilon"},
      {"estimate --indirect-scale inf", "--indirect-scale"},
      {"estimate --eye ''", "--eye"},
      {"estimate --resolution ''", "--resolution"},
      {"estimate --light-type ''", "--light-type"},
      {"reference --tile ''", "--tile"},
      {"compare a.exr b.exr --threshold nan", "--threshold"},
      {"compare a.exr b.exr --ppd inf", "--ppd"},
      {"reference --threads -1", "--threads"},
      {"reference --max-triangles 0", "--max-triangles"},
      {"estimate --blur-normal-exponent 1e39", "--blur-normal-exponent"},  // finite as a double, inf as a float
      {"estimate --blur-depth-tolerance -1e39", "--blur-depth-tolerance"},
  };
  for (const Case& c : cases) {
    const auto r = test::runCommand("cd " + shellQuote(dir) + " && " + rsmref() + " " + c.args + " -o x.exr");
    EXPECT_NE(r.exitCode, 0) << c.args;
    EXPECT_NE(r.err.find(c.needle), std::string::npos) << c.args << ": " << r.err;
    // One line of reason, never a 309-digit bound.
    EXPECT_EQ(lineCount(r.err), 1) << c.args << ": " << r.err;
    EXPECT_EQ(r.err.find("179769313486231570814527423731704356798070567525844996598917476803"), std::string::npos)
        << r.err;
    EXPECT_FALSE(fs::exists(dir + "/x.exr")) << c.args;
  }
  // The bounds read as rules.
  const auto r = test::runCommand(rsmref() + " reference --ray-epsilon -1 -o " + shellQuote(dir + "/x.exr"));
  EXPECT_NE(r.err.find("must be a finite number >= 0, got '-1'"), std::string::npos) << r.err;
}

TEST(CliHardeningRound2, PixelsPerDegreeOutsideItsRangeIsAOneLineError) {
  const std::string dir = test::makeTempDir("cli-hard-ppd");
  Image img(8, 8, {"E_ind.R", "E_ind.G", "E_ind.B"});
  for (float& v : img.pixels) v = 0.5f;
  writeExr(dir + "/a.exr", img);
  for (const char* ppd : {"1e30", "1e10", "1001", "0", "-3"}) {
    for (const std::string& cmd : {"compare " + dir + "/a.exr " + dir + "/a.exr -o " + dir + "/out",
                                   "sweep --reference " + dir + "/a.exr --param slots=1 -o " + dir + "/sw"}) {
      const auto r = test::runCommand(rsmref() + " " + cmd + " --ppd " + ppd);
      EXPECT_EQ(r.exitCode, 1) << cmd << " --ppd " << ppd << ": " << r.err;
      EXPECT_NE(r.err.find("must be in (0, 1000]"), std::string::npos) << r.err;
      EXPECT_EQ(lineCount(r.err), 1) << r.err;
    }
  }
  EXPECT_FALSE(fs::exists(dir + "/out"));
  // The top of the range works (a 271-tap filter on 8x8).
  const auto ok = test::runCommand(rsmref() + " compare " + dir + "/a.exr " + dir + "/a.exr -o " + dir +
                                   "/ok --json-only --ppd 1000");
  EXPECT_EQ(ok.exitCode, 0) << ok.err;
}

TEST(CliHardeningRound2, ANamedMaskChannelThatNeitherImageHasIsAMismatch) {
  const std::string dir = test::makeTempDir("cli-hard-mask");
  Image img(8, 8, {"E_ind.R", "E_ind.G", "E_ind.B"});
  for (float& v : img.pixels) v = 0.5f;
  writeExr(dir + "/a.exr", img);
  const std::string base = rsmref() + " compare " + dir + "/a.exr " + dir + "/a.exr --json-only -o ";
  auto r = test::runCommand(base + dir + "/n --mask-channel nosuch");
  EXPECT_EQ(r.exitCode, 3) << r.err;
  EXPECT_NE(r.err.find("neither has the mask channel 'nosuch'"), std::string::npos) << r.err;
  // The default "mask", absent from both, still means every pixel; so does "".
  r = test::runCommand(base + dir + "/d");
  EXPECT_EQ(r.exitCode, 0) << r.err;
  r = test::runCommand(base + dir + "/e --mask-channel ''");
  EXPECT_EQ(r.exitCode, 0) << r.err;
}

// Issue 17 item 12: the scene's identity is its content. Slices of one scene given as a relative path, an
// absolute path and a copy in another folder merge to the unsliced render's bits, and a checkpoint written
// through one spelling resumes through another. An edited buffer is another scene.
TEST(CliHardeningRound2, SlicesAndCheckpointsOfOneSceneSpeltDifferentlyMerge) {
  const std::string dir = test::makeTempDir("cli-hard-identity");
  const std::string a = copyCornellBox(dir, "a"), b = copyCornellBox(dir, "elsewhere/b");
  const std::string cd = "cd " + shellQuote(dir) + " && ";
  auto r = test::runCommand(cd + rsmref() + " reference a" + kSmall + " -o full.exr");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  r = test::runCommand(cd + rsmref() + " reference a/cornell-box.gltf" + kSmall + " --tile 0/3 -o p0.exr");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  r = test::runCommand(rsmref() + " reference " + shellQuote(a) + kSmall + " --tile 1/3 -o " +
                       shellQuote(dir + "/p1.exr"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  r = test::runCommand(cd + rsmref() + " reference elsewhere/b" + kSmall + " --tile 2/3 -o p2.exr");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  r = test::runCommand(cd + rsmref() + " merge p0.exr p1.exr p2.exr -o merged.exr");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const Image full = readExr(dir + "/full.exr"), merged = readExr(dir + "/merged.exr");
  ASSERT_EQ(full.pixels.size(), merged.pixels.size());
  EXPECT_EQ(std::memcmp(full.pixels.data(), merged.pixels.data(), full.pixels.size() * sizeof(float)), 0);
  const auto params = nlohmann::json::parse(full.strings.at("rsmref:params"));
  EXPECT_EQ(params["scene"]["hash"].get<std::string>().rfind("fnv1a64:", 0), 0u) << params["scene"];

  // A checkpoint of a complete render through one spelling is complete through another: nothing to render.
  r = test::runCommand(cd + rsmref() + " reference a" + kSmall + " --checkpoint run.ckpt -o c1.exr");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  r = test::runCommand(rsmref() + " reference " + shellQuote(b) + " --rsm-size 16 --resolution 16x16 --tile-size 8" +
                       " --checkpoint " + shellQuote(dir + "/run.ckpt") + " -o " + shellQuote(dir + "/c2.exr"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.err.find("resuming from"), std::string::npos) << r.err;
  const auto stats = nlohmann::json::parse(readExr(dir + "/c2.exr").strings.at("rsmref:stats"));
  EXPECT_EQ(stats["tilesResumed"].get<int>(), 4) << stats;

  // Other content is another scene, even where the geometry is the same: a byte appended to b's glTF.
  std::ofstream(b + "/cornell-box.gltf", std::ios::app) << " ";
  r = test::runCommand(cd + rsmref() + " reference elsewhere/b" + kSmall + " --tile 2/3 -o q2.exr");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  r = test::runCommand(cd + rsmref() + " merge p0.exr p1.exr q2.exr -o bad.exr");
  EXPECT_EQ(r.exitCode, 1) << r.err;
  EXPECT_NE(r.err.find("q2.exr: was rendered with other parameters"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/bad.exr"));
}

// Issue 17 item 11: file names that are not UTF-8 (legal on Linux) reach JSON output and EXR headers.
TEST(CliHardeningRound2, FileNamesThatAreNotUtf8GiveOutputsNotInternalErrors) {
  const std::string dir = test::makeTempDir("cli-hard-utf8");
  const std::string scene = copyCornellBox(dir, "sc\xff\xfe");
  const std::string setup = dir + "/setup-\xff.json";
  std::ofstream(setup) << "{\"camera\": {\"resolution\": [16, 16]}}\n";
  auto r = test::runCommand(rsmref() + " info --json " + shellQuote(scene) + " --setup " + shellQuote(setup));
  EXPECT_EQ(r.exitCode, 0) << r.err;
  EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
  EXPECT_FALSE(nlohmann::json::parse(r.out, nullptr, false).is_discarded()) << r.out;
  for (const char* cmd : {"reference", "estimate", "buffers"}) {
    const std::string out = dir + "/" + cmd + "\xff.exr";
    r = test::runCommand(rsmref() + " " + cmd + " " + shellQuote(scene) + " --setup " + shellQuote(setup) +
                         " --rsm-size 16 -o " + shellQuote(out) + (std::string(cmd) == "reference" ? " --quiet" : ""));
    EXPECT_EQ(r.exitCode, 0) << cmd << ": " << r.err;
    EXPECT_EQ(r.err.find("internal error"), std::string::npos) << cmd << ": " << r.err;
    EXPECT_TRUE(fs::exists(out)) << cmd;
  }
}

// Issue 17 item 1: a glTF whose root node scales the scene by 1e18 aborted on an Embree assertion.
TEST(CliHardeningRound2, HugeSceneScalesAreRefusedOrRendered) {
  const std::string dir = test::makeTempDir("cli-hard-scale");
  const std::string scene = copyCornellBox(dir, "s");
  auto doc = nlohmann::json::parse(test::readFileBytes(scene + "/cornell-box.gltf"));
  const size_t root = doc["nodes"].size();
  for (const double scale : {1e6, 1e18, 1e30}) {
    nlohmann::json d = doc;
    d["nodes"].push_back({{"name", "root"}, {"children", d["scenes"][0]["nodes"]}, {"scale", {scale, scale, scale}}});
    d["scenes"][0]["nodes"] = nlohmann::json::array({root});
    std::ofstream(scene + "/cornell-box.gltf", std::ios::trunc) << d.dump();
    const auto r =
        test::runCommand(rsmref() + " reference " + shellQuote(scene) + kSmall + " -o " + shellQuote(dir + "/out.exr"));
    if (scale == 1e6) {
      EXPECT_EQ(r.exitCode, 0) << scale << ": " << r.err;
    } else {
      EXPECT_EQ(r.exitCode, 1) << scale << ": " << r.err;
      EXPECT_NE(r.err.find("cornell-box.gltf"), std::string::npos) << r.err;
      EXPECT_EQ(lineCount(r.err), 1) << r.err;
    }
  }
}

// Issue 17 item 5: --points outputs were a JSON tree of about 1.6 kB per point that no estimate counted (600k
// points under --max-memory 1G peaked at 1.9 GB). The output is text now, and the points are counted once read:
// 100k points (about 47 MiB of sums and output text over the 160 MiB base) do not fit in 200 MiB.
TEST(CliHardeningRound2, PointsCountInTheMemoryEstimate) {
  const std::string dir = test::makeTempDir("cli-hard-points");
  {
    std::ofstream f(dir + "/p.csv");
    for (int i = 0; i < 100000; ++i)
      f << (i % 541) / 600.0 - 0.45 << ",0.01," << (i % 617) / 700.0 - 0.44 << ",0,1,0\n";
  }
  const std::string cmd = rsmref() + " reference --rsm-size 16 --resolution 16x16 --quiet --points " +
                          shellQuote(dir + "/p.csv") + " -o " + shellQuote(dir + "/p.json");
  auto r = test::runCommand(cmd + " --max-memory 200M");
  EXPECT_EQ(r.exitCode, 1) << r.err;
  EXPECT_NE(r.err.find("100000 points"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/p.json"));
  r = test::runCommand(cmd + " --max-memory 400M");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto j = nlohmann::json::parse(test::readFileBytes(dir + "/p.json"));
  ASSERT_EQ(j["points"].size(), 100000u);
  const auto& last = j["points"][99999];
  EXPECT_NEAR(last["position"][0].get<float>(), (99999 % 541) / 600.0 - 0.45, 1e-6);  // written with 6 digits
  for (int c = 0; c < 3; ++c) {
    const double e = last["E_ind"][c].get<double>(), en = last["E_ind_novis"][c].get<double>();
    EXPECT_GT(en, 0.0);
    EXPECT_DOUBLE_EQ(last["V_ind"][c].get<double>(), e / en);
  }
}

// Item 14: a JSON object naming a key twice (nlohmann keeps the last silently) is refused in every JSON file a
// user writes: setup files, validate's thresholds and manifests, --points.
TEST(CliHardeningRound2, DuplicateKeysInJsonInputsAreRefused) {
  const std::string dir = test::makeTempDir("cli-hard-dup");
  std::ofstream(dir + "/s.json") << R"({"camera": {"yfov": 40, "eye": [0, 1, 3], "yfov": 50}})";
  std::ofstream(dir + "/t.json") << R"({"rsm": {"flux": {"warn": 1, "warn": 2}}})";
  std::ofstream(dir + "/p.json")
      << R"({"points": [{"position": [0, 0.1, 0], "normal": [0, 1, 0], "normal": [1, 0, 0]}]})";
  std::ofstream(dir + "/ok.json") << R"({"camera": {"yfov": 40}, "light": {"intensity": 2}})";
  const std::string in = "cd " + shellQuote(dir) + " && " + rsmref();
  struct Case {
    std::string args, needle;
  };
  for (const Case& c :
       {Case{" reference --setup s.json" + kSmall + " -o r.exr", "s.json: the key 'yfov' appears twice"},
        Case{" validate --port . --golden . --thresholds t.json", "t.json: the key 'warn' appears twice"},
        Case{" reference --points p.json" + kSmall + " -o r.json", "p.json: the key 'normal' appears twice"}}) {
    const auto r = test::runCommand(in + c.args);
    EXPECT_NE(r.exitCode, 0) << c.args;
    EXPECT_NE(r.err.find(c.needle), std::string::npos) << c.args << ": " << r.err;
    EXPECT_EQ(lineCount(r.err), 1) << r.err;
  }
  // The same keys once each, and one key in two objects, are fine.
  const auto ok = test::runCommand(in + " reference --setup ok.json" + kSmall + " -o r.exr");
  EXPECT_EQ(ok.exitCode, 0) << ok.err;
}

}  // namespace
}  // namespace rsmref
