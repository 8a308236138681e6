// Light sets (common/scene/setup.h resolveLights): every glTF light by default, the setup file's 'lights' appended,
// --light NAME|INDEX selecting, and the single-light overrides changing the one light in use. Each case checks
// which lights come out, their values and the one-line message of a refusal.
#include <cmath>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/gtc/constants.hpp>
#include <gtest/gtest.h>

#include "common/core/error.h"
#include "common/scene/setup.h"
#include "tests/support.h"

namespace rsmref {
namespace {

using test::errorOf;
constexpr double kDeg = glm::pi<double>() / 180.0;

Light spotLight(const std::string& name, glm::vec3 position, float intensity) {
  Light l;
  l.name = name;
  l.type = LightType::Spot;
  l.position = position;
  l.direction = {0, -1, 0};
  l.intensity = intensity;
  l.innerConeAngle = 0.2f;
  l.outerConeAngle = 0.6f;
  return l;
}

// A triangle lit by the glTF lights "key" (spot), "fill" (spot) and "bulb" (point), in that order.
Scene threeLightScene() {
  Scene s;
  s.sourcePath = "three.gltf";
  s.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  s.bounds.extend({0, 0, 0});
  s.bounds.extend({1, 1, 0});
  s.lights.push_back(spotLight("key", {0, 5, 0}, 8));
  s.lights.push_back(spotLight("fill", {1, 4, 0}, 5));
  Light bulb;
  bulb.name = "bulb";
  bulb.type = LightType::Point;
  bulb.position = {0.5f, 1, 0.5f};
  bulb.intensity = 1.5f;
  bulb.color = {1, 0.8f, 0.6f};
  s.lights.push_back(bulb);
  return s;
}

Scene noLightScene() {
  Scene s = threeLightScene();
  s.lights.clear();
  return s;
}

SetupOverrides selecting(std::vector<std::string> keys) {
  SetupOverrides o;
  o.source = "command line";
  o.select = std::move(keys);
  return o;
}

std::vector<std::string> usedNames(const std::vector<LightCandidate>& c) {
  std::vector<std::string> names;
  for (const Light& l : usedLights(c)) names.push_back(l.name);
  return names;
}

using Names = std::vector<std::string>;

TEST(SceneLights, EveryGltfLightIsUsedByDefaultInIndexOrder) {
  const std::vector<LightCandidate> c = resolveLights(threeLightScene(), {});
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(usedNames(c), (Names{"key", "fill", "bulb"}));
  EXPECT_EQ(c[0].source, "glTF light 'key'");
  EXPECT_EQ(c[2].source, "glTF light 'bulb'");
  for (const LightCandidate& l : c) {
    EXPECT_TRUE(l.used) << l.light.name;
    EXPECT_TRUE(l.whyNot.empty()) << l.light.name;
  }
  // The values are the glTF's, untouched.
  EXPECT_EQ(c[2].light.type, LightType::Point);
  EXPECT_EQ(c[2].light.position, glm::vec3(0.5f, 1, 0.5f));
  EXPECT_FLOAT_EQ(c[1].light.intensity, 5.0f);
  const ResolvedSetup r = resolveSetup(threeLightScene(), {});
  EXPECT_EQ(r.lights.size(), 3u);
  EXPECT_NE(errorOf([&] { r.onlyLight(); }).find("3"), std::string::npos);
}

TEST(SceneLights, TheSetupFilesLightsAreAppendedAsCompleteLights) {
  const SetupOverrides o = parseSetupJson(R"({"lights": [
      {"name": "lamp", "type": "point", "position": [0, 2, 0], "intensity": 3, "color": [1, 0.5, 0.25]},
      {"type": "directional", "direction": [0, -2, 0], "intensity": 0.5, "orthoHalfExtent": 4},
      {"name": "accent", "type": "spot", "position": [0, 0, 3], "target": [0, 0, 0], "intensity": 2,
       "innerCone": 10, "outerCone": 30}]})",
                                          "lights.json");
  ASSERT_EQ(o.lights.size(), 3u);
  const std::vector<LightCandidate> c = resolveLights(threeLightScene(), o);
  ASSERT_EQ(c.size(), 6u);  // the glTF's three, then the file's, in its order
  EXPECT_EQ(usedNames(c), (Names{"key", "fill", "bulb", "lamp", "setup light 1", "accent"}));
  EXPECT_EQ(c[3].source, "setup file lights[0]");
  EXPECT_EQ(c[5].source, "setup file lights[2]");
  const Light& lamp = c[3].light;
  EXPECT_EQ(lamp.type, LightType::Point);
  EXPECT_EQ(lamp.position, glm::vec3(0, 2, 0));
  EXPECT_FLOAT_EQ(lamp.intensity, 3.0f);
  EXPECT_EQ(lamp.color, glm::vec3(1, 0.5f, 0.25f));
  const Light& sun = c[4].light;
  EXPECT_EQ(sun.type, LightType::Directional);
  EXPECT_EQ(sun.direction, glm::vec3(0, -1, 0));  // normalised
  EXPECT_FLOAT_EQ(sun.orthoHalfExtent, 4.0f);
  EXPECT_EQ(sun.color, glm::vec3(1));  // default white
  const Light& accent = c[5].light;
  EXPECT_EQ(accent.direction, glm::vec3(0, 0, -1));  // from the target
  EXPECT_NEAR(accent.innerConeAngle, 10 * kDeg, 1e-6);
  EXPECT_NEAR(accent.outerConeAngle, 30 * kDeg, 1e-6);
  // A scene without glTF lights is lit by the file's lights alone.
  const std::vector<LightCandidate> alone = resolveLights(noLightScene(), o);
  EXPECT_EQ(usedNames(alone), (Names{"lamp", "setup light 1", "accent"}));
}

