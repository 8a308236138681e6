#include "common/raster/light_rsms.h"

#include "common/core/error.h"
#include "common/core/image.h"
#include "common/core/parallel.h"
#include "common/raster/cube_faces.h"
#include "common/raster/direct.h"
#include "common/raster/shadow_density.h"

namespace rsmref {

std::vector<LightRsms> renderLightRsms(const Scene& scene, const std::vector<Light>& lights,
                                       const RsmOptions& options) {
  std::vector<LightRsms> out;
  out.reserve(lights.size());
  for (const Light& l : lights) out.push_back({l, renderLightRsms(scene, l, options)});
  return out;
}

size_t rsmCountOf(const std::vector<Light>& lights) {
  size_t n = 0;
  for (const Light& l : lights) n += static_cast<size_t>(rsmCountOf(l));
  return n;
}

const Rsm& rsmFor(const LightRsms& light, const glm::vec3& pWorld) {
  if (light.rsms.size() == 1) return light.rsms[0];
  if (light.rsms.size() != kCubeFaceCount) throw Error("light '" + light.light.name + "' has no RSM");
  return light.rsms[static_cast<size_t>(cubeFaceOf(pWorld - light.light.position))];
}

std::vector<float> shadowDensityOf(const GBuffer& g, const LightRsms& light, int kernelSize, float zBias, bool fp16) {
  checkShadowKernel(kernelSize);
  std::vector<float> density(g.pixelCount(), 0.0f);
  parallelForChunks(static_cast<int64_t>(density.size()), 4096, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i)
      if (g.valid[i])
        density[i] = quantizeHalfIf(fp16, shadowDensity(rsmFor(light, g.pWorld[i]), g.pWorld[i], kernelSize, zBias));
  });
  return density;
}

std::vector<std::vector<glm::vec3>> directIrradiancePerLight(const GBuffer& g, const std::vector<LightRsms>& lights,
                                                             int kernelSize, float zBias, bool fp16) {
  std::vector<std::vector<glm::vec3>> layers;
  layers.reserve(lights.size());
  for (size_t l = 0; l < lights.size(); ++l)
    layers.push_back(
        l == 0 ? directIrradiance(g, lights[l].light)
               : directIrradiance(g, lights[l].light, shadowDensityOf(g, lights[l], kernelSize, zBias, fp16)));
  return layers;
}

std::vector<glm::vec3> sumLayers(const std::vector<std::vector<glm::vec3>>& layers) {
  if (layers.empty()) return {};
  std::vector<glm::vec3> sum = layers[0];
  for (size_t l = 1; l < layers.size(); ++l)
    for (size_t i = 0; i < sum.size() && i < layers[l].size(); ++i) sum[i] += layers[l][i];
  return sum;
}

}  // namespace rsmref
