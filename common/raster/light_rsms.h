#pragma once
// Several lights (thesis 3.1: one RSM per shadow-casting light, as engines render them): each light's RSMs,
// Algorithm 4 per light and the direct light summed over the lights.
//
// A spot or directional light has one RSM; a point light six, its cube's faces (cube_faces.h). A shading point
// is looked up in the one face its direction from the light falls in (cubeFaceOf), for Algorithm 4 as for any
// port (docs/port-contract.md).
#include <vector>

#include <glm/vec3.hpp>

#include "common/raster/gbuffer.h"
#include "common/raster/rsm.h"
#include "common/raster/rsm_render.h"
#include "common/scene/scene.h"

namespace rsmref {

struct LightRsms {
  Light light;
  std::vector<Rsm> rsms;  // rsmCountOf(light): one, or the six cube faces in face order
};

// Every light's RSMs, in the order of lights.
std::vector<LightRsms> renderLightRsms(const Scene& scene, const std::vector<Light>& lights, const RsmOptions& options);
// Σ over lights of their RSM count.
size_t rsmCountOf(const std::vector<Light>& lights);

// The RSM a world point is looked up in: the light's only one, or the cube face its direction falls in.
const Rsm& rsmFor(const LightRsms& light, const glm::vec3& pWorld);

// Algorithm 4 (shadow_density.h) of one light at every G-buffer pixel, from the G-buffer's stored positions
// (0 where there is no surface), each value rounded to half where fp16 is set, as the G-buffer stores its own.
std::vector<float> shadowDensityOf(const GBuffer& gbuffer, const LightRsms& light, int kernelSize, float zBias,
                                   bool fp16);

// E_dir of each light (direct.h), W/m²: the first light with the G-buffer's own shadow density (so that one light
// gives the bits it always gave), every further light with shadowDensityOf.
std::vector<std::vector<glm::vec3>> directIrradiancePerLight(const GBuffer& gbuffer,
                                                             const std::vector<LightRsms>& lights, int kernelSize,
                                                             float zBias, bool fp16);
// Per pixel the sum over the layers, in layer order (one layer: a copy).
std::vector<glm::vec3> sumLayers(const std::vector<std::vector<glm::vec3>>& layers);

}  // namespace rsmref