TEST(SceneLights, ASetupFileLightMissingAFieldIsAnErrorNamingTheFileAndTheEntry) {
  auto err = [](const std::string& entry) {
    return errorOf([&] {
      parseSetupJson(R"({"lights": [{"type": "point", "position": [0, 1, 0], "intensity": 1}, )" + entry + "]}",
                     "lights.json");
    });
  };
  const std::pair<std::string, std::string> cases[] = {
      {R"({"position": [0, 1, 0], "intensity": 1})", "'type'"},
      {R"({"type": "point", "position": [0, 1, 0]})", "'intensity'"},
      {R"({"type": "point", "intensity": 1})", "a point light needs a 'position'"},
      {R"({"type": "spot", "intensity": 1, "direction": [0, -1, 0]})", "a spot light needs a 'position'"},
      {R"({"type": "spot", "intensity": 1, "position": [0, 1, 0]})", "a 'direction' or a 'target' is required"},
      {R"({"type": "directional", "intensity": 1})", "a 'direction' or a 'target' is required"},
      {R"({"type": "spot", "intensity": 1, "position": [0, 1, 0], "target": [0, 1, 0]})", "zero vector"},
      {R"({"type": "spot", "intensity": 1, "position": [0, 1, 0], "direction": [0, -1, 0], "outerCone": 100})",
       "cone angles"},
      {R"({"type": "point", "intensity": -1, "position": [0, 1, 0]})", "intensity must be >= 0"},
      {R"({"type": "point", "intensity": 1, "position": [0, 1, 0], "color": [1, -1, 1]})", "color must be >= 0"},
  };
  for (const auto& [entry, needle] : cases) {
    const std::string e = err(entry);
    EXPECT_EQ(e.rfind("lights.json: 'lights[1]': ", 0), 0u) << entry << " -> " << e;
    EXPECT_NE(e.find(needle), std::string::npos) << entry << " -> " << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  }
  // Shape errors name the entry too.
  EXPECT_NE(errorOf([] { parseSetupJson(R"({"lights": {"type": "point"}})", "l.json"); }).find("lights"),
            std::string::npos);
  EXPECT_NE(errorOf([] {
              parseSetupJson(R"({"lights": [{"type": "point", "intensty": 1}]})", "l.json");
            }).find("'lights[0].intensty'"),
            std::string::npos);
  EXPECT_NE(errorOf([] { parseSetupJson(R"({"lights": [{"type": "area"}]})", "l.json"); }).find("lights[0].type"),
            std::string::npos);
  EXPECT_NE(errorOf([] { parseSetupJson(R"({"lights": [3]})", "l.json"); }).find("lights[0]"), std::string::npos);
  // A point light needs neither a direction nor cone angles.
  const SetupOverrides ok =
      parseSetupJson(R"({"lights": [{"type": "point", "position": [0, 1, 0], "intensity": 1}]})", "l.json");
  EXPECT_EQ(resolveLights(noLightScene(), ok).size(), 1u);
}

