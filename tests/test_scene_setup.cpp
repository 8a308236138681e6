// Setup files, override precedence (flags > setup file > glTF > fitted camera), and scene path resolution.
#include <cmath>
#include <filesystem>
#include <fstream>

#include <glm/geometric.hpp>
#include <glm/gtc/constants.hpp>
#include <gtest/gtest.h>

#include "common/core/error.h"
#include "common/scene/setup.h"
#include "tests/support.h"

namespace rsmref {
namespace {

namespace fs = std::filesystem;
constexpr double kDeg = glm::pi<double>() / 180.0;

Scene sceneWithLightAndCamera() {
  Scene s;
  s.sourcePath = "test.gltf";
  s.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  s.bounds.extend({0, 0, 0});
  s.bounds.extend({1, 1, 0});
  Light l;
  l.name = "gltf-spot";
  l.type = LightType::Spot;
  l.position = {0, 5, 0};
  l.direction = {0, -1, 0};
  l.intensity = 10;
  l.color = {1, 0.5f, 0.5f};
  l.innerConeAngle = 0.2f;
  l.outerConeAngle = 0.6f;
  s.lights.push_back(l);
  Camera c;
  c.name = "gltf-cam";
  c.eye = {0, 1, 5};
  c.target = {0, 1, 4};
  c.yfov = 0.5f;
  c.width = 640;
  c.height = 480;
  s.cameras.push_back(c);
  return s;
}

using test::errorOf;

TEST(SceneSetup, ParsesEveryField) {
  const SetupOverrides o = parseSetupJson(R"({
    "description": "test",
    "camera": {"eye": [1, 2, 3], "target": [0, 0, 0], "up": [0, 0, 1], "yfov": 30, "resolution": [320, 200],
               "znear": 0.5, "zfar": 100},
    "light": {"name": "key", "type": "spot", "position": [0, 4, 0], "target": [0, 0, 0], "innerCone": 10,
              "outerCone": 20, "intensity": 7.5, "color": [1, 0.9, 0.8]}
  })",
                                          "setup.json");
  EXPECT_EQ(*o.camera.eye, glm::vec3(1, 2, 3));
  EXPECT_EQ(*o.camera.up, glm::vec3(0, 0, 1));
  EXPECT_FLOAT_EQ(*o.camera.yfovDegrees, 30.0f);
  EXPECT_EQ(*o.camera.width, 320);
  EXPECT_EQ(*o.camera.height, 200);
  EXPECT_FLOAT_EQ(*o.camera.znear, 0.5f);
  EXPECT_EQ(*o.light.type, LightType::Spot);
  EXPECT_EQ(*o.light.name, "key");
  EXPECT_EQ(*o.light.target, glm::vec3(0, 0, 0));
  EXPECT_FALSE(o.light.direction.has_value());
  EXPECT_FLOAT_EQ(*o.light.outerConeDegrees, 20.0f);
  EXPECT_FLOAT_EQ(*o.light.intensity, 7.5f);
  // orthoHalfExtent belongs to a directional light (a spot light with it is refused since issue 35).
  const SetupOverrides d = parseSetupJson(
      R"({"light": {"type": "directional", "direction": [0, -1, 0], "intensity": 2, "orthoHalfExtent": 3}})", "s.json");
  EXPECT_FLOAT_EQ(*d.light.orthoHalfExtent, 3.0f);
}

TEST(SceneSetup, UnknownKeysWrongTypesAndNonFiniteNumbersNameTheField) {
  auto err = [](const std::string& text) { return errorOf([&] { parseSetupJson(text, "s.json"); }); };
  EXPECT_NE(err(R"({"camera": {"yfv": 40}})").find("'camera.yfv'"), std::string::npos);
  EXPECT_NE(err(R"({"lihgt": {}})").find("'lihgt'"), std::string::npos);
  EXPECT_NE(err(R"({"light": {"intensty": 3}})").find("'light.intensty'"), std::string::npos);
  EXPECT_NE(err(R"({"camera": {"eye": "abc"}})").find("camera.eye"), std::string::npos);
  EXPECT_NE(err(R"({"camera": {"eye": [1, 2]}})").find("camera.eye"), std::string::npos);
  // nlohmann refuses an overflowing literal while parsing (naming the token); a finite double that overflows a
  // float is caught per field.
  EXPECT_NE(err(R"({"camera": {"yfov": 1e999}})").find("1e999"), std::string::npos);
  EXPECT_NE(err(R"({"light": {"intensity": 1e300}})").find("light.intensity"), std::string::npos);  // inf as float
  EXPECT_NE(err(R"({"light": {"type": "area"}})").find("light.type"), std::string::npos);
  EXPECT_EQ(*parseSetupJson(R"({"light": {"type": "point"}})", "s.json").light.type, LightType::Point);
  EXPECT_NE(err(R"({"camera": {"resolution": [0, 10]}})").find("camera.resolution[0]"), std::string::npos);
  EXPECT_NE(err(R"({"light": {"direction": [0,-1,0], "target": [0,0,0]}})").find("both"), std::string::npos);
  EXPECT_NE(err("[1]").find("JSON object"), std::string::npos);
  EXPECT_NE(err("{").find("not valid JSON"), std::string::npos);
  for (const std::string& e : {err(R"({"camera": {"yfv": 40}})"), err("{")}) {
    EXPECT_EQ(e.rfind("s.json: ", 0), 0u) << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  }
  EXPECT_NE(errorOf([] { parseSetupFile("/nonexistent/setup.json"); }).find("no such setup file"), std::string::npos);
}

