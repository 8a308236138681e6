#include "reference/gather/traced_direct.h"

#include <cmath>

#include <glm/geometric.hpp>

#include "common/core/parallel.h"
#include "common/raster/direct.h"

namespace rsmref {

glm::vec3 tracedDirectIrradiance(const EmbreeScene& scene, const Light& light, const glm::vec3& p, const glm::vec3& n,
                                 const glm::vec3& rayEnd) {
  const glm::vec3 e = unshadowedDirectIrradiance(light, p, n);
  if (!(e.x > 0.0f || e.y > 0.0f || e.z > 0.0f)) return glm::vec3(0.0f);
  if (light.type == LightType::Directional) {
    // Past the scene's bounds from anywhere inside them: twice the diagonal.
    const glm::vec3 toward = -glm::normalize(light.direction);
    return scene.occluded(rayEnd, toward, 2.0f * scene.sceneScale() + glm::length(rayEnd - p)) ? glm::vec3(0.0f) : e;
  }
  // The segment ends at the light (tfar = 1 of the direction to it): a light on a surface is not shadowed by it.
  return scene.occluded(rayEnd, light.position - rayEnd, 1.0f) ? glm::vec3(0.0f) : e;
}

std::vector<glm::vec3> tracedDirectIrradiance(const EmbreeScene& scene, const GBuffer& gbuffer, const Light& light,
                                              float rayEpsilon) {
  std::vector<glm::vec3> e(gbuffer.pixelCount(), glm::vec3(0.0f));
  const ViewerSide camera = ViewerSide::ofView(gbuffer.cameraFromWorld, gbuffer.clipFromCamera);
  parallelForChunks(static_cast<int64_t>(e.size()), 256, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {
      if (!gbuffer.valid[i]) continue;
      const glm::vec3 &p = gbuffer.pWorld[i], &n = gbuffer.nWorld[i];
      e[i] = tracedDirectIrradiance(scene, light, p, n, liftedRayEnd(scene, p, n, rayEpsilon, camera));
    }
  });
  return e;
}

}  // namespace rsmref