TEST(SceneLights, LightSelectsByNameThenByIndex) {
  const Scene scene = threeLightScene();
  std::vector<LightCandidate> c = resolveLights(scene, selecting({"fill"}));
  ASSERT_EQ(c.size(), 3u);  // every candidate is still listed
  EXPECT_EQ(usedNames(c), (Names{"fill"}));
  EXPECT_FALSE(c[0].used);
  EXPECT_EQ(c[0].whyNot, "not selected by --light");
  EXPECT_EQ(c[2].whyNot, "not selected by --light");
  EXPECT_EQ(usedNames(resolveLights(scene, selecting({"2"}))), (Names{"bulb"}));
  // Repeatable, in index order whatever the order on the command line; a light named twice is used once.
  EXPECT_EQ(usedNames(resolveLights(scene, selecting({"bulb", "0", "key"}))), (Names{"key", "bulb"}));
  // A name that reads as an index is a name first.
  Scene named = scene;
  named.lights[0].name = "1";
  EXPECT_EQ(usedNames(resolveLights(named, selecting({"1"}))), (Names{"1"}));
  EXPECT_EQ(usedNames(resolveLights(named, selecting({"2"}))), (Names{"bulb"}));
  // The setup file's lights have indices after the glTF's.
  SetupOverrides withFile =
      parseSetupJson(R"({"lights": [{"type": "point", "position": [0, 1, 0], "intensity": 1}]})", "l.json");
  withFile.select = {"3"};
  EXPECT_EQ(usedNames(resolveLights(scene, withFile)), (Names{"setup light 0"}));
  withFile.select = {"setup light 0", "key"};
  EXPECT_EQ(usedNames(resolveLights(scene, withFile)), (Names{"key", "setup light 0"}));
}

TEST(SceneLights, AnUnknownOrAmbiguousLightIsAnErrorListingTheLights) {
  const Scene scene = threeLightScene();
  const std::string list = "(the lights: 0 'key', 1 'fill', 2 'bulb')";
  EXPECT_EQ(errorOf([&] { resolveLights(scene, selecting({"lamp"})); }),
            "--light lamp: no light of that name or index " + list);
  EXPECT_EQ(errorOf([&] { resolveLights(scene, selecting({"3"})); }),
            "--light 3: no light of that name or index " + list);
  EXPECT_EQ(errorOf([&] { resolveLights(scene, selecting({"-1"})); }),
            "--light -1: no light of that name or index " + list);
  EXPECT_EQ(errorOf([&] { resolveLights(scene, selecting({"99999999999999999999"})); }),
            "--light 99999999999999999999: no light of that name or index " + list);
  // One bad key among good ones still fails.
  EXPECT_NE(errorOf([&] { resolveLights(scene, selecting({"key", "Key"})); }).find("--light Key"), std::string::npos);
  Scene twins = scene;
  twins.lights[1].name = "key";
  EXPECT_EQ(errorOf([&] { resolveLights(twins, selecting({"key"})); }),
            "--light key: 2 lights have that name; give the index (the lights: 0 'key', 1 'key', 2 'bulb')");
  EXPECT_EQ(usedNames(resolveLights(twins, selecting({"1"}))), (Names{"key"}));
  EXPECT_EQ(resolveLights(twins, selecting({"1"}))[1].light.intensity, 5.0f);  // the second 'key'
}

