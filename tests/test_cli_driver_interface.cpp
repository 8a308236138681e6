// What programs that drive rsmref (the Dask driver, tools/rsmref_dask) rely on: `reference --help-json`, the option
// table as rsmref parses it; `reference --dry-run`, the inputs checked and the gather's cost counted without a render;
// `merge --parts-from FILE`, the parts of a merge from a file (issue 36).
#include <filesystem>
#include <cstring>
#include <fstream>
#include <map>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/core/image.h"
#include "tests/support.h"

namespace rsmref {
namespace {

std::string rsmref() { return test::rsmrefBinary(); }
const std::string kSmall = " --rsm-size 24 --resolution 40x40 --tile-size 8 --quiet";

nlohmann::json helpJson(const std::string& command) {
  const auto r = test::runCommand(rsmref() + " " + command + " --help-json");
  EXPECT_EQ(r.exitCode, 0) << r.err;
  return nlohmann::json::parse(r.out);
}

TEST(CliDriverInterface, HelpJsonSaysWhichOptionsTakeAValue) {
  const nlohmann::json table = helpJson("reference");
  EXPECT_EQ(table["command"], "reference");
  std::map<std::string, nlohmann::json> byName;
  for (const auto& o : table["options"])
    for (const auto& n : o["names"]) byName[n.get<std::string>()] = o;
  ASSERT_TRUE(byName.count("--per-light-layers") && byName.count("--rsm-size") && byName.count("-o"));
  EXPECT_FALSE(byName["--per-light-layers"]["takesValue"].get<bool>());
  EXPECT_FALSE(byName["--no-disc-term"]["takesValue"].get<bool>());
  EXPECT_FALSE(byName["-q"]["takesValue"].get<bool>());
  EXPECT_EQ(byName["-q"]["names"], nlohmann::json::array({"-q", "--quiet"}));
  EXPECT_TRUE(byName["--rsm-size"]["takesValue"].get<bool>());
  EXPECT_TRUE(byName["--output"]["takesValue"].get<bool>());
  EXPECT_TRUE(byName["--light"]["repeatable"].get<bool>());
  EXPECT_FALSE(byName["--rsm-size"]["repeatable"].get<bool>());
  ASSERT_EQ(table["positionals"].size(), 1u);
  EXPECT_EQ(table["positionals"][0]["name"], "SCENE");
  EXPECT_EQ(helpJson("merge")["positionals"][0]["name"], "PARTS");
}

// The table against the parser itself: an option given last without its value is a parse error; a flag there is
// fine (a dry run of a tiny render). (CLI11 takes the next token as the value even when it starts with --, so a
// value-taking option must not be tested with another option after it.)
TEST(CliDriverInterface, HelpJsonAgreesWithTheParserForEveryOption) {
  const nlohmann::json table = helpJson("reference");
  int checked = 0;
  for (const auto& o : table["options"]) {
    const std::string name = o["names"].back().get<std::string>();
    if (name == "--help-json") continue;
    const auto r = test::runTimed(rsmref() + " reference --dry-run --rsm-size 8 --resolution 8x8 " + name, 60);
    EXPECT_EQ(r.r.exitCode == 0, !o["takesValue"].get<bool>()) << name << ": " << r.r.err;
    ++checked;
  }
  EXPECT_GT(checked, 30);
}

TEST(CliDriverInterface, DryRunCountsThePairsOfTheRenderWithoutRendering) {
  const std::string dir = test::makeTempDir("clidrv");
  const auto dry = test::runCommand(rsmref() + " reference" + kSmall + " --dry-run");
  ASSERT_EQ(dry.exitCode, 0) << dry.err;
  const auto j = nlohmann::json::parse(dry.out);
  EXPECT_EQ(j["tiles"], 25);  // 40x40 in 8x8 tiles
  EXPECT_EQ(j["renderedTiles"], 25);
  const std::string loud = kSmall.substr(0, kSmall.find(" --quiet"));
  const auto render = test::runCommand(rsmref() + " reference" + loud + " -o " + dir + "/full.exr");
  ASSERT_EQ(render.exitCode, 0);
  // The cost up front, before the gather: its pixel lights and pairs, the numbers the dry run gives.
  EXPECT_NE(render.err.find(std::to_string(j["vpls"].get<uint64_t>()) + " pixel lights x "), std::string::npos)
      << render.err;
  EXPECT_NE(render.err.find("pairs before culling"), std::string::npos) << render.err;
  const auto stats = nlohmann::json::parse(readImage(dir + "/full.exr").strings.at("rsmref:stats"));
  EXPECT_EQ(j["pairs"], stats["pairs"]);  // every (pixel, pixel light) pair the gather met
  EXPECT_EQ(j["vpls"], stats["vpls"]);
  EXPECT_GT(j["pairs"].get<uint64_t>(), stats["raysCast"].get<uint64_t>());  // an upper bound on the rays
  bool gltf = false;
  for (const auto& f : j["inputs"]) gltf = gltf || f.get<std::string>().find(".gltf") != std::string::npos;
  EXPECT_TRUE(gltf) << j["inputs"];
  // A slice's dry run counts that slice: the slices add up to the whole.
  uint64_t sum = 0;
  for (int i = 0; i < 3; ++i) {
    const auto s = test::runCommand(rsmref() + " reference" + kSmall + " --dry-run --tile " + std::to_string(i) + "/3");
    ASSERT_EQ(s.exitCode, 0) << s.err;
    sum += nlohmann::json::parse(s.out)["pairs"].get<uint64_t>();
  }
  EXPECT_EQ(sum, j["pairs"].get<uint64_t>());
  // --pixel-samples: every frame's pairs (each its own jittered G-buffer: about, not exactly, 4 x one frame's).
  const auto four = test::runCommand(rsmref() + " reference" + kSmall + " --dry-run --pixel-samples 4");
  ASSERT_EQ(four.exitCode, 0) << four.err;
  const auto j4 = nlohmann::json::parse(four.out);
  EXPECT_EQ(j4["frames"], 4);
  EXPECT_NEAR(j4["pairs"].get<double>(), 4.0 * j["pairs"].get<double>(), 0.1 * j["pairs"].get<double>());
  EXPECT_FALSE(j.contains("frames"));
  // Nothing written, even with -o; bad inputs are refused as a render would refuse them.
  ASSERT_EQ(test::runCommand(rsmref() + " reference" + kSmall + " --dry-run -o " + dir + "/no.exr").exitCode, 0);
  EXPECT_FALSE(std::filesystem::exists(dir + "/no.exr"));
  test::expectRefusal(rsmref() + " reference " + dir + "/missing --dry-run", {dir + "/missing", "no such file"});
  test::expectRefusal(rsmref() + " reference" + kSmall + " --dry-run --points " + dir + "/p.json",
                      {"--dry-run", "--points"});
}

TEST(CliDriverInterface, MergePartsFromAFile) {
  const std::string dir = test::makeTempDir("clidrv");
  ASSERT_EQ(test::runCommand(rsmref() + " reference" + kSmall + " -o " + dir + "/full.exr").exitCode, 0);
  for (int i = 0; i < 3; ++i)
    ASSERT_EQ(test::runCommand(rsmref() + " reference" + kSmall + " --tile " + std::to_string(i) + "/3 -o " + dir +
                               "/part" + std::to_string(i) + ".exr")
                  .exitCode,
              0);
  const std::string list = dir + "/parts.txt";
  std::ofstream(list) << dir << "/part2.exr\r\n\n" << dir << "/part0.exr\n  \n" << dir << "/part1.exr";
  const auto m = test::runCommand(rsmref() + " merge --parts-from " + list + " -o " + dir + "/merged.exr");
  ASSERT_EQ(m.exitCode, 0) << m.err;
  const Image full = readImage(dir + "/full.exr"), merged = readImage(dir + "/merged.exr");
  ASSERT_EQ(full.channels, merged.channels);
  EXPECT_EQ(std::memcmp(full.pixels.data(), merged.pixels.data(), full.pixels.size() * sizeof(float)), 0);
  // PARTS and a list together.
  std::ofstream(dir + "/two.txt") << dir << "/part1.exr\n" << dir << "/part2.exr\n";
  const auto both = test::runCommand(rsmref() + " merge " + dir + "/part0.exr --parts-from " + dir + "/two.txt -o " +
                                     dir + "/both.exr");
  ASSERT_EQ(both.exitCode, 0) << both.err;
  EXPECT_EQ(std::memcmp(readImage(dir + "/both.exr").pixels.data(), full.pixels.data(), full.pixels.size() * 4), 0);
  // Refusals name the list and the line; the list is an input like the parts.
  std::ofstream(dir + "/bad.txt") << dir << "/part0.exr\n" << dir << "/nope.exr\n";
  test::expectRefusal(rsmref() + " merge --parts-from " + dir + "/bad.txt -o " + dir + "/x.exr",
                      {dir + "/bad.txt", "line 2", "nope.exr", "is not a file"});
  std::ofstream(dir + "/empty.txt") << "\n \n";
  test::expectRefusal(rsmref() + " merge --parts-from " + dir + "/empty.txt -o " + dir + "/x.exr",
                      {"empty.txt", "lists no parts"});
  test::expectRefusal(rsmref() + " merge --parts-from " + list + " -o " + list, {"refusing to overwrite an input"});
  test::expectRefusal(rsmref() + " merge -o " + dir + "/x.exr", {"no parts given"});
  std::ofstream(dir + "/short.txt") << dir << "/part0.exr\n" << dir << "/part1.exr\n";
  test::expectRefusal(rsmref() + " merge --parts-from " + dir + "/short.txt -o " + dir + "/x.exr",
                      {"slice 2/3 is missing"});
  EXPECT_FALSE(std::filesystem::exists(dir + "/x.exr"));
}

}  // namespace
}  // namespace rsmref
