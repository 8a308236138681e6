#include "reference/gather/patch_terms.h"

#include <immintrin.h>

#include "common/core/cpu.h"
#include "common/core/vpl_kernel.h"
#include "reference/gather/term_rows.h"

namespace rsmref {

namespace {

void patchTermsScalar(const SetPointsSoa& s, const uint32_t* index, size_t n, const PatchLight& light, float* out) {
  for (size_t k = 0; k < n; ++k) {
    const uint32_t i = index[k];
    out[k] = texelPatchGeometryTermOf<float>(glm::vec3(s.px[i], s.py[i], s.pz[i]), glm::vec3(s.nx[i], s.ny[i], s.nz[i]),
                                             light.n, light.corners, light.count, light.area);
  }
}

// Eight lanes of a vec3, and glm's operations on them in glm's order (dot: (x·x' + y·y') + z·z'; cross as
// glm::cross), so that each lane rounds as the scalar term does (-ffp-contract=off: no FMA).
struct Vec8 {
  __m256 x, y, z;
};

#define RSMREF_AVX2 __attribute__((target("avx2"), always_inline)) inline

RSMREF_AVX2 Vec8 broadcast(const glm::vec3& v) {
  return {_mm256_set1_ps(v.x), _mm256_set1_ps(v.y), _mm256_set1_ps(v.z)};
}
RSMREF_AVX2 Vec8 sub(const Vec8& a, const Vec8& b) {
  return {_mm256_sub_ps(a.x, b.x), _mm256_sub_ps(a.y, b.y), _mm256_sub_ps(a.z, b.z)};
}
RSMREF_AVX2 __m256 dot(const Vec8& a, const Vec8& b) {
  return _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(a.x, b.x), _mm256_mul_ps(a.y, b.y)), _mm256_mul_ps(a.z, b.z));
}
RSMREF_AVX2 Vec8 cross(const Vec8& a, const Vec8& b) {
  return {_mm256_sub_ps(_mm256_mul_ps(a.y, b.z), _mm256_mul_ps(b.y, a.z)),
          _mm256_sub_ps(_mm256_mul_ps(a.z, b.x), _mm256_mul_ps(b.z, a.x)),
          _mm256_sub_ps(_mm256_mul_ps(a.x, b.y), _mm256_mul_ps(b.x, a.y))};
}
// where ? b : a
RSMREF_AVX2 Vec8 select(const Vec8& a, const Vec8& b, __m256 where) {
  return {_mm256_blendv_ps(a.x, b.x, where), _mm256_blendv_ps(a.y, b.y, where), _mm256_blendv_ps(a.z, b.z, where)};
}

// contourAngle(float y, float x), lane by lane: t = min/max is the scalar's steep ? |x|/y : y/|x| (the same
// operands), one division instead of a branch.
RSMREF_AVX2 __m256 contourAngle8(__m256 y, __m256 x) {
  const __m256 ax = _mm256_andnot_ps(_mm256_set1_ps(-0.0f), x);
  const __m256 steep = _mm256_cmp_ps(y, ax, _CMP_GT_OQ);
  const __m256 t = _mm256_div_ps(_mm256_min_ps(ax, y), _mm256_max_ps(ax, y));
  const __m256 t2 = _mm256_mul_ps(t, t);
  __m256 poly = _mm256_set1_ps(kContourAngleCoefficients[0]);
  for (int c = 1; c < kContourAngleTerms; ++c)
    poly = _mm256_add_ps(_mm256_mul_ps(poly, t2), _mm256_set1_ps(kContourAngleCoefficients[c]));
  __m256 a = _mm256_mul_ps(poly, t);
  a = _mm256_blendv_ps(a, _mm256_sub_ps(_mm256_set1_ps(0.5f * kPi), a), steep);
  return _mm256_blendv_ps(a, _mm256_sub_ps(_mm256_set1_ps(kPi), a), _mm256_cmp_ps(x, _mm256_setzero_ps(), _CMP_LT_OQ));
}

// The contour sum Σ γ · n·(a × b) / |a × b| over the edges (rel[k], rel[k + 1 mod m]); edges with |a × b| = 0 add
// nothing (the scalar skips them; here they add +0).
RSMREF_AVX2 __m256 contourSum8(const Vec8* rel, int m, const Vec8& nShade) {
  __m256 sum = _mm256_setzero_ps();
  for (int k = 0; k < m; ++k) {
    const Vec8 &a = rel[k], &b = rel[k + 1 == m ? 0 : k + 1];
    const Vec8 c = cross(a, b);
    const __m256 len = _mm256_sqrt_ps(dot(c, c));
    const __m256 term = _mm256_mul_ps(contourAngle8(len, dot(a, b)), _mm256_div_ps(dot(nShade, c), len));
    sum = _mm256_add_ps(sum, _mm256_and_ps(_mm256_cmp_ps(len, _mm256_setzero_ps(), _CMP_GT_OQ), term));
  }
  return sum;
}

