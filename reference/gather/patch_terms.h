#pragma once
// The near field's polygon term in float (texelPatchGeometryTermOf<float>, common/core/vpl_kernel.h) of one patch
// light at many shading points of a set. Where the CPU has AVX2, eight points at a time, bit for bit the scalar
// term: the same IEEE operations in the same order, Sutherland–Hodgman's clipped polygon kept in fixed slots (each
// vertex, then each edge's crossing) in which a dropped slot repeats the next kept one, so that its edges are
// exactly zero (u × u = 0) and the others are the compacted polygon's, in its order (adding +0 changes no sum).
#include <cstddef>
#include <cstdint>

#include <glm/vec3.hpp>

namespace rsmref {

struct SetPointsSoa;

// A patch light: a convex polygon of 3 to 8 corners on the plane with normal n, of area area (> 0).
struct PatchLight {
  const glm::vec3* corners = nullptr;
  int count = 0;
  glm::vec3 n{0.0f};
  float area = 0.0f;
};

// out[k] = texelPatchGeometryTermOf<float>(p_i, n_i, light.n, light.corners, light.count, light.area) for the
// points i = index[k], k < n, of points. allowAvx2 = false: the scalar term even where the CPU has AVX2 (for the
// tests: both give the same bits).
void patchTermsFloat(const SetPointsSoa& points, const uint32_t* index, size_t n, const PatchLight& light, float* out,
                     bool allowAvx2 = true);

}  // namespace rsmref
