#include <glm/gtc/constants.hpp>
#include <OpenImageIO/strutil.h>

#include "common/scene/setup.h"
#include "common/core/json_text.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include "common/core/error.h"
#include "common/core/files.h"
#include "common/core/json_reader.h"
#include "common/scene/camera_size.h"
#include "common/scene/scene_json.h"

namespace rsmref {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr double kDegrees = glm::pi<double>() / 180.0;

void rejectUnknownKeys(const std::string& file, const json& obj, const std::string& prefix,
                       const std::vector<std::string>& known) {
  for (auto it = obj.begin(); it != obj.end(); ++it)
    if (std::find(known.begin(), known.end(), it.key()) == known.end())
      throw InputError(file, "unknown key '" + prefix + it.key() + "' (known keys" +
                                 (prefix.empty() ? "" : " in '" + prefix.substr(0, prefix.size() - 1) + "'") + ": " +
                                 OIIO::Strutil::join(known, ", ") + ")");
}

// 'camera.resolution' entries: integers in [1, kMaxCameraSize].
int positiveInt(const JsonReader& r, const json& v, const std::string& field) {
  if (!v.is_number_integer() || v.get<int64_t>() < 1 || v.get<int64_t>() > kMaxCameraSize)
    r.fail(field, "must be an integer in [1, " + std::to_string(kMaxCameraSize) + "]", v);
  return static_cast<int>(v.get<int64_t>());
}

std::string fmt(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

std::string describeVec(const glm::vec3& v) {
  std::ostringstream s;
  s << "(" << v.x << ", " << v.y << ", " << v.z << ")";
  return s.str();
}

// A key that the light's type has no use for is a mistake, not a no-op (issue 35: 'innerCone' on a point light was
// taken without a word); the types each key applies to are docs/setup-file.md's.
void rejectKeysOfOtherLightTypes(const std::string& file, const json& l, const std::string& where, LightType type) {
  struct KeyTypes {
    const char* key;
    std::vector<LightType> types;
    const char* which;
  };
  static const std::vector<KeyTypes> kKeys = {
      {"position", {LightType::Spot, LightType::Point}, "spot and point lights"},
      {"direction", {LightType::Spot, LightType::Directional}, "spot and directional lights"},
      {"target", {LightType::Spot, LightType::Directional}, "spot and directional lights"},
      {"innerCone", {LightType::Spot}, "spot lights"},
      {"outerCone", {LightType::Spot}, "spot lights"},
      {"orthoHalfExtent", {LightType::Directional}, "directional lights"}};
  for (const KeyTypes& k : kKeys)
    if (l.contains(k.key) && std::find(k.types.begin(), k.types.end(), type) == k.types.end())
      throw InputError(file, "'" + where + "." + k.key + "' means nothing for a " + enumName(kLightTypeNames, type) +
                                 " light (it applies to " + k.which + "); remove it");
}

// One light object of a setup file ('light' or an entry of 'lights'); where names it in messages.
LightOverrides parseLightObject(const JsonReader& r, const std::string& file, const json& l, const std::string& where) {
  r.object(l, where);
  rejectUnknownKeys(file, l, where + ".",
                    {"name", "type", "position", "direction", "target", "innerCone", "outerCone", "intensity", "color",
                     "orthoHalfExtent"});
  LightOverrides lo;
  for (auto it = l.begin(); it != l.end(); ++it) {
    const std::string k = it.key(), field = where + "." + k;
    if (k == "name")
      lo.name = r.string(*it, field);
    else if (k == "type")
      lo.type = r.enumeration(*it, field, kLightTypeNames);
    else if (k == "position")
      lo.position = r.vec3(*it, field);
    else if (k == "direction")
      lo.direction = r.vec3(*it, field);
    else if (k == "target")
      lo.target = r.vec3(*it, field);
    else if (k == "color")
      lo.color = r.vec3(*it, field);
    else if (k == "innerCone")
      lo.innerConeDegrees = r.finiteFloat(*it, field);
    else if (k == "outerCone")
      lo.outerConeDegrees = r.finiteFloat(*it, field);
    else if (k == "intensity")
      lo.intensity = r.finiteFloat(*it, field);
    else if (k == "orthoHalfExtent")
      lo.orthoHalfExtent = r.finiteFloat(*it, field);
  }
  if (lo.direction && lo.target)
    throw InputError(file, "'" + where + "' gives both 'direction' and 'target': give one");
  if (lo.type) rejectKeysOfOtherLightTypes(file, l, where, *lo.type);
  return lo;
}

}  // namespace

SetupOverrides parseSetupJson(const std::string& text, const std::string& file) {
  json root;
  try {
    root = parseJsonUniqueKeys(text);
  } catch (const DuplicateJsonKey& e) {
    throw InputError(file, e.what());
  } catch (const json::exception& e) {
    std::string what = e.what();
    if (what.find("] ") != std::string::npos) what = what.substr(what.find("] ") + 2);
    throw InputError(file, "not valid JSON: " + what.substr(0, what.find('\n')));
  }
  if (!root.is_object())
    throw InputError(file, "a setup file is a JSON object ({\"camera\": {...}, \"light\": {...}})");
  rejectUnknownKeys(file, root, "", {"description", "camera", "light", "lights"});
  SetupOverrides o;
  o.source = file;
  const JsonReader r(file);
  if (auto d = root.find("description"); d != root.end()) r.string(*d, "description");
  if (auto c = root.find("camera"); c != root.end()) {
    r.object(*c, "camera");
    rejectUnknownKeys(file, *c, "camera.", {"eye", "target", "up", "yfov", "resolution", "znear", "zfar"});
    CameraOverrides& co = o.camera;
    for (auto it = c->begin(); it != c->end(); ++it) {
      const std::string k = it.key(), field = "camera." + k;
      if (k == "eye")
        co.eye = r.vec3(*it, field);
      else if (k == "target")
        co.target = r.vec3(*it, field);
      else if (k == "up")
        co.up = r.vec3(*it, field);
      else if (k == "yfov")
        co.yfovDegrees = r.finiteFloat(*it, field);
      else if (k == "znear")
        co.znear = r.finiteFloat(*it, field);
      else if (k == "zfar")
        co.zfar = r.finiteFloat(*it, field);
      else if (k == "resolution") {
        if (!it->is_array() || it->size() != 2) r.fail(field, "must be [width, height]", *it);
        co.width = positiveInt(r, (*it)[0], "camera.resolution[0]");
        co.height = positiveInt(r, (*it)[1], "camera.resolution[1]");
      }
    }
  }
  if (auto l = root.find("light"); l != root.end()) o.light = parseLightObject(r, file, *l, "light");
  if (auto l = root.find("lights"); l != root.end()) {
    if (!l->is_array()) r.fail("lights", "must be an array of light objects", *l);
    for (size_t i = 0; i < l->size(); ++i) {
      const std::string where = "lights[" + std::to_string(i) + "]";
      LightOverrides added = parseLightObject(r, file, (*l)[i], where);
      if (!added.name) added.name = "setup light " + std::to_string(i);
      // Each entry is a whole light: checked here, so that the message names the file and the entry.
      try {
        applyLightOverrides(nullptr, added);
      } catch (const Error& e) {
        std::string problem = e.what();
        if (problem.rfind("light: ", 0) == 0) problem.erase(0, 7);
        throw InputError(file, "'" + where + "': " + problem);
      }
      o.lights.push_back(added);
    }
  }
  return o;
}

SetupOverrides parseSetupFile(const std::string& path) {
  return parseSetupJson(readRegularFile(path, kMaxTextInputBytes, "setup file"), path);
}

SetupOverrides mergeOverrides(const SetupOverrides& base, const SetupOverrides& top) {
  SetupOverrides r = base;
  auto take = [](auto& dst, const auto& src) {
    if (src) dst = src;
  };
  take(r.camera.eye, top.camera.eye);
  take(r.camera.target, top.camera.target);
  take(r.camera.up, top.camera.up);
  take(r.camera.yfovDegrees, top.camera.yfovDegrees);
  take(r.camera.width, top.camera.width);
  take(r.camera.height, top.camera.height);
  take(r.camera.znear, top.camera.znear);
  take(r.camera.zfar, top.camera.zfar);
  take(r.light.type, top.light.type);
  take(r.light.position, top.light.position);
  // direction and target are alternatives: the higher layer's choice replaces the lower one's.
  if (top.light.direction || top.light.target) {
    r.light.direction = top.light.direction;
    r.light.target = top.light.target;
  }
  take(r.light.innerConeDegrees, top.light.innerConeDegrees);
  take(r.light.outerConeDegrees, top.light.outerConeDegrees);
  take(r.light.intensity, top.light.intensity);
  take(r.light.color, top.light.color);
  take(r.light.orthoHalfExtent, top.light.orthoHalfExtent);
  take(r.light.name, top.light.name);
  r.lights.insert(r.lights.end(), top.lights.begin(), top.lights.end());
  if (!top.select.empty()) r.select = top.select;
  if (top.camera.any() || top.light.any() || !top.lights.empty() || r.source.empty())
    r.source = r.source.empty() ? top.source : top.source.empty() ? r.source : r.source + " + " + top.source;
  return r;
}

Camera fitCamera(const Bounds3& bounds, int width, int height) {
  Camera c;
  c.name = "fitted";
  c.yfov = static_cast<float>(40.0 * kDegrees);
  c.width = width;
  c.height = height;
  const glm::vec3 center = bounds.empty() ? glm::vec3(0.0f) : bounds.center();
  const float radius = std::max(0.5f * glm::length(bounds.diagonal()), 1e-3f);
  // The sphere fits when sin(fov/2) = r/d; the narrower of the vertical and horizontal fields decides.
  const double aspect = double(width) / height;
  const double halfFov = std::min(0.5 * c.yfov, std::atan(std::tan(0.5 * c.yfov) * aspect));
  const float distance = static_cast<float>(radius / std::sin(halfFov));
  const glm::vec3 dir = glm::normalize(glm::vec3(0.0f, 0.25f, 1.0f));
  c.eye = center + distance * dir;
  c.target = center;
  c.up = glm::vec3(0.0f, 1.0f, 0.0f);
  return c;
}

Camera resolveCamera(const Scene& scene, const CameraOverrides& o, std::string* source) {
  Camera c;
  std::string src;
  if (!scene.cameras.empty()) {
    c = scene.cameras[0];
    src = "glTF camera '" + c.name + "'";
  } else {
    c = fitCamera(scene.bounds, o.width.value_or(512), o.height.value_or(512));
    src = "fitted to the scene bounds";
  }
  if (o.any()) src += " with overrides";
  if (o.eye) c.eye = *o.eye;
  if (o.target) c.target = *o.target;
  if (o.up) c.up = *o.up;
  if (o.yfovDegrees) {
    if (!(*o.yfovDegrees > 0 && *o.yfovDegrees <= kMaxCameraYfovDegrees))
      throw Error("camera yfov " + fmt(*o.yfovDegrees) + " degrees is not in (0, " + fmt(kMaxCameraYfovDegrees) +
                  "] degrees");
    c.yfov = static_cast<float>(*o.yfovDegrees * kDegrees);
  }
  if (o.width) c.width = *o.width;
  if (o.height) c.height = *o.height;
  if (o.znear) c.znear = *o.znear;
  if (o.zfar) c.zfar = *o.zfar;
  if (c.znear < 0 || c.zfar < 0 || (c.zfar > 0 && c.zfar <= c.znear))
    throw Error("camera znear/zfar are invalid (need 0 <= znear < zfar, 0 = derived from the scene)");
  const glm::vec3 view = c.target - c.eye;
  if (!(glm::length(view) > 0)) throw Error("camera eye and target coincide " + describeVec(c.eye));
  if (!(glm::length(c.up) > 0)) throw Error("camera up is the zero vector");
  const glm::vec3 side = glm::cross(glm::normalize(view), glm::normalize(c.up));
  if (!(glm::length(side) > 1e-6f))
    throw Error("camera up " + describeVec(c.up) + " is parallel to the view direction");
  c.up = glm::normalize(c.up);
  if (source) *source = src;
  return c;
}

Light applyLightOverrides(const Light* base, const LightOverrides& o) {
  const bool haveBase = base != nullptr;
  Light l;
  if (haveBase) {
    l = *base;
  } else {
    l.name = "setup";
    if (!o.type) throw Error("light: 'type' (" + enumNameList(kLightTypeNames, ", ") + ") is required for a new light");
    if (!o.intensity)
      throw Error(
          "light: 'intensity' (W/sr for a spot or point light, W/m² for a directional one) is required for a new "
          "light");
  }
  const LightType baseType = l.type;
  if (o.name) l.name = *o.name;
  if (o.type) l.type = *o.type;
  const bool positioned = l.type != LightType::Directional;
  const bool basePositioned = haveBase && baseType != LightType::Directional;
  if (o.position)
    l.position = *o.position;
  else if (positioned && !basePositioned)
    throw Error(std::string("light: a ") + enumName(kLightTypeNames, l.type) + " light needs a 'position'");
  if (o.direction) {
    l.direction = *o.direction;
  } else if (o.target) {
    if (!o.position && !basePositioned) throw Error("light: 'target' needs a 'position' (or give 'direction')");
    l.direction = *o.target - l.position;
  } else if (!haveBase && l.type != LightType::Point) {
    throw Error("light: a 'direction' or a 'target' is required");
  }
  if (l.type != LightType::Point || o.direction || o.target) {
    const float len = glm::length(l.direction);
    if (!(len > 0) || !std::isfinite(len)) throw Error("light: the direction is the zero vector (target == position?)");
    l.direction /= len;
  }
  if (o.innerConeDegrees) l.innerConeAngle = static_cast<float>(*o.innerConeDegrees * kDegrees);
  if (o.outerConeDegrees) l.outerConeAngle = static_cast<float>(*o.outerConeDegrees * kDegrees);
  if (l.type == LightType::Spot) {
    if (!(l.innerConeAngle >= 0 && l.outerConeAngle > 0 && l.innerConeAngle <= l.outerConeAngle &&
          l.outerConeAngle <= glm::pi<double>() / 2 + 1e-6))
      throw Error("light: cone angles must satisfy 0 <= innerCone <= outerCone <= 90 degrees (got " +
                  fmt(l.innerConeAngle / kDegrees) + ", " + fmt(l.outerConeAngle / kDegrees) + ")");
  }
  if (o.intensity) l.intensity = *o.intensity;
  if (!(l.intensity >= 0)) throw Error("light: intensity must be >= 0");
  if (o.color) l.color = *o.color;
  if (!(l.color.x >= 0 && l.color.y >= 0 && l.color.z >= 0)) throw Error("light: color must be >= 0");
  if (o.orthoHalfExtent) l.orthoHalfExtent = *o.orthoHalfExtent;
  if (!(l.orthoHalfExtent >= 0)) throw Error("light: orthoHalfExtent must be >= 0 (0 = fit the scene)");
  return l;
}

namespace {

std::string noLightMessage(const Scene& scene) {
  return "no light: " + (scene.sourcePath.empty() ? std::string("the scene") : scene.sourcePath) +
         " has no KHR_lights_punctual light (rsmref's lights are spot, directional and point lights: an area light or "
         "emissive surface is not one); give one in a setup file (--setup FILE, see docs/setup-file.md) or "
         "with flags, e.g. a point light where the area light is: --light-type point --light-position X,Y,Z "
         "--light-intensity I";
}

// Every candidate as --light names them.
std::string candidateList(const std::vector<LightCandidate>& c) {
  std::vector<size_t> all(c.size());
  for (size_t i = 0; i < c.size(); ++i) all[i] = i;
  return lightList(c, all);
}

// The candidates one --light value names: every light of that name, else the light of that index.
std::vector<size_t> lightsNamed(const std::vector<LightCandidate>& c, const std::string& key) {
  std::vector<size_t> hits;
  for (size_t i = 0; i < c.size(); ++i)
    if (c[i].light.name == key) hits.push_back(i);
  if (!hits.empty()) return hits;
  if (!key.empty() && key.size() <= 9 && key.find_first_not_of("0123456789") == std::string::npos &&
      std::stoul(key) < c.size())
    hits.push_back(std::stoul(key));
  return hits;
}

void applySelection(std::vector<LightCandidate>& c, const std::vector<std::string>& select) {
  if (select.empty()) return;
  std::vector<uint8_t> chosen(c.size(), 0);
  for (const std::string& key : select) {
    const std::vector<size_t> hits = lightsNamed(c, key);
    if (hits.empty())
      throw Error("--light " + key + ": no light of that name or index (the lights: " + candidateList(c) + ")");
    if (hits.size() > 1)
      throw Error("--light " + key + ": " + std::to_string(hits.size()) +
                  " lights have that name; give the index (the lights: " + candidateList(c) + ")");
    chosen[hits[0]] = 1;
  }
  for (size_t i = 0; i < c.size(); ++i)
    if (!chosen[i]) {
      c[i].used = false;
      c[i].whyNot = "not selected by --light";
    }
}

}  // namespace

std::vector<LightCandidate> resolveLights(const Scene& scene, const SetupOverrides& overrides) {
  std::vector<LightCandidate> c;
  for (const Light& l : scene.lights) c.push_back({l, "glTF light '" + l.name + "'", true, ""});
  const std::string from = overrides.source.empty() ? "" : " (" + overrides.source + ")";
  // Without a glTF light the single-light overrides ('light', --light-*) make light 0, as they always did.
  const bool overridesMakeLight = c.empty() && overrides.light.any();
  if (overridesMakeLight) c.push_back({applyLightOverrides(nullptr, overrides.light), "setup" + from, true, ""});
  for (size_t i = 0; i < overrides.lights.size(); ++i)
    c.push_back(
        {applyLightOverrides(nullptr, overrides.lights[i]), "setup file lights[" + std::to_string(i) + "]", true, ""});
  if (c.empty()) throw Error(noLightMessage(scene));
  applySelection(c, overrides.select);
  if (overrides.light.any() && !overridesMakeLight) {
    const std::vector<size_t> used = usedLightIndices(c);
    if (used.size() != 1)
      throw Error("the light overrides (the setup file's 'light', --light-* flags) change one light, but " +
                  std::to_string(used.size()) + " are in use (" + candidateList(c) +
                  "): pick the one with --light NAME|INDEX, or add lights with the setup file's 'lights'");
    LightCandidate& t = c[used[0]];
    t.light = applyLightOverrides(&t.light, overrides.light);
    t.source += " with overrides" + from;
  }
  return c;
}

std::vector<Light> usedLights(const std::vector<LightCandidate>& candidates) {
  std::vector<Light> used;
  for (const LightCandidate& c : candidates)
    if (c.used) used.push_back(c.light);
  return used;
}

std::vector<size_t> usedLightIndices(const std::vector<LightCandidate>& candidates) {
  std::vector<size_t> used;
  for (size_t i = 0; i < candidates.size(); ++i)
    if (candidates[i].used) used.push_back(i);
  return used;
}

std::string lightList(const std::vector<LightCandidate>& candidates, const std::vector<size_t>& indices) {
  std::string s;
  for (size_t i : indices) s += (s.empty() ? "" : ", ") + std::to_string(i) + " '" + candidates[i].light.name + "'";
  return s;
}

const Light& ResolvedSetup::onlyLight() const {
  if (lights.size() != 1) throw Error("this caller takes one light, the setup has " + std::to_string(lights.size()));
  return lights[0];
}

ResolvedSetup resolveSetup(const Scene& scene, const SetupOverrides& overrides) {
  ResolvedSetup r;
  r.camera = resolveCamera(scene, overrides.camera, &r.cameraSource);
  r.lightCandidates = resolveLights(scene, overrides);
  r.lights = usedLights(r.lightCandidates);
  if (!overrides.source.empty() && overrides.camera.any()) r.cameraSource += " (" + overrides.source + ")";
  return r;
}

std::string resolveScenePath(const std::string& pathOrFolder) {
  std::error_code ec;
  const fs::path p(pathOrFolder);
  if (!fs::exists(p, ec)) throw InputError(pathOrFolder, "no such file or folder");
  if (!fs::is_directory(p, ec)) return pathOrFolder;
  auto candidates = [&](const fs::path& dir) {
    std::vector<std::string> found;
    for (const auto& e : fs::directory_iterator(dir, ec)) {
      std::string ext = e.path().extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
      if ((ext == ".gltf" || ext == ".glb") && e.is_regular_file(ec)) found.push_back(e.path().string());
    }
    std::sort(found.begin(), found.end());
    return found;
  };
  std::vector<std::string> found = candidates(p);
  if (found.empty() && fs::is_directory(p / "gltf", ec)) found = candidates(p / "gltf");
  if (found.size() == 1) return found[0];
  if (found.empty())
    throw InputError(pathOrFolder, "the folder holds no .gltf or .glb file (nor does a gltf/ subfolder)");
  std::string names;
  for (const auto& f : found) names += (names.empty() ? "" : ", ") + fs::path(f).filename().string();
  throw InputError(pathOrFolder, "the folder holds " + std::to_string(found.size()) + " scene files (" + names +
                                     "): name the one to load");
}

}  // namespace rsmref
