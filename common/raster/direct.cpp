#include "common/raster/direct.h"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>

#include "common/core/error.h"
#include "common/core/parallel.h"
#include "common/core/vpl_kernel.h"
#include "common/raster/light_geometry.h"

namespace rsmref {

glm::vec3 unshadowedDirectIrradiance(const Light& light, const glm::vec3& pWorld, const glm::vec3& nWorld) {
  if (light.type == LightType::Directional)
    return light.intensity * light.color * std::max(0.0f, glm::dot(nWorld, -glm::normalize(light.direction)));
  const glm::vec3 toLight = light.position - pWorld;
  const float d2 = glm::dot(toLight, toLight);
  if (!(d2 > 0.0f)) return glm::vec3(0.0f);
  const glm::vec3 wLight = toLight / std::sqrt(d2);
  const float cosX = std::max(0.0f, glm::dot(nWorld, wLight));
  const float f =
      light.type == LightType::Point ? 1.0f : spotFalloff(light, glm::dot(glm::normalize(light.direction), -wLight));
  return light.intensity * light.color * (f * cosX / d2);
}

std::vector<glm::vec3> directIrradiance(const GBuffer& gbuffer, const Light& light) {
  return directIrradiance(gbuffer, light, gbuffer.shadowDensity);
}

std::vector<glm::vec3> directIrradiance(const GBuffer& gbuffer, const Light& light,
                                        const std::vector<float>& shadowDensity) {
  if (shadowDensity.size() != gbuffer.pixelCount()) throw Error("direct light: a shadow density per pixel is needed");
  std::vector<glm::vec3> e(gbuffer.pixelCount(), glm::vec3(0.0f));
  parallelForChunks(static_cast<int64_t>(e.size()), 4096, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {
      if (!gbuffer.valid[i]) continue;
      e[i] = unshadowedDirectIrradiance(light, gbuffer.pWorld[i], gbuffer.nWorld[i]) * (1.0f - shadowDensity[i]);
    }
  });
  return e;
}

std::vector<glm::vec3> directRadiance(const GBuffer& gbuffer, const std::vector<glm::vec3>& irradiance) {
  std::vector<glm::vec3> l(irradiance.size(), glm::vec3(0.0f));
  for (size_t i = 0; i < l.size() && i < gbuffer.pixelCount(); ++i)
    if (gbuffer.valid[i]) l[i] = gbuffer.albedo[i] * kInvPi * irradiance[i];
  return l;
}

}  // namespace rsmref