TEST(SceneSetup, FlagsOverrideTheSetupFileWhichOverridesTheGltf) {
  const Scene scene = sceneWithLightAndCamera();
  // Nothing given: the glTF's own camera and light.
  ResolvedSetup r = resolveSetup(scene, {});
  EXPECT_EQ(r.camera.name, "gltf-cam");
  EXPECT_EQ(r.onlyLight().name, "gltf-spot");
  EXPECT_FLOAT_EQ(r.onlyLight().intensity, 10.0f);

  const SetupOverrides file = parseSetupJson(
      R"({"camera": {"yfov": 30, "resolution": [100, 50]}, "light": {"intensity": 20, "outerCone": 45}})",
      "setup.json");
  SetupOverrides flags;
  flags.source = "command line";
  flags.light.intensity = 30.0f;
  flags.camera.eye = glm::vec3(0, 1, 9);
  r = resolveSetup(scene, mergeOverrides(file, flags));
  EXPECT_FLOAT_EQ(r.onlyLight().intensity, 30.0f);             // flag beats file
  EXPECT_NEAR(r.onlyLight().outerConeAngle, 45 * kDeg, 1e-6);  // file beats glTF
  EXPECT_FLOAT_EQ(r.onlyLight().innerConeAngle, 0.2f);         // glTF kept
  EXPECT_EQ(r.onlyLight().position, glm::vec3(0, 5, 0));
  EXPECT_EQ(r.onlyLight().color, glm::vec3(1, 0.5f, 0.5f));
  EXPECT_NEAR(r.camera.yfov, 30 * kDeg, 1e-6);
  EXPECT_EQ(r.camera.width, 100);
  EXPECT_EQ(r.camera.height, 50);
  EXPECT_EQ(r.camera.eye, glm::vec3(0, 1, 9));
  EXPECT_EQ(r.camera.target, glm::vec3(0, 1, 4));  // glTF kept: the moved camera still looks at the same point

  // A target in a higher layer replaces a direction in a lower one.
  SetupOverrides dirFile;
  dirFile.light.direction = glm::vec3(1, 0, 0);
  SetupOverrides targetFlag;
  targetFlag.light.target = glm::vec3(0, 0, 0);
  r = resolveSetup(scene, mergeOverrides(dirFile, targetFlag));
  EXPECT_EQ(r.onlyLight().direction, glm::vec3(0, -1, 0));  // from (0,5,0) to the origin
}

TEST(SceneSetup, ALightFromTheSetupAloneAndItsRequiredFields) {
  Scene scene = sceneWithLightAndCamera();
  scene.lights.clear();
  const std::string none = errorOf([&] { resolveSetup(scene, {}); });
  EXPECT_NE(none.find("no light"), std::string::npos);
  EXPECT_NE(none.find("--setup"), std::string::npos);
  EXPECT_NE(none.find("test.gltf"), std::string::npos);

  SetupOverrides o;
  o.light.type = LightType::Directional;
  o.light.intensity = 2.0f;
  EXPECT_NE(errorOf([&] { resolveSetup(scene, o); }).find("direction"), std::string::npos);
  o.light.direction = glm::vec3(0, -2, 0);
  ResolvedSetup r = resolveSetup(scene, o);
  EXPECT_EQ(r.onlyLight().type, LightType::Directional);
  EXPECT_EQ(r.onlyLight().direction, glm::vec3(0, -1, 0));  // normalised
  EXPECT_EQ(r.onlyLight().color, glm::vec3(1.0f));

  SetupOverrides spot;
  spot.light.type = LightType::Spot;
  spot.light.intensity = 5.0f;
  spot.light.target = glm::vec3(0, 0, 0);
  EXPECT_NE(errorOf([&] { resolveSetup(scene, spot); }).find("position"), std::string::npos);
  spot.light.position = glm::vec3(0, 0, 3);
  r = resolveSetup(scene, spot);
  EXPECT_EQ(r.onlyLight().direction, glm::vec3(0, 0, -1));
  EXPECT_FLOAT_EQ(r.onlyLight().innerConeAngle, 0.0f);  // glTF defaults
  EXPECT_NEAR(r.onlyLight().outerConeAngle, glm::pi<double>() / 4, 1e-6);
  spot.light.innerConeDegrees = 50.0f;
  spot.light.outerConeDegrees = 40.0f;
  EXPECT_NE(errorOf([&] { resolveSetup(scene, spot); }).find("cone"), std::string::npos);
  SetupOverrides noIntensity;
  noIntensity.light.type = LightType::Directional;
  noIntensity.light.direction = glm::vec3(0, -1, 0);
  EXPECT_NE(errorOf([&] { resolveSetup(scene, noIntensity); }).find("intensity"), std::string::npos);
}

