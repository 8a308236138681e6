#pragma once
// Camera and light from outside the glTF: a setup file (JSON, docs/setup-file.md) and command-line overrides.
// Precedence, field by field: command-line flags > setup file > the glTF's first camera > a fitted camera (no camera
// anywhere). Lights: every glTF light and the setup file's 'lights', or those --light selects; no light anywhere is
// an error.
#include <optional>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "common/scene/scene.h"

namespace rsmref {

struct CameraOverrides {
  std::optional<glm::vec3> eye, target, up;
  std::optional<float> yfovDegrees;
  std::optional<int> width, height;
  std::optional<float> znear, zfar;
  bool any() const { return eye || target || up || yfovDegrees || width || height || znear || zfar; }
};

struct LightOverrides {
  std::optional<LightType> type;
  std::optional<glm::vec3> position;
  std::optional<glm::vec3> direction;  // the direction the light travels (world)
  std::optional<glm::vec3> target;     // alternative to direction: direction = normalize(target - position)
  std::optional<float> innerConeDegrees, outerConeDegrees;
  std::optional<float> intensity;  // W/sr (spot, point) or W/m² (directional)
  std::optional<glm::vec3> color;
  std::optional<float> orthoHalfExtent;
  std::optional<std::string> name;
  bool any() const {
    return type || position || direction || target || innerConeDegrees || outerConeDegrees || intensity || color ||
           orthoHalfExtent || name;
  }
};

struct SetupOverrides {
  CameraOverrides camera;
  // Changes to one light: the only one in use, or the glTF has none and this makes light 0.
  LightOverrides light;
  std::vector<LightOverrides> lights;  // the setup file's 'lights': further lights, after the glTF's
  std::vector<std::string> select;     // --light NAME|INDEX, repeatable: use only these (empty: every light)
  std::string source;                  // where these came from, for messages ("setup.json", "command line")
};

// Reads a setup file. Unknown keys, wrong types and non-finite numbers are InputErrors naming the field.
SetupOverrides parseSetupFile(const std::string& path);
// The same from JSON text; fileName is used in messages.
SetupOverrides parseSetupJson(const std::string& text, const std::string& fileName);

// Field-wise: every field set in top wins over base; top's lights are appended, top's selection replaces base's.
SetupOverrides mergeOverrides(const SetupOverrides& base, const SetupOverrides& top);

// Every light the command was given, whether it is used and why not.
struct LightCandidate {
  Light light;
  std::string source;  // "glTF light 'key'", "setup file lights[0]", plus " with overrides (command line)"
  bool used = true;
  std::string whyNot;  // when not used: "not selected by --light"
};

// The lights, in index order (the index --light takes): the glTF's, then the setup file's 'lights' (a light made by
// 'light' when the glTF has none is light 0). The single-light overrides change the one light in use and are an
// error when several are. Throws Error when there is no light anywhere (the message says how to give one), when a
// --light names none or several lights, or when a light's values are inconsistent.
std::vector<LightCandidate> resolveLights(const Scene& scene, const SetupOverrides& overrides);
std::vector<Light> usedLights(const std::vector<LightCandidate>& candidates);
// The indices (as --light and `rsmref info` give them, channels::perLight's i) of the candidates in use, in order.
std::vector<size_t> usedLightIndices(const std::vector<LightCandidate>& candidates);
// "0 'key', 1 'fill'": those candidates as --light names them, for messages.
std::string lightList(const std::vector<LightCandidate>& candidates, const std::vector<size_t>& indices);

struct ResolvedSetup {
  Camera camera;
  std::vector<LightCandidate> lightCandidates;
  std::vector<Light> lights;  // the used candidates, in index order; never empty
  std::string cameraSource;   // "glTF camera 'x'", "fitted to the scene bounds", plus " + setup file" etc.
  // lights[0] where there is exactly one light (tests, benchmarks); throws Error otherwise.
  const Light& onlyLight() const;
};

// The camera and lights the commands use (resolveCamera, resolveLights).
ResolvedSetup resolveSetup(const Scene& scene, const SetupOverrides& overrides);
// Just the camera (never throws for a missing light).
Camera resolveCamera(const Scene& scene, const CameraOverrides& overrides, std::string* source = nullptr);
// base changed by the overrides, or (base null) a new light from them alone: then 'type' and 'intensity' are
// required, a spot or point light needs a 'position', a spot or directional light a 'direction' or 'target'.
Light applyLightOverrides(const Light* base, const LightOverrides& overrides);

// A camera that sees the whole scene: from the bounds' centre it backs off along +Z (and up by a quarter of the
// distance) until the bounding sphere fits the vertical field of view (40°), looking at the centre, +Y up.
Camera fitCamera(const Bounds3& bounds, int width = 512, int height = 512);

// A scene file, or a folder holding exactly one .gltf/.glb, or a folder whose gltf/ subfolder holds exactly one.
// Throws InputError naming the path and what was found.
std::string resolveScenePath(const std::string& pathOrFolder);

}  // namespace rsmref
