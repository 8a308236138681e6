#pragma once
// The direct light with ray-traced visibility (issue 30, "the exact frame"): what a path tracer's direct light
// is, next to the shadow-mapped E_dir of the thesis's pipeline (Algorithm 4, common/raster/direct.h) that the
// estimators use. For a surface point x (unit normal n) and one light,
//
//   E_dir_traced(x) = unshadowedDirectIrradiance(light, x, n) · V(x, light)
//
// with the cone falloff of docs/conventions.md (hard or soft) inside unshadowedDirectIrradiance, and V one
// Embree occlusion ray from x's ray end (ray_ends.h, the same end the gather's segments use) to the light's
// position (spot, point: a point light's six RSM faces share the one ray) or toward the light to the scene's
// edge (directional). Alpha-masked materials are honoured by the scene's occlusion filter.
#include <vector>

#include <glm/vec3.hpp>

#include "common/raster/gbuffer.h"
#include "common/scene/scene.h"
#include "reference/gather/embree_scene.h"
#include "reference/gather/ray_ends.h"

namespace rsmref {

// E_dir_traced at x whose ray end is rayEnd (W/m²); zero where the unshadowed light is.
glm::vec3 tracedDirectIrradiance(const EmbreeScene& scene, const Light& light, const glm::vec3& p, const glm::vec3& n,
                                 const glm::vec3& rayEnd);

// The same at every valid pixel of gbuffer (zero elsewhere), ray ends seen from the camera; the same bits for any
// thread count.
std::vector<glm::vec3> tracedDirectIrradiance(const EmbreeScene& scene, const GBuffer& gbuffer, const Light& light,
                                              float rayEpsilon);

}  // namespace rsmref
