// `rsmref info` on the bundled scenes, setup files and flags (the precedence seen from the command line).
#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/support.h"

namespace rsmref {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr auto quote = &test::shellQuote;

json infoJson(const std::string& args, test::CommandResult* raw = nullptr) {
  const test::CommandResult r = test::runCommand(quote(test::rsmrefBinary()) + " info --json " + args);
  if (raw) *raw = r;
  EXPECT_EQ(r.exitCode, 0) << r.err;
  if (r.exitCode != 0) return json();
  return json::parse(r.out);
}

TEST(CliInfo, BundledScenesLoadWithTheirLightAndCamera) {
  for (const char* name : {"cornell-box", "leak-wall", "open-plane"}) {
    const std::string dir = test::dataDir() + "/" + name;
    if (!fs::is_directory(dir)) GTEST_SKIP() << dir << " is absent (scripts/make_scenes.py writes it)";
    const json j = infoJson(quote(dir));
    ASSERT_TRUE(j.is_object()) << name;
    EXPECT_GT(j["triangles"].get<int>(), 0) << name;
    ASSERT_GE(j["lights"].size(), 1u) << name;
    ASSERT_GE(j["cameras"].size(), 1u) << name;
    EXPECT_EQ(j["light"]["type"], "spot") << name;
    EXPECT_EQ(j["light"]["source"].get<std::string>().rfind("glTF light", 0), 0u) << name;
    EXPECT_EQ(j["camera"]["source"].get<std::string>().rfind("glTF camera", 0), 0u) << name;
    EXPECT_TRUE(j["warnings"].empty()) << name << ": " << j["warnings"].dump();
    // The spot points straight down in every bundled scene (data/README.md).
    EXPECT_NEAR(j["light"]["direction"][1].get<double>(), -1.0, 1e-6) << name;
  }
}

TEST(CliInfo, DefaultSceneIsTheBundledCornellBox) {
  if (!fs::is_directory(test::dataDir() + "/cornell-box")) GTEST_SKIP() << "data/cornell-box is absent";
  const json j = infoJson("");
  EXPECT_NE(j["scene"].get<std::string>().find("cornell-box"), std::string::npos);
}

TEST(CliInfo, FlagsOverrideTheSetupFileWhichOverridesTheGltf) {
  if (!fs::is_directory(test::dataDir() + "/cornell-box")) GTEST_SKIP() << "data/cornell-box is absent";
  const std::string scene = quote(test::dataDir() + "/cornell-box");
  const json base = infoJson(scene);
  const std::string dir = test::makeTempDir("cli-info");
  const std::string setup = dir + "/setup.json";
  std::ofstream(setup)
      << R"({"camera": {"yfov": 30, "resolution": [320, 240]}, "light": {"intensity": 4, "outerCone": 70}})";
  const json fromFile = infoJson(scene + " --setup " + quote(setup));
  EXPECT_NEAR(fromFile["camera"]["yfovDegrees"].get<double>(), 30.0, 1e-4);
  EXPECT_EQ(fromFile["camera"]["resolution"], json({320, 240}));
  EXPECT_NEAR(fromFile["light"]["intensity"].get<double>(), 4.0, 1e-6);
  EXPECT_NEAR(fromFile["light"]["outerConeDegrees"].get<double>(), 70.0, 1e-4);
  EXPECT_EQ(fromFile["light"]["position"], base["light"]["position"]);  // kept from the glTF
  EXPECT_EQ(fromFile["camera"]["eye"], base["camera"]["eye"]);
  const json flags =
      infoJson(scene + " --setup " + quote(setup) +
               " --light-intensity 9 --yfov 45 --resolution 64x32 --eye 0,1,0.5 --light-color 1,0.5,0.25");
  EXPECT_NEAR(flags["light"]["intensity"].get<double>(), 9.0, 1e-6);
  EXPECT_NEAR(flags["light"]["outerConeDegrees"].get<double>(), 70.0, 1e-4);  // from the file still
  EXPECT_NEAR(flags["camera"]["yfovDegrees"].get<double>(), 45.0, 1e-4);
  EXPECT_EQ(flags["camera"]["resolution"], json({64, 32}));
  EXPECT_EQ(flags["camera"]["eye"], json({0.0, 1.0, 0.5}));
  EXPECT_EQ(flags["light"]["color"], json({1.0, 0.5, 0.25}));
}

TEST(CliInfo, BadFlagsAndSetupFilesAreOneLineErrorsNamingTheCulprit) {
  if (!fs::is_directory(test::dataDir() + "/cornell-box")) GTEST_SKIP() << "data/cornell-box is absent";
  const std::string scene = quote(test::dataDir() + "/cornell-box");
  const std::string dir = test::makeTempDir("cli-info");
  std::ofstream(dir + "/typo.json") << R"({"light": {"intensty": 4}})";
  const std::pair<std::string, std::string> cases[] = {
      {"--setup " + quote(dir + "/typo.json"), "light.intensty"},
      {"--setup " + quote(dir + "/missing.json"), "missing.json"},
      {"--eye 1,2", "--eye"},
      {"--light-intensity nan", "--light-intensity"},
      {"--yfov inf", "--yfov"},
      {"--resolution 512", "--resolution"},
      {"--light-type area", "--light-type"},
      {"--light nosuch", "--light nosuch: no light of that name or index (the lights: 0 'spot')"},
      {"--light-direction 0,-1,0 --light-target 0,0,0", "--light-target"},
      {"--light-outer 120", "cone"},
  };
  for (const auto& [args, needle] : cases) {
    const test::CommandResult r = test::runCommand(quote(test::rsmrefBinary()) + " info " + scene + " " + args);
    EXPECT_NE(r.exitCode, 0) << args;
    EXPECT_LT(r.exitCode, 128) << args;
    EXPECT_NE(r.err.find(needle), std::string::npos) << args << " -> " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << " -> " << r.err;
  }
}

TEST(CliInfo, SharedScenesGetALightFromTheirSetupFiles) {
  RSMREF_REQUIRE_SHARED();
  const std::string setups = std::string(RSMREF_SOURCE_DIR) + "/data/setups";
  const std::pair<const char*, int> scenes[] = {{"cornell-box-mcguire", 36},      {"cornell-box-measured", 38},
                                                {"cornell-box-blender", 1040},    {"dabrovic-sponza", 66445},
                                                {"bitterli-dining-room", 269538}, {"bitterli-classroom", 103832}};
  for (const auto& [name, triangles] : scenes) {
    const std::string setup = setups + "/" + name + ".json";
    ASSERT_TRUE(fs::exists(setup)) << setup;
    const json j = infoJson(quote(test::sharedDir() + "/scenes/" + name) + " --setup " + quote(setup));
    ASSERT_TRUE(j.is_object()) << name;
    EXPECT_EQ(j["triangles"].get<int>(), triangles) << name;
    ASSERT_TRUE(j["light"].is_object()) << name;
    EXPECT_GT(j["light"]["intensity"].get<double>(), 0.0) << name;
    EXPECT_NE(j["light"]["source"].get<std::string>().find(".json"), std::string::npos) << name;
  }
  // The sun of the dining room points into the room: from the window side (+x, +y), downwards.
  const json dining = infoJson(quote(test::sharedDir() + "/scenes/bitterli-dining-room") + " --setup " +
                               quote(setups + "/bitterli-dining-room.json"));
  EXPECT_EQ(dining["light"]["type"], "directional");
  EXPECT_LT(dining["light"]["direction"][1].get<double>(), 0.0);
  // The McGuire box's spot sits under the ceiling (y = 1.99) inside the box and points down.
  const json mcguire = infoJson(quote(test::sharedDir() + "/scenes/cornell-box-mcguire") + " --setup " +
                                quote(setups + "/cornell-box-mcguire.json"));
  EXPECT_EQ(mcguire["light"]["type"], "spot");
  EXPECT_LT(mcguire["light"]["position"][1].get<double>(), 1.98);
  EXPECT_GT(mcguire["light"]["position"][1].get<double>(), 1.5);
  EXPECT_NEAR(mcguire["light"]["direction"][1].get<double>(), -1.0, 1e-6);
}

TEST(CliInfo, TextOutputListsEverySection) {
  if (!fs::is_directory(test::dataDir() + "/cornell-box")) GTEST_SKIP() << "data/cornell-box is absent";
  const test::CommandResult r =
      test::runCommand(quote(test::rsmrefBinary()) + " info " + quote(test::dataDir() + "/cornell-box"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << r.err;
  for (const char* section : {"triangles", "vertices", "bounds", "materials", "textures", "lights", "cameras",
                              "warnings", "uses camera", "uses light"})
    EXPECT_NE(r.out.find(section), std::string::npos) << section;
}

}  // namespace
}  // namespace rsmref
