// Light sets from the command line (issue 20): `rsmref info` on data/several-lights (spots 'key' and 'fill', point
// 'bulb') and data/white-room (one point light), a setup file's 'lights', --light, the single-light overrides,
// golden's and validate's refusals of lights they cannot take, and memory estimates that count every RSM.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/support.h"

namespace rsmref {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr auto quote = &test::shellQuote;

std::string rsmref() { return quote(test::rsmrefBinary()); }
std::string severalLights() { return test::dataDir() + "/several-lights"; }
std::string whiteRoom() { return test::dataDir() + "/white-room"; }

#define REQUIRE_SCENE(dir) \
  if (!fs::is_directory(dir)) GTEST_SKIP() << dir << " is absent (scripts/make_scenes.py writes it)"

json infoJson(const std::string& args) {
  const test::CommandResult r = test::runCommand(rsmref() + " info --json " + args);
  EXPECT_EQ(r.exitCode, 0) << args << ": " << r.err;
  if (r.exitCode != 0) return json();
  return json::parse(r.out);
}

using test::expectRefusal;

TEST(CliLights, InfoListsEveryLightOfTheSceneAndUsesThemAll) {
  REQUIRE_SCENE(severalLights());
  const json j = infoJson(quote(severalLights()));
  ASSERT_EQ(j["lights"].size(), 3u);
  const char* names[] = {"key", "fill", "bulb"};
  const char* types[] = {"spot", "spot", "point"};
  for (int i = 0; i < 3; ++i) {
    const json& l = j["lights"][i];
    EXPECT_EQ(l["name"], names[i]);
    EXPECT_EQ(l["type"], types[i]);
    EXPECT_EQ(l["used"], true) << names[i];
    EXPECT_FALSE(l.contains("whyNot")) << names[i];
    EXPECT_EQ(l["source"], std::string("glTF light '") + names[i] + "'");
  }
  EXPECT_EQ(j["lights"][0]["usableBy"], "every command");
  const std::string bulbUse = j["lights"][2]["usableBy"];
  EXPECT_NE(bulbUse.find("estimate --method rsm"), std::string::npos) << bulbUse;
  EXPECT_NE(bulbUse.find("not by estimate --method radial|mlb, golden, validate"), std::string::npos) << bulbUse;
  // The values are the generator's (scripts/make_scenes.py SCENES, data/README.md).
  EXPECT_EQ(j["lights"][2]["position"], json({0.21f, 1.55f, -0.33f}));
  EXPECT_FALSE(j["lights"][2].contains("direction"));  // a point light has none
  EXPECT_FLOAT_EQ(j["lights"][2]["intensity"].get<float>(), 1.5f);
  EXPECT_FLOAT_EQ(j["lights"][0]["intensity"].get<float>(), 8.0f);
  EXPECT_NEAR(j["lights"][1]["innerConeDegrees"].get<double>(), 25.0, 1e-4);
  EXPECT_NEAR(j["lights"][1]["outerConeDegrees"].get<double>(), 50.0, 1e-4);
  EXPECT_EQ(j["usedLights"], json({0, 1, 2}));
  EXPECT_TRUE(j["light"].is_null());  // no single light: several are in use
  EXPECT_FALSE(j.contains("lightProblem"));
  EXPECT_TRUE(j["warnings"].empty()) << j["warnings"].dump();

  const test::CommandResult text = test::runCommand(rsmref() + " info " + quote(severalLights()));
  ASSERT_EQ(text.exitCode, 0) << text.err;
  EXPECT_NE(text.out.find("lights     3 (3 in the glTF)"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("point 'bulb' at (0.21, 1.55, -0.33), 1.5 W/sr"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("uses lights [0] [1] [2], 3 of 3"), std::string::npos) << text.out;
}

TEST(CliLights, LightSelectsAndInfoSaysWhyTheOthersAreNotUsed) {
  REQUIRE_SCENE(severalLights());
  const std::string scene = quote(severalLights());
  const json key = infoJson(scene + " --light key");
  EXPECT_EQ(key["usedLights"], json({0}));
  ASSERT_TRUE(key["light"].is_object());
  EXPECT_EQ(key["light"]["name"], "key");
  EXPECT_EQ(key["light"]["source"], "glTF light 'key'");
  EXPECT_EQ(key["lights"].size(), 3u);  // every candidate is still listed
  for (int i : {1, 2}) {
    EXPECT_EQ(key["lights"][i]["used"], false);
    EXPECT_EQ(key["lights"][i]["whyNot"], "not selected by --light");
  }
  // By index, repeatable, in index order.
  EXPECT_EQ(infoJson(scene + " --light 2 --light key")["usedLights"], json({0, 2}));
  EXPECT_EQ(infoJson(scene + " --light 2")["light"]["name"], "bulb");

  const test::CommandResult text = test::runCommand(rsmref() + " info " + scene + " --light fill");
  ASSERT_EQ(text.exitCode, 0) << text.err;
  EXPECT_NE(text.out.find("from glTF light 'key'; not used: not selected by --light"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("uses light  spot 'fill'"), std::string::npos) << text.out;

  expectRefusal(rsmref() + " info " + scene + " --light lamp",
                {"--light lamp: no light of that name or index (the lights: 0 'key', 1 'fill', 2 'bulb')"});
  expectRefusal(rsmref() + " info " + scene + " --light 3", {"--light 3: no light of that name or index"});
}

TEST(CliLights, TheSingleLightOverridesNeedOneLightInUse) {
  REQUIRE_SCENE(severalLights());
  const std::string scene = quote(severalLights());
  expectRefusal(rsmref() + " info " + scene + " --light-intensity 3",
                {"change one light, but 3 are in use (0 'key', 1 'fill', 2 'bulb')", "--light NAME|INDEX"});
  const std::string dir = test::makeTempDir("cli-lights");
  std::ofstream(dir + "/dim.json") << R"({"light": {"intensity": 2}})";
  expectRefusal(rsmref() + " info " + scene + " --setup " + quote(dir + "/dim.json"),
                {"the setup file's 'light'", "but 3 are in use"});
  const json j = infoJson(scene + " --light fill --light-intensity 3 --light-color 1,0,0");
  EXPECT_EQ(j["usedLights"], json({1}));
  EXPECT_FLOAT_EQ(j["light"]["intensity"].get<float>(), 3.0f);
  EXPECT_EQ(j["light"]["color"], json({1.0, 0.0, 0.0}));
  EXPECT_NEAR(j["light"]["outerConeDegrees"].get<double>(), 50.0, 1e-4);  // the rest is fill's
  EXPECT_EQ(j["light"]["source"], "glTF light 'fill' with overrides (command line)");
  EXPECT_FLOAT_EQ(j["lights"][0]["intensity"].get<float>(), 8.0f);  // key untouched
  // A file's 'light' with the flags' --light: the file changes the selected light.
  const json fromFile = infoJson(scene + " --setup " + quote(dir + "/dim.json") + " --light bulb");
  EXPECT_FLOAT_EQ(fromFile["light"]["intensity"].get<float>(), 2.0f);
  EXPECT_EQ(fromFile["light"]["type"], "point");
}

TEST(CliLights, ASetupFileAddsLights) {
  REQUIRE_SCENE(severalLights());
  const std::string dir = test::makeTempDir("cli-lights");
  const std::string setup = dir + "/more.json";
  std::ofstream(setup) << R"({"lights": [
      {"name": "sun", "type": "directional", "direction": [0, -1, -1], "intensity": 0.5},
      {"type": "point", "position": [0, 1, 0], "intensity": 2, "color": [0.5, 0.5, 1]}]})";
  const std::string scene = quote(severalLights());
  const json j = infoJson(scene + " --setup " + quote(setup));
  ASSERT_EQ(j["lights"].size(), 5u);
  EXPECT_EQ(j["usedLights"], json({0, 1, 2, 3, 4}));
  EXPECT_EQ(j["lights"][3]["name"], "sun");
  EXPECT_EQ(j["lights"][3]["source"], "setup file lights[0]");
  EXPECT_NEAR(j["lights"][3]["direction"][1].get<double>(), -std::sqrt(0.5), 1e-6);  // normalised
  EXPECT_EQ(j["lights"][4]["name"], "setup light 1");
  EXPECT_EQ(j["lights"][4]["position"], json({0.0, 1.0, 0.0}));
  const json sun = infoJson(scene + " --setup " + quote(setup) + " --light sun");
  EXPECT_EQ(sun["usedLights"], json({3}));
  EXPECT_EQ(sun["light"]["type"], "directional");
  EXPECT_EQ(sun["light"]["source"], "setup file lights[0]");
  EXPECT_EQ(infoJson(scene + " --setup " + quote(setup) + " --light 4")["light"]["name"], "setup light 1");

  std::ofstream(dir + "/incomplete.json") << R"({"lights": [{"type": "point", "intensity": 2}]})";
  expectRefusal(rsmref() + " info " + scene + " --setup " + quote(dir + "/incomplete.json"),
                {dir + "/incomplete.json: 'lights[0]': a point light needs a 'position'"});
  std::ofstream(dir + "/typo.json") << R"({"lights": [{"type": "point", "position": [0, 1, 0], "intensty": 2}]})";
  expectRefusal(rsmref() + " info " + scene + " --setup " + quote(dir + "/typo.json"), {"'lights[0].intensty'"});
}

TEST(CliLights, APointLightAloneAndMadeFromFlags) {
  REQUIRE_SCENE(whiteRoom());
  const json room = infoJson(quote(whiteRoom()));
  EXPECT_EQ(room["usedLights"], json({0}));
  EXPECT_EQ(room["light"]["type"], "point");
  EXPECT_EQ(room["light"]["position"], json({0.0, 1.0, 0.0}));
  EXPECT_FLOAT_EQ(room["light"]["intensity"].get<float>(), 1.0f);
  // --light-type point turns the one spot of the Cornell box into a point light at the spot's position.
  const std::string box = test::dataDir() + "/cornell-box";
  REQUIRE_SCENE(box);
  const json pointBox = infoJson(quote(box) + " --light-type point");
  EXPECT_EQ(pointBox["light"]["type"], "point");
  EXPECT_EQ(pointBox["light"]["position"], json({0.0, 1.95f, 0.0}));
}

// A glTF whose only light is of an unknown type has none: info says so (exit 0), the flags make light 0 as they did
// before light sets, and a setup file's 'light' and 'lights' give lights 0 and 1.
TEST(CliLights, WithoutAGltfLightTheFlagsMakeLightZero) {
  const std::string scene = test::dataDir() + "/bad/ok-light-unknown-type.gltf";
  if (!fs::exists(scene)) GTEST_SKIP() << scene << " is absent (data/bad/make_bad.py writes it)";
  const json none = infoJson(quote(scene));
  EXPECT_TRUE(none["lights"].empty());
  EXPECT_TRUE(none["light"].is_null());
  EXPECT_NE(none["lightProblem"].get<std::string>().find("no light"), std::string::npos) << none.dump();
  ASSERT_EQ(none["warnings"].size(), 1u);
  EXPECT_NE(none["warnings"][0].get<std::string>().find("type 'area'"), std::string::npos);
  const json made = infoJson(quote(scene) + " --light-type point --light-position 0,1,0 --light-intensity 2");
  EXPECT_EQ(made["usedLights"], json({0}));
  EXPECT_EQ(made["light"]["type"], "point");
  EXPECT_EQ(made["light"]["source"], "setup (command line)");
  EXPECT_FLOAT_EQ(made["light"]["intensity"].get<float>(), 2.0f);
  expectRefusal(rsmref() + " info " + quote(scene) + " --light-type point --light-intensity 2",
                {"a point light needs a 'position'"});
  const std::string dir = test::makeTempDir("cli-lights");
  std::ofstream(dir + "/both.json") << R"({
      "light": {"name": "main", "type": "spot", "position": [0, 3, 0], "target": [0, 0, 0], "intensity": 4},
      "lights": [{"name": "bulb", "type": "point", "position": [0, 1, 0], "intensity": 1}]})";
  const json both = infoJson(quote(scene) + " --setup " + quote(dir + "/both.json"));
  ASSERT_EQ(both["lights"].size(), 2u);
  EXPECT_EQ(both["lights"][0]["name"], "main");
  EXPECT_EQ(both["lights"][0]["source"], "setup (" + dir + "/both.json)");
  EXPECT_EQ(both["lights"][1]["name"], "bulb");
  EXPECT_EQ(both["usedLights"], json({0, 1}));
}

