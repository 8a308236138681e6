#include "common/raster/shadow_density.h"

#include <cmath>
#include <string>

#include <glm/vec4.hpp>

#include "common/core/error.h"

namespace rsmref {
void checkShadowKernel(int kernelSize) {
  if (kernelSize < 1 || kernelSize > kMaxShadowKernel)
    throw Error("shadow kernel " + std::to_string(kernelSize) + " is outside 1.." + std::to_string(kMaxShadowKernel));
}

bool projectForShadow(const Rsm& rsm, const glm::vec3& pWorld, ShadowProjection& p) {
  const glm::vec4 pLight = rsm.view.lightFromWorld * glm::vec4(pWorld, 1.0f);
  const glm::vec4 clip = rsm.view.clipFromLight * pLight;
  if (!(clip.w > 0.0f)) return false;  // behind a spot light: outside the RSM
  p.pointDepth = -pLight.z;
  p.u = (clip.x / clip.w * 0.5f + 0.5f) * static_cast<float>(rsm.width);
  p.v = (0.5f - clip.y / clip.w * 0.5f) * static_cast<float>(rsm.height);
  return std::isfinite(p.u) && std::isfinite(p.v);
}

float shadowDensity(const Rsm& rsm, const glm::vec3& pWorld, int kernelSize, float zBias) {
  checkShadowKernel(kernelSize);
  ShadowProjection p;
  if (!projectForShadow(rsm, pWorld, p)) return 1.0f;
  return shadowDensityFrom(rsm, p, kernelSize, [&](size_t t, float pointDepth) {
    return !rsm.valid[t] || rsm.depth[t] + zBias >= pointDepth;  // line 6, as the text says (shadow_density.h)
  });
}

}  // namespace rsmref