TEST(SceneLights, TheSingleLightOverridesChangeTheOneLightInUse) {
  const Scene scene = threeLightScene();
  SetupOverrides o;
  o.source = "command line";
  o.light.intensity = 20.0f;
  EXPECT_EQ(errorOf([&] { resolveLights(scene, o); }),
            "the light overrides (the setup file's 'light', --light-* flags) change one light, but 3 are in use "
            "(0 'key', 1 'fill', 2 'bulb'): pick the one with --light NAME|INDEX, or add lights with the setup "
            "file's 'lights'");
  o.select = {"key", "fill"};
  EXPECT_NE(errorOf([&] { resolveLights(scene, o); }).find("but 2 are in use"), std::string::npos);
  o.select = {"fill"};
  const std::vector<LightCandidate> c = resolveLights(scene, o);
  EXPECT_FLOAT_EQ(c[1].light.intensity, 20.0f);
  EXPECT_EQ(c[1].light.position, glm::vec3(1, 4, 0));  // the rest is fill's
  EXPECT_FLOAT_EQ(c[1].light.outerConeAngle, 0.6f);
  EXPECT_EQ(c[1].source, "glTF light 'fill' with overrides (command line)");
  EXPECT_FLOAT_EQ(c[0].light.intensity, 8.0f);  // the others are untouched
  EXPECT_FLOAT_EQ(c[2].light.intensity, 1.5f);
  // The overrides may turn the one light into another type: a spot made a point light keeps its position.
  SetupOverrides toPoint = selecting({"key"});
  toPoint.light.type = LightType::Point;
  const Light point = resolveLights(scene, toPoint)[0].light;
  EXPECT_EQ(point.type, LightType::Point);
  EXPECT_EQ(point.position, glm::vec3(0, 5, 0));
  // A point light moved by the overrides.
  SetupOverrides moved = selecting({"bulb"});
  moved.light.position = glm::vec3(0, 3, 0);
  EXPECT_EQ(resolveLights(scene, moved)[2].light.position, glm::vec3(0, 3, 0));
  // One glTF light: the overrides change it without --light, exactly as before several lights were read.
  Scene one = scene;
  one.lights.resize(1);
  SetupOverrides dim;
  dim.light.intensity = 2.0f;
  EXPECT_FLOAT_EQ(resolveSetup(one, dim).onlyLight().intensity, 2.0f);
  EXPECT_EQ(resolveSetup(one, dim).onlyLight().position, glm::vec3(0, 5, 0));
}

TEST(SceneLights, WithoutAGltfLightTheSingleLightMakesLightZero) {
  const Scene scene = noLightScene();
  const SetupOverrides o = parseSetupJson(R"({
      "light": {"name": "main", "type": "spot", "position": [0, 3, 0], "direction": [0, -1, 0], "intensity": 4},
      "lights": [{"type": "point", "position": [0, 1, 0], "intensity": 1}]})",
                                          "s.json");
  const std::vector<LightCandidate> c = resolveLights(scene, o);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(usedNames(c), (Names{"main", "setup light 0"}));
  EXPECT_EQ(c[0].source, "setup (s.json)");
  EXPECT_EQ(c[1].source, "setup file lights[0]");
  EXPECT_FLOAT_EQ(c[0].light.intensity, 4.0f);
  SetupOverrides pick = o;
  pick.select = {"0"};
  EXPECT_EQ(usedNames(resolveLights(scene, pick)), (Names{"main"}));
  // 'light' without a glTF light is a new light, so it needs the fields a new light needs, even beside 'lights'.
  const SetupOverrides partial = parseSetupJson(
      R"({"light": {"intensity": 3}, "lights": [{"type": "point", "position": [0, 1, 0], "intensity": 1}]})", "s.json");
  EXPECT_NE(errorOf([&] { resolveLights(scene, partial); }).find("'type'"), std::string::npos);
  // No light anywhere: the message says how to give one.
  const std::string none = errorOf([&] { resolveLights(scene, {}); });
  EXPECT_NE(none.find("no light: three.gltf"), std::string::npos) << none;
  EXPECT_NE(none.find("--setup"), std::string::npos) << none;
  EXPECT_EQ(errorOf([&] { resolveLights(scene, selecting({"0"})); }), none);  // --light cannot make one
}

TEST(SceneLights, MergingKeepsTheFilesLightsAndTheFlagsSelection) {
  SetupOverrides file =
      parseSetupJson(R"({"lights": [{"type": "point", "position": [0, 1, 0], "intensity": 1}]})", "s.json");
  file.select = {"0"};  // (a file cannot select; the merge rule is the same for any layer)
  const SetupOverrides flags = selecting({"bulb"});
  const SetupOverrides merged = mergeOverrides(file, flags);
  EXPECT_EQ(merged.lights.size(), 1u);
  EXPECT_EQ(merged.select, (Names{"bulb"}));  // the higher layer's selection replaces the lower one's
  EXPECT_EQ(mergeOverrides(file, SetupOverrides{}).select, (Names{"0"}));
  EXPECT_EQ(usedNames(resolveLights(threeLightScene(), merged)), (Names{"bulb"}));
}

}  // namespace
}  // namespace rsmref