// golden (and validate, and rsmref-gl through requireGoldenLights) take one spot or directional light: several
// lights or a point light are refused before anything is written, naming the lights and --light.
TEST(CliLights, GoldenRefusesSeveralLightsAndPointLightsAndWritesNothing) {
  REQUIRE_SCENE(severalLights());
  REQUIRE_SCENE(whiteRoom());
  const std::string dir = test::makeTempDir("cli-lights-golden");
  const std::string small = " --resolution 16x16 --rsm-size 32 -o ";
  expectRefusal(rsmref() + " golden " + quote(severalLights()) + small + quote(dir + "/several"),
                {"golden takes one light", "the scene uses 3 (0 'key', 1 'fill', 2 'bulb')", "--light NAME|INDEX"});
  EXPECT_FALSE(fs::exists(dir + "/several"));
  expectRefusal(rsmref() + " golden " + quote(whiteRoom()) + small + quote(dir + "/room"),
                {"golden: light 0 'bulb' is a point light", "no cube version",
                 "the scene has no other light: add one with the setup file's 'lights' and pick it with --light"});
  EXPECT_FALSE(fs::exists(dir + "/room"));
  expectRefusal(rsmref() + " golden " + quote(severalLights()) + " --light bulb" + small + quote(dir + "/bulb"),
                {"light 2 'bulb' is a point light", "leave it out with --light (use the others by name or index)"});
  EXPECT_FALSE(fs::exists(dir + "/bulb"));
  expectRefusal(
      rsmref() + " golden " + quote(severalLights()) + " --light key --light fill" + small + quote(dir + "/two"),
      {"the scene uses 2 (0 'key', 1 'fill')"});
  EXPECT_FALSE(fs::exists(dir + "/two"));

  // --light key: a golden set of the key light alone.
  const test::CommandResult ok =
      test::runCommand(rsmref() + " golden " + quote(severalLights()) + " --light key" + small + quote(dir + "/key"));
  ASSERT_EQ(ok.exitCode, 0) << ok.err;
  std::ifstream manifestFile(dir + "/key/manifest.json");
  ASSERT_TRUE(manifestFile) << "no manifest.json";
  const json manifest = json::parse(manifestFile);
  const json& light = manifest["setup"]["light"];
  EXPECT_EQ(light["type"], "spot");
  EXPECT_FLOAT_EQ(light["intensity"].get<float>(), 8.0f);  // key's (fill has 5)
  EXPECT_EQ(light["position"], json({0.55f, 1.9f, 0.35f}));
  EXPECT_TRUE(fs::exists(dir + "/key/rsm.exr"));
}

