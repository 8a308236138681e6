#pragma once
// Camera and light from outside the glTF: a setup file (JSON, docs/setup-file.md) and command-line overrides.
// Precedence, field by field: command-line flags > setup file > the glTF's first camera/light > a fitted camera
// (no camera anywhere) / an error (no light anywhere).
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
  std::optional<float> intensity;  // W/sr (spot) or W/m² (directional)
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
  LightOverrides light;
  std::string source;  // where these came from, for messages ("setup.json", "command line")
};

// Reads a setup file. Unknown keys, wrong types and non-finite numbers are InputErrors naming the field.
SetupOverrides parseSetupFile(const std::string& path);
// The same from JSON text; fileName is used in messages.
SetupOverrides parseSetupJson(const std::string& text, const std::string& fileName);

// Field-wise: every field set in top wins over base.
SetupOverrides mergeOverrides(const SetupOverrides& base, const SetupOverrides& top);

struct ResolvedSetup {
  Camera camera;
  Light light;
  std::string cameraSource;  // "glTF camera 'x'", "fitted to the scene bounds", plus " + setup file" etc.
  std::string lightSource;
};

// The camera and light the commands use. Throws Error when there is no light anywhere (the message says how to
// give one) or when the overrides are inconsistent (a spot light with no position, up parallel to the view).
ResolvedSetup resolveSetup(const Scene& scene, const SetupOverrides& overrides);
// Just the camera (never throws for a missing light).
Camera resolveCamera(const Scene& scene, const CameraOverrides& overrides, std::string* source = nullptr);
Light resolveLight(const Scene& scene, const LightOverrides& overrides, std::string* source = nullptr);

// A camera that sees the whole scene: from the bounds' centre it backs off along +Z (and up by a quarter of the
// distance) until the bounding sphere fits the vertical field of view (40°), looking at the centre, +Y up.
Camera fitCamera(const Bounds3& bounds, int width = 512, int height = 512);

// A scene file, or a folder holding exactly one .gltf/.glb, or a folder whose gltf/ subfolder holds exactly one.
// Throws InputError naming the path and what was found.
std::string resolveScenePath(const std::string& pathOrFolder);

}  // namespace rsmref
