#pragma once
// The near field's polygon term in float (texelPatchGeometryTermOf<float>, common/core/vpl_kernel.h) of one patch
// light at many shading points of a set. Where the CPU has AVX2, eight points at a time, bit for bit the scalar
// term: the same IEEE operations in the same order, Sutherland–Hodgman's clipped polygon kept in fixed slots (each
// vertex, then each edge's crossing) in which a dropped slot repeats the next kept one, so that its edges are
// exactly zero (u × u = 0) and the others are the compacted polygon's, in its order (adding +0 changes no sum);
// where no corner is below x's horizon, the corners alone (every crossing slot would repeat a corner).
#include <cstddef>
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

namespace rsmref {

// The shading points of one near field, as separate arrays padded to a multiple of eight by repeating the last.
struct NearPoints {
  std::vector<float> px, py, pz, nx, ny, nz;
  size_t count = 0;
  // The points p[index[k]], n[index[k]] for k < n.
  void assign(const glm::vec3* p, const glm::vec3* nrm, const uint32_t* index, size_t n);
};

// A patch light: a convex polygon of 3 to 8 corners on the plane with normal n, of area area (> 0).
struct PatchLight {
  const glm::vec3* corners = nullptr;
  int count = 0;
  glm::vec3 n{0.0f};
  float area = 0.0f;
};

// out[k] = texelPatchGeometryTermOf<float>(p_k, n_k, light.n, light.corners, light.count, light.area) for every
// point k of points. With AVX2 the points are first sorted by what the term does there (0 before its clipping;
// every corner above x's horizon; some below), and each kind is evaluated eight at a time by its own path, so that
// the full term is paid only where it is not 0. allowAvx2 = false: the scalar term even where the CPU has AVX2
// (for the tests: both give the same bits).
void patchTermsFloat(const NearPoints& points, const PatchLight& light, float* out, bool allowAvx2 = true);

}  // namespace rsmref