TEST(CliLights, ValidateRefusesSeveralLightsAndPointLightsAndWritesNothing) {
  REQUIRE_SCENE(severalLights());
  REQUIRE_SCENE(whiteRoom());
  const std::string dir = test::makeTempDir("cli-lights-validate");
  // A port dump: the golden set of the key light (validate passes it against itself).
  const std::string port = dir + "/port";
  const test::CommandResult golden =
      test::runCommand(rsmref() + " golden " + quote(severalLights()) +
                       " --light key --resolution 16x16 --rsm-size 32 -o " + quote(port));
  ASSERT_EQ(golden.exitCode, 0) << golden.err;
  const auto portFiles = [&] {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(port)) names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
  };
  const std::vector<std::string> before = portFiles();
  const std::string validate = rsmref() + " validate --port " + quote(port) + " --resolution 16x16 ";
  expectRefusal(validate + quote(severalLights()),
                {"validate takes one light", "the scene uses 3 (0 'key', 1 'fill', 2 'bulb')", "--light NAME|INDEX"});
  expectRefusal(validate + quote(whiteRoom()) + " -o " + quote(dir + "/room"),
                {"validate: light 0 'bulb' is a point light", "no cube version"});
  expectRefusal(validate + quote(severalLights()) + " --light bulb -o " + quote(dir + "/bulb"),
                {"light 2 'bulb' is a point light"});
  EXPECT_FALSE(fs::exists(dir + "/room"));
  EXPECT_FALSE(fs::exists(dir + "/bulb"));
  EXPECT_EQ(portFiles(), before);  // no PORT/validate folder either
  const test::CommandResult pass = test::runCommand(validate + quote(severalLights()) + " --light key");
  EXPECT_EQ(pass.exitCode, 0) << pass.out << pass.err;
  EXPECT_NE(pass.out.find("verdict: PASS"), std::string::npos) << pass.out;
}

