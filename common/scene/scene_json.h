#pragma once
// The one JSON form of a camera and a light, as every output records them (EXR rsmref:params, golden manifests,
// validate's parameter check). Angles in radians, as in Scene; docs/setup-file.md describes the user-facing
// setup file, which uses degrees.
#include <vector>

#include <nlohmann/json.hpp>

#include "common/core/enum_names.h"
#include "common/scene/scene.h"

namespace rsmref {

// The one name table of the light type (setup files, manifests, --light-type, info and buffers output).
inline const EnumTable<LightType> kLightTypeNames = {
    {"spot", LightType::Spot}, {"directional", LightType::Directional}, {"point", LightType::Point}};

nlohmann::json vec3ToJson(const glm::vec3& v);
// {eye, target, up, yfov, width, height, znear, zfar}
nlohmann::json cameraToJson(const Camera& camera);
// {type, position, direction, color, intensity, innerConeAngle, outerConeAngle, orthoHalfExtent}
nlohmann::json lightToJson(const Light& light);

// The lights of a run as its parameters record them (EXR rsmref:params, hashes): one light as {"light": {...}}
// (lightToJson, exactly as before several lights were read), several as {"lights": [{"index": i, "name": ...,
// + lightToJson}, ...]} with i the light's index as --light takes it. Sets the key in params.
struct LightCandidate;
void addLightParams(nlohmann::json& params, const std::vector<LightCandidate>& candidates);
// The same for the lights in use, lightIndex[i] the index of lights[i] as --light takes it.
void addLightParams(nlohmann::json& params, const std::vector<Light>& lights, const std::vector<size_t>& lightIndex);

}  // namespace rsmref
