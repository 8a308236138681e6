#include "common/scene/scene_json.h"

#include "common/scene/setup.h"

namespace rsmref {

nlohmann::json vec3ToJson(const glm::vec3& v) { return nlohmann::json::array({v.x, v.y, v.z}); }

nlohmann::json cameraToJson(const Camera& c) {
  return {{"eye", vec3ToJson(c.eye)}, {"target", vec3ToJson(c.target)},
          {"up", vec3ToJson(c.up)},   {"yfov", c.yfov},
          {"width", c.width},         {"height", c.height},
          {"znear", c.znear},         {"zfar", c.zfar}};
}

nlohmann::json lightToJson(const Light& l) {
  return {{"type", enumName(kLightTypeNames, l.type)},
          {"position", vec3ToJson(l.position)},
          {"direction", vec3ToJson(l.direction)},
          {"color", vec3ToJson(l.color)},
          {"intensity", l.intensity},
          {"innerConeAngle", l.innerConeAngle},
          {"outerConeAngle", l.outerConeAngle},
          {"orthoHalfExtent", l.orthoHalfExtent}};
}

void addLightParams(nlohmann::json& params, const std::vector<Light>& lights, const std::vector<size_t>& lightIndex) {
  if (lights.size() == 1) {
    params["light"] = lightToJson(lights[0]);
    return;
  }
  nlohmann::json list = nlohmann::json::array();
  for (size_t l = 0; l < lights.size(); ++l) {
    nlohmann::json j = {{"index", lightIndex.at(l)}, {"name", lights[l].name}};
    j.update(lightToJson(lights[l]));
    list.push_back(j);
  }
  params["lights"] = list;
}

void addLightParams(nlohmann::json& params, const std::vector<LightCandidate>& candidates) {
  addLightParams(params, usedLights(candidates), usedLightIndices(candidates));
}

}  // namespace rsmref
