// rsmref info [SCENE]: what was loaded (geometry, materials, textures, lights, cameras, bounds, warnings) and the
// camera and light that the other commands would use.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <optional>
#include <sstream>

#include <nlohmann/json.hpp>

#include "common/core/error.h"
#include "common/core/json_text.h"
#include "common/scene/scene_json.h"
#include "reference/cli/commands.h"
#include "common/cli/options.h"

namespace rsmref::cli {
namespace {

struct InfoOptions {
  SceneOptions scene;
  bool json = false;
};

constexpr double kDeg = 180.0 / 3.14159265358979323846;

std::string vec(const glm::vec3& v) {
  char buf[128];
  std::snprintf(buf, sizeof(buf), "(%g, %g, %g)", v.x, v.y, v.z);
  return buf;
}
std::string vec4(const glm::vec4& v) {
  char buf[160];
  std::snprintf(buf, sizeof(buf), "(%g, %g, %g, %g)", v.x, v.y, v.z, v.w);
  return buf;
}
nlohmann::json jvec(const glm::vec3& v) { return {v.x, v.y, v.z}; }

const char* alphaName(AlphaMode m) {
  return m == AlphaMode::Mask ? "MASK" : m == AlphaMode::Blend ? "BLEND" : "OPAQUE";
}
const char* wrapName(WrapMode m) {
  return m == WrapMode::ClampToEdge ? "clamp" : m == WrapMode::MirroredRepeat ? "mirror" : "repeat";
}

std::string describeLight(const Light& l) {
  std::ostringstream s;
  if (l.type == LightType::Spot) {
    s << "spot '" << l.name << "' at " << vec(l.position) << " towards " << vec(l.direction) << ", " << l.intensity
      << " W/sr, colour " << vec(l.color) << ", cone " << l.innerConeAngle * kDeg << ".." << l.outerConeAngle * kDeg
      << " deg";
  } else if (l.type == LightType::Point) {
    s << "point '" << l.name << "' at " << vec(l.position) << ", " << l.intensity << " W/sr, colour " << vec(l.color)
      << ", cube RSM (6 faces)";
  } else {
    s << "directional '" << l.name << "' travelling " << vec(l.direction) << ", " << l.intensity << " W/m², colour "
      << vec(l.color) << ", ortho half-extent " << (l.orthoHalfExtent > 0 ? std::to_string(l.orthoHalfExtent) : "fit");
  }
  return s.str();
}

// Which commands can use a light of this type: a point light's cube RSM has no radial-pattern version.
const char* lightSupport(LightType type) {
  return type == LightType::Point ? "reference, buffers, estimate --method rsm; not by estimate --method radial|mlb, "
                                    "golden, validate, rsmref-gl (the radial pattern has no cube version, "
                                    "docs/port-contract.md)"
                                  : "every command";
}

std::string describeCamera(const Camera& c) {
  std::ostringstream s;
  s << "'" << c.name << "' eye " << vec(c.eye) << " target " << vec(c.target) << " up " << vec(c.up) << ", yfov "
    << c.yfov * kDeg << " deg, " << c.width << "x" << c.height;
  return s.str();
}

nlohmann::json lightJson(const Light& l) {
  nlohmann::json j = {{"name", l.name},
                      {"type", enumName(kLightTypeNames, l.type)},
                      {"direction", jvec(l.direction)},
                      {"intensity", l.intensity},
                      {"color", jvec(l.color)}};
  if (l.type == LightType::Spot) {
    j["position"] = jvec(l.position);
    j["innerConeDegrees"] = l.innerConeAngle * kDeg;
    j["outerConeDegrees"] = l.outerConeAngle * kDeg;
  } else if (l.type == LightType::Point) {
    j["position"] = jvec(l.position);
    j.erase("direction");
  } else {
    j["orthoHalfExtent"] = l.orthoHalfExtent;
  }
  return j;
}

nlohmann::json cameraJson(const Camera& c) {
  return {{"name", c.name},
          {"eye", jvec(c.eye)},
          {"target", jvec(c.target)},
          {"up", jvec(c.up)},
          {"yfovDegrees", c.yfov * kDeg},
          {"resolution", {c.width, c.height}},
          {"znear", c.znear},
          {"zfar", c.zfar}};
}

void runInfo(const InfoOptions& o) {
  auto threadLimit = threadLimitFrom(o.scene);
  const SetupOverrides overrides = overridesFrom(o.scene);
  const std::string path = scenePathFrom(o.scene);
  const Scene scene = loadGltf(path, loadLimitsFrom(o.scene));
  std::string cameraSource, noLight;
  const Camera camera = resolveCamera(scene, overrides.camera, &cameraSource);
  std::vector<LightCandidate> lights;
  // info works without a light (it says so); any other light problem (a bad --light, an override that needs one
  // light in use) is an error, as in every command.
  if (!scene.lights.empty() || overrides.light.any() || !overrides.lights.empty()) {
    lights = resolveLights(scene, overrides);
  } else {
    try {
      lights = resolveLights(scene, overrides);
    } catch (const Error& e) {
      noLight = e.what();
    }
  }
  if (!overrides.source.empty() && overrides.camera.any()) cameraSource += " (" + overrides.source + ")";
  const std::vector<size_t> used = usedLightIndices(lights);

  if (o.json) {
    nlohmann::json j;
    j["scene"] = path;
    j["triangles"] = scene.triangleCount();
    j["vertices"] = scene.positions.size();
    j["bounds"] = scene.bounds.empty()
                      ? nlohmann::json(nullptr)
                      : nlohmann::json{{"lower", jvec(scene.bounds.lower)}, {"upper", jvec(scene.bounds.upper)}};
    j["materials"] = nlohmann::json::array();
    for (const Material& m : scene.materials)
      j["materials"].push_back(
          {{"name", m.name},
           {"baseColorFactor", {m.baseColorFactor.x, m.baseColorFactor.y, m.baseColorFactor.z, m.baseColorFactor.w}},
           {"baseColorTexture", m.baseColorTexture},
           {"alphaMode", alphaName(m.alphaMode)},
           {"alphaCutoff", m.alphaCutoff},
           {"doubleSided", m.doubleSided}});
    j["textures"] = nlohmann::json::array();
    for (const Texture& t : scene.textures)
      j["textures"].push_back({{"name", t.name},
                               {"width", t.width},
                               {"height", t.height},
                               {"wrapS", wrapName(t.wrapS)},
                               {"wrapT", wrapName(t.wrapT)}});
    j["lights"] = nlohmann::json::array();
    for (const LightCandidate& c : lights) {
      nlohmann::json l = lightJson(c.light);
      l["source"] = c.source;
      l["used"] = c.used;
      if (!c.used) l["whyNot"] = c.whyNot;
      l["usableBy"] = lightSupport(c.light.type);
      j["lights"].push_back(l);
    }
    j["usedLights"] = used;
    j["cameras"] = nlohmann::json::array();
    for (const Camera& c : scene.cameras) j["cameras"].push_back(cameraJson(c));
    j["warnings"] = scene.warnings;
    j["camera"] = cameraJson(camera);
    j["camera"]["source"] = cameraSource;
    if (used.size() == 1) {  // the one light in use, as before several lights were read
      j["light"] = lightJson(lights[used[0]].light);
      j["light"]["source"] = lights[used[0]].source;
    } else {
      j["light"] = nullptr;
    }
    if (!noLight.empty()) j["lightProblem"] = noLight;
    std::cout << jsonText(j, 2) << "\n";
    return;
  }

  std::ostringstream s;
  s << "scene      " << path << "\n";
  s << "triangles  " << scene.triangleCount() << "\n";
  s << "vertices   " << scene.positions.size() << "\n";
  if (scene.bounds.empty())
    s << "bounds     (empty)\n";
  else
    s << "bounds     " << vec(scene.bounds.lower) << " .. " << vec(scene.bounds.upper) << ", diagonal "
      << vec(scene.bounds.diagonal()) << "\n";
  s << "materials  " << scene.materials.size() << "\n";
  for (size_t i = 0; i < scene.materials.size(); ++i) {
    const Material& m = scene.materials[i];
    s << "  [" << i << "] '" << m.name << "' albedo " << vec4(m.baseColorFactor);
    if (m.baseColorTexture >= 0) s << " x texture " << m.baseColorTexture;
    s << ", " << alphaName(m.alphaMode);
    if (m.alphaMode == AlphaMode::Mask) s << " (cutoff " << m.alphaCutoff << ")";
    s << (m.doubleSided ? ", double-sided" : ", single-sided") << "\n";
  }
  s << "textures   " << scene.textures.size() << "\n";
  for (size_t i = 0; i < scene.textures.size(); ++i) {
    const Texture& t = scene.textures[i];
    s << "  [" << i << "] '" << t.name << "' " << t.width << "x" << t.height << ", wrap " << wrapName(t.wrapS) << "/"
      << wrapName(t.wrapT) << "\n";
  }
  s << "lights     " << lights.size() << " (" << scene.lights.size() << " in the glTF)\n";
  for (size_t i = 0; i < lights.size(); ++i)
    s << "  [" << i << "] " << describeLight(lights[i].light) << "\n       from " << lights[i].source << "; "
      << (lights[i].used ? "used" : "not used: " + lights[i].whyNot) << "; usable by "
      << lightSupport(lights[i].light.type) << "\n";
  s << "cameras    " << scene.cameras.size() << "\n";
  for (size_t i = 0; i < scene.cameras.size(); ++i) s << "  [" << i << "] " << describeCamera(scene.cameras[i]) << "\n";
  s << "warnings   " << scene.warnings.size() << "\n";
  for (const std::string& w : scene.warnings) s << "  - " << w << "\n";
  s << "uses camera " << describeCamera(camera) << "\n             from " << cameraSource << "\n";
  if (!noLight.empty())
    s << "uses light  none: " << noLight << "\n";
  else if (used.size() == 1)
    s << "uses light  " << describeLight(lights[used[0]].light) << "\n             from " << lights[used[0]].source
      << "\n";
  else {
    s << "uses lights";
    for (size_t i : used) s << " [" << i << "]";
    s << ", " << used.size() << " of " << lights.size() << ": each its own RSM, the results summed\n";
  }
  std::cout << s.str();
}

void registerInfo(CLI::App& app, int& /*exitCode*/) {
  auto opts = std::make_shared<InfoOptions>();
  CLI::App* cmd =
      app.add_subcommand("info", "Load a scene and print what it holds and the camera/light commands would use");
  addSceneOptions(*cmd, opts->scene);
  cmd->add_flag("--json", opts->json, "Print machine-readable JSON instead of text");
  cmd->callback([opts]() { runInfo(*opts); });
}

const CommandRegistrar reg(10, &registerInfo);

}  // namespace
}  // namespace rsmref::cli
