#include "common/raster/surface_lanes.h"

#include <emmintrin.h>

namespace rsmref {
namespace {

// b.x·a0 + b.y·a1 + b.z·a2 in the order glm evaluates it: (b.x·a0 + b.y·a1) + b.z·a2, per lane.
inline __m128 blend3(const __m128 b[3], const __m128 a[3]) {
  return _mm_add_ps(_mm_add_ps(_mm_mul_ps(b[0], a[0]), _mm_mul_ps(b[1], a[1])), _mm_mul_ps(b[2], a[2]));
}

// Component c of an attribute at the three vertices (out[0..2]) of the one triangle the four lanes share (most
// pixels lie in triangles larger than four pixels), each value loaded once and broadcast.
template <class V>
inline void sharedCorners(const V* values, const uint32_t (*idx)[3], int c, __m128 out[3]) {
  for (int v = 0; v < 3; ++v) out[v] = _mm_set1_ps(values[idx[0][v]][c]);
}

// The corners of all three components of a vec3 attribute (out[c][v]) of four different triangles: each lane's
// vertex loaded whole (8 + 4 bytes, never past the element) and the four transposed, instead of twelve scalar
// loads and inserts per vertex. The same floats in the same lanes.
inline void corners3(const glm::vec3* values, const uint32_t (*idx)[3], __m128 out[3][3]) {
  for (int v = 0; v < 3; ++v) {
    __m128 l[4];
    for (int k = 0; k < 4; ++k) {
      const float* e = &values[idx[k][v]].x;
      l[k] = _mm_movelh_ps(_mm_castpd_ps(_mm_load_sd(reinterpret_cast<const double*>(e))), _mm_load_ss(e + 2));
    }
    _MM_TRANSPOSE4_PS(l[0], l[1], l[2], l[3]);
    out[0][v] = l[0];
    out[1][v] = l[1];
    out[2][v] = l[2];
  }
}

// The same for a vec2 attribute (out[c][v]): each lane's vertex one 8-byte load.
inline void corners2(const glm::vec2* values, const uint32_t (*idx)[3], __m128 out[2][3]) {
  for (int v = 0; v < 3; ++v) {
    __m128 l[4];
    for (int k = 0; k < 4; ++k)
      l[k] = _mm_castpd_ps(_mm_load_sd(reinterpret_cast<const double*>(&values[idx[k][v]].x)));
    const __m128 lo = _mm_unpacklo_ps(l[0], l[1]), hi = _mm_unpacklo_ps(l[2], l[3]);  // (u0 u1 v0 v1), (u2 u3 v2 v3)
    out[0][v] = _mm_movelh_ps(lo, hi);
    out[1][v] = _mm_movehl_ps(hi, lo);
  }
}

// Four surface points (pixels ks[0..3]), all with shading normals; lanes whose normal has no usable length take the
// plain definition (its geometric-normal fallback).
void interpolateFour(const Scene& scene, const uint32_t* triangle, const glm::vec3* barycentric, const int ks[4],
                     RowSurfaces& out) {
  uint32_t idx[4][3];
  __m128 b[3];
  for (int l = 0; l < 4; ++l) {
    const uint32_t* t = &scene.indices[static_cast<size_t>(triangle[ks[l]]) * 3];
    idx[l][0] = t[0];
    idx[l][1] = t[1];
    idx[l][2] = t[2];
  }
  const uint32_t t0 = triangle[ks[0]];
  const bool shared = triangle[ks[1]] == t0 && triangle[ks[2]] == t0 && triangle[ks[3]] == t0;
  if (ks[3] == ks[0] + 3) {  // four consecutive pixels (no empty one between): their 48 bytes, transposed
    const float* f = &barycentric[ks[0]].x;
    const __m128 m0 = _mm_loadu_ps(f), m1 = _mm_loadu_ps(f + 4),
                 m2 = _mm_loadu_ps(f + 8);                              // x0y0z0x1 y1z1x2y2 z2x3y3z3
    const __m128 t1 = _mm_shuffle_ps(m1, m2, _MM_SHUFFLE(2, 1, 3, 2));  // x2 y2 x3 y3
    const __m128 t2 = _mm_shuffle_ps(m0, m1, _MM_SHUFFLE(1, 0, 2, 1));  // y0 z0 y1 z1
    b[0] = _mm_shuffle_ps(m0, t1, _MM_SHUFFLE(2, 0, 3, 0));
    b[1] = _mm_shuffle_ps(t2, t1, _MM_SHUFFLE(3, 1, 2, 0));
    b[2] = _mm_shuffle_ps(t2, m2, _MM_SHUFFLE(3, 0, 3, 1));
  } else {
    for (int i = 0; i < 3; ++i)
      b[i] = _mm_setr_ps(barycentric[ks[0]][i], barycentric[ks[1]][i], barycentric[ks[2]][i], barycentric[ks[3]][i]);
  }
  __m128 p[3], n[3], uv[2];
  __m128 a[3];
  if (shared) {
    for (int c = 0; c < 3; ++c) {
      sharedCorners(scene.positions.data(), idx, c, a);
      p[c] = blend3(b, a);
      sharedCorners(scene.normals.data(), idx, c, a);
      n[c] = blend3(b, a);
    }
  } else {
    __m128 v3[3][3];
    corners3(scene.positions.data(), idx, v3);
    for (int c = 0; c < 3; ++c) p[c] = blend3(b, v3[c]);
    corners3(scene.normals.data(), idx, v3);
    for (int c = 0; c < 3; ++c) n[c] = blend3(b, v3[c]);
  }
  const bool textured = !scene.texcoords.empty();
  if (!textured) {
    uv[0] = uv[1] = _mm_setzero_ps();
  } else if (shared) {
    for (int c = 0; c < 2; ++c) {
      sharedCorners(scene.texcoords.data(), idx, c, a);
      uv[c] = blend3(b, a);
    }
  } else {
    __m128 v2[2][3];
    corners2(scene.texcoords.data(), idx, v2);
    for (int c = 0; c < 2; ++c) uv[c] = blend3(b, v2[c]);
  }
  // glm::length: sqrt((x·x + y·y) + z·z); the normal n / len where len > 0 (false for NaN).
  const __m128 len =
      _mm_sqrt_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(n[0], n[0]), _mm_mul_ps(n[1], n[1])), _mm_mul_ps(n[2], n[2])));
  const int usable = _mm_movemask_ps(_mm_cmpgt_ps(len, _mm_setzero_ps()));
  alignas(16) float P[3][4], Nn[3][4], UV[2][4];
  for (int c = 0; c < 3; ++c) {
    _mm_store_ps(P[c], p[c]);
    _mm_store_ps(Nn[c], _mm_div_ps(n[c], len));
  }
  for (int c = 0; c < 2; ++c) _mm_store_ps(UV[c], uv[c]);
  for (int l = 0; l < 4; ++l) {
    const int k = ks[l];
    if (!(usable & (1 << l))) {
      out.set(k, interpolateSurfaceInline(scene, triangle[k], barycentric[k]));
      continue;
    }
    SurfacePoint sp;
    sp.pWorld = glm::vec3(P[0][l], P[1][l], P[2][l]);
    sp.nWorld = glm::vec3(Nn[0][l], Nn[1][l], Nn[2][l]);
    sp.uv = glm::vec2(UV[0][l], UV[1][l]);
    out.set(k, sp);
  }
}

}  // namespace

void interpolateSurfaceRow(const Scene& scene, const uint32_t* triangle, const glm::vec3* barycentric, int count,
                           RowSurfaces& out) {
  int ks[kMaxRowPixels], surfaces = 0;
  for (int k = 0; k < count; ++k)
    if (triangle[k] != kNoTriangle) ks[surfaces++] = k;
  int j = 0;
  if (!scene.normals.empty())  // without shading normals every point takes the geometric one: the plain path
    for (; j + 4 <= surfaces; j += 4) interpolateFour(scene, triangle, barycentric, ks + j, out);
  for (; j < surfaces; ++j) out.set(ks[j], interpolateSurfaceInline(scene, triangle[ks[j]], barycentric[ks[j]]));
}

}  // namespace rsmref