// The memory estimate counts every RSM: a point light's cube is six. One spot light of the white room's size fits
// under a limit that the room's point light with the same --rsm-size does not (issue 20).
TEST(CliLights, MaxMemoryCountsThePointLightsSixRsms) {
  REQUIRE_SCENE(whiteRoom());
  const std::string dir = test::makeTempDir("cli-lights-memory");
  // 512² texels at 200 bytes (kBytesPerRsmTexel) are 50 MiB per RSM: 160 MiB base + 50 fits in 300M, + 300 not.
  const std::string args = " --rsm-size 512 --resolution 16x16 --max-memory 300M -o ";
  const test::CommandResult spot =
      test::runCommand(rsmref() + " buffers " + quote(whiteRoom()) + " --light-type spot --light-target 0,0,0" + args +
                       quote(dir + "/spot"));
  EXPECT_EQ(spot.exitCode, 0) << spot.err;
  EXPECT_TRUE(fs::exists(dir + "/spot/rsm.exr"));
  expectRefusal(rsmref() + " buffers " + quote(whiteRoom()) + args + quote(dir + "/point"),
                {"buffers: needs about", "6 RSMs 512x512", "over the memory limit of 300 MiB", "--max-memory"});
  EXPECT_FALSE(fs::exists(dir + "/point"));
}

}  // namespace
}  // namespace rsmref
