#pragma once
// The surface patch an RSM texel covers: the texel's four corner rays (through the corners of its NDC square,
// docs/conventions.md: texel (x, y) spans NDC [2x/W − 1, 2(x+1)/W − 1] × [1 − 2(y+1)/H, 1 − 2y/H], row 0 on top)
// cut by the tangent plane of its pixel light (x_p, n_p). Its area is the texel's A_p up to the curvature of
// the corner rays (rsm_render: A_p = Δω·d²/cos θ_p for a spot, the cross-section over cos θ_p for a
// directional light). The reference gather treats a pixel light close to a shading point as this patch
// (vpl_kernel.h, texelPatchGeometryTerm), where the point form of the kernel breaks down.
#include <cmath>

#include <glm/geometric.hpp>
#include <glm/mat4x4.hpp>
#include <glm/matrix.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

namespace rsmref {

struct TexelPatch {
  glm::dvec3 corner[4];  // counter-clockwise seen from the side n_p points to
  double area = 0.0;     // world units²
};

// Vector area of a planar polygon: ½ Σ v_i × v_{i+1}; its length is the area.
inline glm::dvec3 polygonVectorArea(const glm::dvec3* v, int count) {
  glm::dvec3 sum(0.0);
  for (int i = 0; i < count; ++i) sum += glm::cross(v[i], v[(i + 1) % count]);
  return 0.5 * sum;
}

// The light's ray through NDC point (u, v): from its point on the near plane toward its point on the far plane.
struct LightRay {
  glm::dvec3 origin, toFar;
};
inline LightRay lightRayThroughNdc(const glm::dmat4& worldFromClip, double u, double v) {
  const glm::dvec4 nearH = worldFromClip * glm::dvec4(u, v, -1.0, 1.0),
                   farH = worldFromClip * glm::dvec4(u, v, 1.0, 1.0);
  const glm::dvec3 origin = glm::dvec3(nearH) / nearH.w;
  return {origin, glm::dvec3(farH) / farH.w - origin};
}

// Where the ray meets the plane through p with unit normal n; false when it runs (nearly) parallel to the plane
// or the plane is behind its origin.
inline bool lightRayOnPlane(const LightRay& ray, const glm::dvec3& p, const glm::dvec3& n, glm::dvec3& out) {
  const double along = glm::dot(n, ray.toFar);
  if (!(std::abs(along) > 1e-12 * glm::length(ray.toFar))) return false;
  const double t = glm::dot(n, p - ray.origin) / along;
  if (!(t > 0.0) || !std::isfinite(t)) return false;
  out = ray.origin + t * ray.toFar;
  return true;
}

// The footprint of texel (x, y) of a width × height RSM whose light has worldFromClip =
// (clipFromLight · lightFromWorld)⁻¹, on the plane through p with unit normal n. False when a corner ray
// misses the plane (parallel, or the plane behind the light): the texel then has no finite footprint.
inline bool texelFootprint(const glm::dmat4& worldFromClip, int x, int y, int width, int height, const glm::dvec3& p,
                           const glm::dvec3& n, TexelPatch& out) {
  const int cornerX[4] = {x, x + 1, x + 1, x}, cornerY[4] = {y + 1, y + 1, y, y};  // bottom-left first
  for (int k = 0; k < 4; ++k) {
    const double u = 2.0 * cornerX[k] / width - 1.0, v = 1.0 - 2.0 * cornerY[k] / height;
    if (!lightRayOnPlane(lightRayThroughNdc(worldFromClip, u, v), p, n, out.corner[k])) return false;
  }
  const glm::dvec3 vectorArea = polygonVectorArea(out.corner, 4);
  out.area = glm::length(vectorArea);
  if (glm::dot(vectorArea, n) < 0.0) std::swap(out.corner[1], out.corner[3]);  // counter-clockwise about n
  return out.area > 0.0 && std::isfinite(out.area);
}

}  // namespace rsmref