TEST(SceneSetup, FittedCameraSeesTheWholeBoundsAndOverridesAreChecked) {
  Bounds3 b;
  b.extend({-3, 0, -1});
  b.extend({5, 2, 4});
  for (auto [w, h] : {std::pair{512, 512}, std::pair{800, 200}, std::pair{200, 800}}) {
    const Camera c = fitCamera(b, w, h);
    const glm::vec3 forward = glm::normalize(c.target - c.eye);
    const glm::vec3 right = glm::normalize(glm::cross(forward, c.up));
    const glm::vec3 up = glm::cross(right, forward);
    const double tanY = std::tan(0.5 * c.yfov), tanX = tanY * w / h;
    for (int i = 0; i < 8; ++i) {
      const glm::vec3 corner(i & 1 ? b.upper.x : b.lower.x, i & 2 ? b.upper.y : b.lower.y,
                             i & 4 ? b.upper.z : b.lower.z);
      const glm::vec3 d = corner - c.eye;
      const double z = glm::dot(d, forward);
      ASSERT_GT(z, 0);
      EXPECT_LE(std::abs(glm::dot(d, right)) / z, tanX + 1e-6) << w << "x" << h << " corner " << i;
      EXPECT_LE(std::abs(glm::dot(d, up)) / z, tanY + 1e-6) << w << "x" << h << " corner " << i;
    }
  }
  Scene scene = sceneWithLightAndCamera();
  scene.cameras.clear();
  std::string source;
  const Camera fitted = resolveCamera(scene, {}, &source);
  EXPECT_NE(source.find("fitted"), std::string::npos);
  EXPECT_EQ(fitted.target, scene.bounds.center());
  CameraOverrides bad;
  bad.up = glm::vec3(0, 0, 1);
  bad.eye = glm::vec3(0, 0, 5);
  bad.target = glm::vec3(0, 0, 0);
  EXPECT_NE(errorOf([&] { resolveCamera(scene, bad); }).find("parallel"), std::string::npos);
  CameraOverrides fov;
  fov.yfovDegrees = 180.0f;
  EXPECT_NE(errorOf([&] { resolveCamera(scene, fov); }).find("yfov"), std::string::npos);
}

TEST(SceneSetup, ResolveScenePathAcceptsAFileOrAFolderWithExactlyOneScene) {
  const std::string dir = test::makeTempDir("scenepath");
  fs::create_directories(dir + "/one");
  std::ofstream(dir + "/one/a.gltf") << "{}";
  std::ofstream(dir + "/one/notes.txt") << "x";
  EXPECT_EQ(resolveScenePath(dir + "/one"), dir + "/one/a.gltf");
  EXPECT_EQ(resolveScenePath(dir + "/one/a.gltf"), dir + "/one/a.gltf");
  fs::create_directories(dir + "/nested/gltf");
  std::ofstream(dir + "/nested/gltf/b.GLB") << "x";
  EXPECT_EQ(resolveScenePath(dir + "/nested"), dir + "/nested/gltf/b.GLB");
  fs::create_directories(dir + "/two");
  std::ofstream(dir + "/two/a.gltf") << "{}";
  std::ofstream(dir + "/two/b.glb") << "x";
  const std::string two = errorOf([&] { resolveScenePath(dir + "/two"); });
  EXPECT_NE(two.find("a.gltf"), std::string::npos);
  EXPECT_NE(two.find("b.glb"), std::string::npos);
  fs::create_directories(dir + "/empty");
  EXPECT_NE(errorOf([&] { resolveScenePath(dir + "/empty"); }).find("no .gltf"), std::string::npos);
  EXPECT_NE(errorOf([&] { resolveScenePath(dir + "/missing"); }).find("no such file"), std::string::npos);
}

TEST(SceneSetup, SetupFilesForTheSharedScenesParse) {
  const std::string dir = std::string(RSMREF_SOURCE_DIR) + "/data/setups";
  if (!fs::is_directory(dir)) GTEST_SKIP() << "data/setups is absent";
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() != ".json") continue;
    const SetupOverrides o = parseSetupFile(e.path().string());
    EXPECT_TRUE(o.light.any()) << e.path();  // every shared scene needs a light from outside
    ++n;
  }
  EXPECT_GT(n, 0);
}

}  // namespace
}  // namespace rsmref
