#include "common/cli/options.h"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <limits>
#include <cstdlib>
#include <filesystem>

#include "common/core/error.h"
#include "common/raster/light_rsms.h"
#include "common/scene/camera_size.h"
#include "common/scene/scene_json.h"

namespace rsmref::cli {

namespace fs = std::filesystem;

namespace {

float parseNumber(const std::string& flag, const std::string& text) {
  const char* begin = text.c_str();
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(begin, &end);
  while (end && *end == ' ') ++end;
  if (text.empty() || end == begin || *end != '\0') throw Error(flag + ": expected a number, got '" + text + "'");
  const float f = static_cast<float>(v);
  if (!std::isfinite(v) || !std::isfinite(f) || errno == ERANGE)
    throw Error(flag + ": '" + text + "' is not a finite number");
  return f;
}

glm::vec3 parseVec3(const std::string& flag, const std::string& text) {
  std::vector<std::string> parts;
  std::string cur;
  for (char c : text) {
    if (c == ',') {
      parts.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  parts.push_back(cur);
  if (parts.size() != 3) throw Error(flag + ": expected three numbers X,Y,Z, got '" + text + "'");
  return {parseNumber(flag, parts[0]), parseNumber(flag, parts[1]), parseNumber(flag, parts[2])};
}

}  // namespace

namespace {

// The value as a number, or NaN when the text is not one (so every rule below refuses it).
double numberOf(const std::string& text) {
  const char* begin = text.c_str();
  char* end = nullptr;
  const double v = std::strtod(begin, &end);
  return end == begin || *end != '\0' ? std::nan("") : v;
}

CLI::Validator numberRule(bool (*accept)(double), const std::string& rule, const std::string& name) {
  return CLI::Validator(
      [accept, rule](std::string& text) -> std::string {
        return accept(numberOf(text)) ? std::string() : "must be " + rule + ", got '" + text + "'";
      },
      "", name);
}

const CLI::Validator kNonEmptyValue(
    [](std::string& text) -> std::string {
      return text.empty() ? "an empty value: give one, or leave the option out" : "";
    },
    "", "NONEMPTY");

}  // namespace

// Finite as the float most options are stored in: 1e39 is a finite double but an infinite float (an
// exponent of 1e39 made every blur weight NaN after the work).
bool finiteFloat(double v) { return std::isfinite(v) && std::fabs(v) <= double(std::numeric_limits<float>::max()); }
const CLI::Validator kFiniteNumber = numberRule([](double v) { return finiteFloat(v); }, "a finite number", "FINITE");
const CLI::Validator kFiniteNonNegative =
    numberRule([](double v) { return finiteFloat(v) && v >= 0.0; }, "a finite number >= 0", "FINITE>=0");
const CLI::Validator kFinitePositive =
    numberRule([](double v) { return finiteFloat(v) && v > 0.0; }, "a finite number > 0", "FINITE>0");

void hardenOptions(CLI::App& app) {
  for (CLI::Option* option : app.get_options()) {
    if (option->get_expected_max() == 0) continue;  // a flag (CLI11 gives flags expected 0, type size 1)
    const std::string name = option->get_name();
    if (name != "--mask-channel" && name != "--estimate-args") option->check(kNonEmptyValue);
    if (option->get_type_name().find("FLOAT") != std::string::npos) option->check(kFiniteNumber);
  }
  for (CLI::App* sub : app.get_subcommands({})) hardenOptions(*sub);
}

void addSceneOptions(CLI::App& cmd, SceneOptions& o) {
  cmd.add_option("SCENE", o.scene,
                 "glTF 2.0 scene (.gltf/.glb), or a folder holding one (or a gltf/ subfolder holding one) "
                 "[default: data/cornell-box]");
  cmd.add_option("--setup", o.setup,
                 "Setup file (JSON) giving or overriding the camera and light (docs/setup-file.md)");
  const std::string camera = "Camera (override the setup file and the glTF)";
  const std::string light = "Light (change the one light in use, or make one where the glTF has none)";
  cmd.add_option("--eye", o.eye, "Camera position X,Y,Z (world)")->group(camera);
  cmd.add_option("--target", o.target, "Point the camera looks at X,Y,Z (world)")->group(camera);
  cmd.add_option("--up", o.up, "Camera up vector X,Y,Z")->group(camera);
  cmd.add_option("--yfov", o.yfov, "Vertical field of view, degrees")->group(camera);
  cmd.add_option("--resolution", o.resolution, "Camera image size WxH, pixels (e.g. 512x512)")->group(camera);
  cmd.add_option("--light", o.lightSelect,
                 "Use only this light (name or index, as `rsmref info` lists them; repeatable). Default: every light")
      ->group("Lights");
  cmd.add_option("--light-type", o.lightType, "spot, directional or point")->group(light);
  cmd.add_option("--light-position", o.lightPosition, "Spot or point light position X,Y,Z (world)")->group(light);
  cmd.add_option("--light-direction", o.lightDirection, "Direction the light travels X,Y,Z (world)")->group(light);
  cmd.add_option("--light-target", o.lightTarget, "Point the light aims at X,Y,Z (instead of --light-direction)")
      ->group(light);
  cmd.add_option("--light-inner", o.lightInner, "Spot inner cone angle, degrees (full intensity inside)")->group(light);
  cmd.add_option("--light-outer", o.lightOuter, "Spot outer cone angle, degrees (zero outside)")->group(light);
  cmd.add_option("--light-intensity", o.lightIntensity,
                 "Spot: radiant intensity on the axis, W/sr; point: radiant intensity, W/sr; directional: irradiance, "
                 "W/m²")
      ->group(light);
  cmd.add_option("--light-color", o.lightColor, "Light colour R,G,B (linear, multiplies the intensity)")->group(light);
  cmd.add_option("--light-ortho-extent", o.lightOrthoExtent,
                 "Directional light: half-extent of the orthographic RSM frustum, scene units (0 = fit the scene)")
      ->group(light);
  cmd.add_option("--threads", o.threads, "Worker threads (0 = all cores); results do not depend on it")
      ->check(kFiniteNonNegative);
  cmd.add_option("--max-triangles", o.maxTriangles, "Refuse scenes with more triangles than this")
      ->check(kFinitePositive);
  addMemoryOption(cmd, o.maxMemory);
  cmd.add_option("--max-texture-pixels", o.maxTexturePixels,
                 "Refuse scenes whose base-colour textures decode to more pixels than this in all")
      ->check(kFinitePositive);
}

std::vector<std::string> sceneInputs(const LoadedScene& loaded, const SceneOptions& o) {
  std::vector<std::string> files = loaded.scene.inputFiles;
  if (files.empty()) files.push_back(loaded.scenePath);
  if (!o.setup.empty()) files.push_back(o.setup);
  return files;
}

void addMemoryOption(CLI::App& cmd, std::string& value) {
  cmd.add_option("--max-memory", value,
                 "Refuse to start when the estimated peak memory exceeds SIZE (e.g. 8G; default $RSMREF_MAX_MEMORY, "
                 "else 3/4 of the RAM)");
}

MemoryEstimate pipelineMemory(const LoadedScene& loaded, int rsmSize, double bytesPerCameraPixel) {
  MemoryEstimate m;
  m.add("base", 1, kBaseBytes);
  m.add("scene " + std::to_string(loaded.scene.triangleCount()) + " triangles",
        static_cast<double>(loaded.scene.triangleCount()), kBytesPerTriangle);
  const size_t rsms = rsmCountOf(loaded.lights);  // every light's, a point light's six faces each
  m.add(
      (rsms == 1 ? "RSM " : std::to_string(rsms) + " RSMs ") + std::to_string(rsmSize) + "x" + std::to_string(rsmSize),
      double(rsms) * rsmSize * rsmSize, kBytesPerRsmTexel);
  m.add("camera " + std::to_string(loaded.camera.width) + "x" + std::to_string(loaded.camera.height),
        double(loaded.camera.width) * loaded.camera.height, bytesPerCameraPixel);
  return m;
}

std::string defaultScenePath() {
  const fs::path fromSource = fs::path(RSMREF_SOURCE_DIR) / "data" / "cornell-box";
  std::error_code ec;
  if (fs::is_directory(fromSource, ec)) return fromSource.string();
  // A moved build or install: look for data/cornell-box above the executable.
  char buf[4096];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof(buf) - 1);
  if (n > 0) {
    buf[n] = '\0';
    fs::path dir = fs::path(buf).parent_path();
    for (int up = 0; up < 5 && !dir.empty(); ++up, dir = dir.parent_path()) {
      if (fs::is_directory(dir / "data" / "cornell-box", ec)) return (dir / "data" / "cornell-box").string();
      if (dir == dir.parent_path()) break;
    }
  }
  return fromSource.string();
}

std::string scenePathFrom(const SceneOptions& o) {
  return resolveScenePath(o.scene.empty() ? defaultScenePath() : o.scene);
}

LoadLimits loadLimitsFrom(const SceneOptions& o) {
  LoadLimits l;
  l.maxTriangles = o.maxTriangles;
  l.maxTexturePixels = o.maxTexturePixels;
  return l;
}

SetupOverrides overridesFrom(const SceneOptions& o) {
  SetupOverrides fromFile;
  if (!o.setup.empty()) fromFile = parseSetupFile(o.setup);
  SetupOverrides flags;
  flags.source = "command line";
  if (!o.eye.empty()) flags.camera.eye = parseVec3("--eye", o.eye);
  if (!o.target.empty()) flags.camera.target = parseVec3("--target", o.target);
  if (!o.up.empty()) flags.camera.up = parseVec3("--up", o.up);
  if (!o.yfov.empty()) flags.camera.yfovDegrees = parseNumber("--yfov", o.yfov);
  if (!o.resolution.empty()) {
    const size_t x = o.resolution.find_first_of("xX");
    int w = 0, h = 0;
    if (x != std::string::npos) {
      char* end = nullptr;
      const std::string ws = o.resolution.substr(0, x), hs = o.resolution.substr(x + 1);
      const long lw = std::strtol(ws.c_str(), &end, 10);
      const bool okW = !ws.empty() && *end == '\0';
      const long lh = std::strtol(hs.c_str(), &end, 10);
      const bool okH = !hs.empty() && *end == '\0';
      if (okW && okH && lw >= 1 && lw <= kMaxCameraSize && lh >= 1 && lh <= kMaxCameraSize) {
        w = static_cast<int>(lw);
        h = static_cast<int>(lh);
      }
    }
    if (w == 0)
      throw Error("--resolution: expected WxH with each in [1, " + std::to_string(kMaxCameraSize) + "], got '" +
                  o.resolution + "'");
    flags.camera.width = w;
    flags.camera.height = h;
  }
  if (!o.lightType.empty()) {
    flags.light.type = enumFromName(kLightTypeNames, o.lightType);
    if (!flags.light.type)
      throw Error("--light-type: expected " + enumNameList(kLightTypeNames, " or ") + ", got '" + o.lightType + "'");
  }
  if (!o.lightPosition.empty()) flags.light.position = parseVec3("--light-position", o.lightPosition);
  if (!o.lightDirection.empty() && !o.lightTarget.empty())
    throw Error("--light-direction and --light-target are alternatives: give one");
  if (!o.lightDirection.empty()) flags.light.direction = parseVec3("--light-direction", o.lightDirection);
  if (!o.lightTarget.empty()) flags.light.target = parseVec3("--light-target", o.lightTarget);
  if (!o.lightInner.empty()) flags.light.innerConeDegrees = parseNumber("--light-inner", o.lightInner);
  if (!o.lightOuter.empty()) flags.light.outerConeDegrees = parseNumber("--light-outer", o.lightOuter);
  if (!o.lightIntensity.empty()) flags.light.intensity = parseNumber("--light-intensity", o.lightIntensity);
  if (!o.lightColor.empty()) flags.light.color = parseVec3("--light-color", o.lightColor);
  if (!o.lightOrthoExtent.empty())
    flags.light.orthoHalfExtent = parseNumber("--light-ortho-extent", o.lightOrthoExtent);
  flags.select = o.lightSelect;
  return mergeOverrides(fromFile, flags);
}

std::shared_ptr<ThreadLimit> threadLimitFrom(const SceneOptions& o) {
  if (o.threads < 0) throw Error("--threads must be >= 0");
  return o.threads > 0 ? std::make_shared<ThreadLimit>(o.threads) : nullptr;
}

LoadedScene loadScene(const SceneOptions& o) {
  LoadedScene r;
  setMemoryLimit(o.maxMemory);  // first, so that a bad value is reported before anything is read
  r.threadLimit = threadLimitFrom(o);
  const SetupOverrides overrides = overridesFrom(o);  // a bad flag fails before a big scene is read
  r.scenePath = scenePathFrom(o);
  r.scene = loadGltf(r.scenePath, loadLimitsFrom(o));
  if (r.scene.triangleCount() == 0) throw InputError(r.scenePath, "the scene has no triangles to render");
  ResolvedSetup s = resolveSetup(r.scene, overrides);
  r.camera = s.camera;
  r.lightCandidates = s.lightCandidates;
  r.lights = s.lights;
  r.cameraSource = s.cameraSource;
  return r;
}

const Light& LoadedScene::onlyLight(const std::string& command, const std::string& why) const {
  if (lights.size() == 1) return lights[0];
  throw Error(command + " takes one light (" + why + "), the scene uses " + std::to_string(lights.size()) + " (" +
              lightList(lightCandidates, usedLightIndices(lightCandidates)) + "): pick one with --light NAME|INDEX");
}

std::string LoadedScene::lightSource() const {
  std::string s;
  for (const LightCandidate& c : lightCandidates)
    if (c.used) s += (s.empty() ? "" : "; ") + c.source;
  return s;
}

void requireGoldenLights(const LoadedScene& loaded, const std::string& command) {
  loaded.onlyLight(command, "a golden set holds one light's stages; docs/port-contract.md, \"Lights\"");
  requireLightTypes(loaded, command, {LightType::Spot, LightType::Directional},
                    "the radial pattern (and so the port contract) has no cube version of");
}

void requireLightTypes(const LoadedScene& loaded, const std::string& command, const std::vector<LightType>& accepted,
                       const std::string& why) {
  auto isAccepted = [&](const Light& l) {
    return std::find(accepted.begin(), accepted.end(), l.type) != accepted.end();
  };
  const bool anyAccepted = std::any_of(loaded.lightCandidates.begin(), loaded.lightCandidates.end(),
                                       [&](const LightCandidate& c) { return isAccepted(c.light); });
  for (size_t i = 0; i < loaded.lightCandidates.size(); ++i) {
    const LightCandidate& c = loaded.lightCandidates[i];
    if (!c.used || isAccepted(c.light)) continue;
    // Where no light of the scene would do, --light alone cannot help: say how to add one.
    throw Error(command + ": light " + std::to_string(i) + " '" + c.light.name + "' is a " +
                enumName(kLightTypeNames, c.light.type) + " light, which " + why +
                (anyAccepted ? "; leave it out with --light (use the others by name or index)"
                             : "; the scene has no other light: add one with the setup file's 'lights' and pick it "
                               "with --light"));
  }
}

}  // namespace rsmref::cli