// texelPatchGeometryTermOf<float> at eight points (count in [3, 8], area > 0).
RSMREF_AVX2 __m256 patchTerm8(const Vec8& pShade, const Vec8& nShade, const PatchLight& light) {
  const int count = light.count;
  const Vec8 origin = pShade, x = sub(pShade, origin), nLight = broadcast(light.n);
  Vec8 local[8];
  for (int i = 0; i < count; ++i) local[i] = sub(broadcast(light.corners[i]), origin);
  const __m256 zero = _mm256_setzero_ps();
  __m256 active = _mm256_cmp_ps(dot(nLight, sub(x, local[0])), zero, _CMP_GT_OQ);
  active = _mm256_and_ps(
      active, _mm256_cmp_ps(dot(nShade, nLight), _mm256_set1_ps(static_cast<float>(kPatchParallelCos)), _CMP_NGT_UQ));
  if (_mm256_movemask_ps(active) == 0) return zero;
  __m256 h[8], above[8];
  __m256 clipped = zero;  // lanes with a corner below x's horizon
  for (int i = 0; i < count; ++i) {
    h[i] = dot(nShade, sub(local[i], x));
    above[i] = _mm256_cmp_ps(h[i], zero, _CMP_GE_OQ);
    clipped = _mm256_or_ps(clipped, _mm256_andnot_ps(above[i], active));
  }
  __m256 sum;
  if (_mm256_movemask_ps(clipped) == 0) {
    // No active lane is clipped: the polygon is the corners (the slots' crossings all repeat the next corner).
    Vec8 rel[8];
    for (int i = 0; i < count; ++i) rel[i] = sub(local[i], x);
    sum = contourSum8(rel, count, nShade);
  } else {
    // Slot 2i: corner i where it is above; slot 2i + 1: the crossing of edge (i, i + 1) where it has one.
    Vec8 slot[16];
    __m256 kept[16];
    __m256i keptCount = _mm256_setzero_si256();
    for (int i = 0; i < count; ++i) {
      const int j = i + 1 == count ? 0 : i + 1;
      slot[2 * i] = local[i];
      kept[2 * i] = above[i];
      const __m256 t = _mm256_div_ps(h[i], _mm256_sub_ps(h[i], h[j]));
      const Vec8 edge = sub(local[j], local[i]);
      slot[2 * i + 1] = {_mm256_add_ps(local[i].x, _mm256_mul_ps(t, edge.x)),
                         _mm256_add_ps(local[i].y, _mm256_mul_ps(t, edge.y)),
                         _mm256_add_ps(local[i].z, _mm256_mul_ps(t, edge.z))};
      kept[2 * i + 1] = _mm256_xor_ps(above[i], above[j]);
      keptCount = _mm256_sub_epi32(keptCount, _mm256_castps_si256(kept[2 * i]));
      keptCount = _mm256_sub_epi32(keptCount, _mm256_castps_si256(kept[2 * i + 1]));
    }
    active = _mm256_and_ps(active, _mm256_castsi256_ps(_mm256_cmpgt_epi32(keptCount, _mm256_set1_epi32(2))));
    if (_mm256_movemask_ps(active) == 0) return zero;
    // A dropped slot takes the next kept slot's vertex (cyclically: the last ones the first kept one).
    const int slots = 2 * count;
    Vec8 next = slot[0];
    for (int k = slots - 1; k >= 0; --k) next = select(next, slot[k], kept[k]);
    Vec8 rel[16];
    for (int k = slots - 1; k >= 0; --k) {
      next = select(next, slot[k], kept[k]);
      rel[k] = sub(next, x);
    }
    sum = contourSum8(rel, slots, nShade);
  }
  const __m256 value = _mm256_div_ps(_mm256_andnot_ps(_mm256_set1_ps(-0.0f), _mm256_mul_ps(_mm256_set1_ps(0.5f), sum)),
                                     _mm256_set1_ps(kPi * light.area));
  return _mm256_and_ps(active, value);
}

__attribute__((target("avx2"))) void patchTermsAvx2(const SetPointsSoa& s, const uint32_t* index, size_t n,
                                                    const PatchLight& light, float* out) {
  size_t k = 0;
  for (; k + 8 <= n; k += 8) {
    const __m256i i = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(index + k));
    const Vec8 p{_mm256_i32gather_ps(s.px.data(), i, 4), _mm256_i32gather_ps(s.py.data(), i, 4),
                 _mm256_i32gather_ps(s.pz.data(), i, 4)};
    const Vec8 nrm{_mm256_i32gather_ps(s.nx.data(), i, 4), _mm256_i32gather_ps(s.ny.data(), i, 4),
                   _mm256_i32gather_ps(s.nz.data(), i, 4)};
    _mm256_storeu_ps(out + k, patchTerm8(p, nrm, light));
  }
  if (k < n) {
    // The last few points as a full group, the missing lanes repeating the last point.
    alignas(32) uint32_t last[8];
    for (size_t l = 0; l < 8; ++l) last[l] = index[k + l < n ? k + l : n - 1];
    alignas(32) float value[8];
    patchTermsAvx2(s, last, 8, light, value);
    for (size_t l = 0; k + l < n; ++l) out[k + l] = value[l];
  }
}

}  // namespace

void patchTermsFloat(const SetPointsSoa& points, const uint32_t* index, size_t n, const PatchLight& light, float* out,
                     bool allowAvx2) {
  // What the scalar term returns 0 for before its clipping, for every point, and any polygon it does not take.
  const bool simple = light.area > 0.0f && light.count >= 3 && light.count <= 8;
  if (allowAvx2 && simple && cpuHasAvx2())
    patchTermsAvx2(points, index, n, light, out);
  else
    patchTermsScalar(points, index, n, light, out);
}

}  // namespace rsmref
