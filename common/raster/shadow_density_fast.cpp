#include "common/raster/shadow_density_fast.h"

#include "common/core/error.h"

#include <cmath>
#include <limits>

#include <emmintrin.h>

#include "common/core/parallel.h"

namespace rsmref {

int projectForShadow4(const Rsm& rsm, const glm::vec3* pWorld, ShadowProjection p[4]) {
  // glm's mat4 × vec4 is (m0·x + m1·y) + (m2·z + m3·w), and w = 1 makes m3·w = m3 exactly; then the same
  // divisions, scalings and tests as projectForShadow.
  const glm::mat4& a = rsm.view.lightFromWorld;
  const glm::mat4& b = rsm.view.clipFromLight;
  const __m128 zero = _mm_setzero_ps(), half = _mm_set1_ps(0.5f);
  const __m128 sign = _mm_set1_ps(-0.0f), infinity = _mm_set1_ps(std::numeric_limits<float>::infinity());
  const __m128 x = _mm_setr_ps(pWorld[0].x, pWorld[1].x, pWorld[2].x, pWorld[3].x);
  const __m128 y = _mm_setr_ps(pWorld[0].y, pWorld[1].y, pWorld[2].y, pWorld[3].y);
  const __m128 z = _mm_setr_ps(pWorld[0].z, pWorld[1].z, pWorld[2].z, pWorld[3].z);
  auto rowA = [&](int r) {
    return _mm_add_ps(_mm_add_ps(_mm_mul_ps(_mm_set1_ps(a[0][r]), x), _mm_mul_ps(_mm_set1_ps(a[1][r]), y)),
                      _mm_add_ps(_mm_mul_ps(_mm_set1_ps(a[2][r]), z), _mm_set1_ps(a[3][r])));
  };
  const __m128 lx = rowA(0), ly = rowA(1), lz = rowA(2), lw = rowA(3);
  auto rowB = [&](int r) {
    return _mm_add_ps(_mm_add_ps(_mm_mul_ps(_mm_set1_ps(b[0][r]), lx), _mm_mul_ps(_mm_set1_ps(b[1][r]), ly)),
                      _mm_add_ps(_mm_mul_ps(_mm_set1_ps(b[2][r]), lz), _mm_mul_ps(_mm_set1_ps(b[3][r]), lw)));
  };
  const __m128 cx = rowB(0), cy = rowB(1), cw = rowB(3);
  const __m128 u =
      _mm_mul_ps(_mm_add_ps(_mm_mul_ps(_mm_div_ps(cx, cw), half), half), _mm_set1_ps(static_cast<float>(rsm.width)));
  const __m128 v =
      _mm_mul_ps(_mm_sub_ps(half, _mm_mul_ps(_mm_div_ps(cy, cw), half)), _mm_set1_ps(static_cast<float>(rsm.height)));
  // clip.w > 0, and u and v finite (|u| < ∞ is false for NaN and ±∞).
  const __m128 ok = _mm_and_ps(_mm_cmpgt_ps(cw, zero), _mm_and_ps(_mm_cmplt_ps(_mm_andnot_ps(sign, u), infinity),
                                                                  _mm_cmplt_ps(_mm_andnot_ps(sign, v), infinity)));
  alignas(16) float us[4], vs[4], ds[4];
  _mm_store_ps(us, u);
  _mm_store_ps(vs, v);
  _mm_store_ps(ds, _mm_xor_ps(lz, sign));
  for (int k = 0; k < 4; ++k) p[k] = ShadowProjection{us[k], vs[k], ds[k]};
  return _mm_movemask_ps(ok);
}

ShadowMapLookup::ShadowMapLookup(const Rsm& rsm, int kernelSize, float zBias)
    : rsm_(rsm), kernelSize_(kernelSize), zBias_(zBias) {
  checkShadowKernel(kernelSize);
  if (rsm.view.cubeFace >= 0)  // the edge rule of cube faces is the plain definition's only
    throw Error("the accelerated Algorithm 4 has no cube-face edge rule: use shadowDensity (shadow_density.h)");
  depthOrInfinity_.resize(rsm.texelCount());
  parallelForChunks(static_cast<int64_t>(depthOrInfinity_.size()), 16384, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i)
      depthOrInfinity_[i] = rsm.valid[i] ? rsm.depth[i] : std::numeric_limits<float>::infinity();
  });
}

// Algorithm 4 with k = 4 from the projection, the kernel's four columns and rows in SSE2 lanes: the same float
// sums u + i, floors (exact through truncation for |x| < 2^22, where every float with a fraction converts exactly)
// and bounds tests, and the same per-sample test; samples outside the RSM are masked out of the count.
float ShadowMapLookup::kernel4(float u, float v, float pointDepth) const {
  const Rsm& rsm = rsm_;
  if (!(std::fabs(u) < 4194304.0f && std::fabs(v) < 4194304.0f)) {
    const auto lit = [this](size_t t, float d) { return litAt(t, d); };
    return shadowDensityFrom(rsm, ShadowProjection{u, v, pointDepth}, 4, lit);
  }
  const __m128 offsets = _mm_setr_ps(-2.0f, -1.0f, 0.0f, 1.0f);
  auto floorLanes = [](__m128 x) {  // floor, as an integer, for |x| < 2^23
    const __m128i t = _mm_cvttps_epi32(x);
    return _mm_add_epi32(t, _mm_castps_si128(_mm_cmpgt_ps(_mm_cvtepi32_ps(t), x)));
  };
  const __m128i col = floorLanes(_mm_add_ps(_mm_set1_ps(u), offsets));
  const __m128i row = floorLanes(_mm_add_ps(_mm_set1_ps(v), offsets));
  const __m128i zero = _mm_setzero_si128();
  const __m128i colInside =
      _mm_andnot_si128(_mm_cmpgt_epi32(zero, col), _mm_cmpgt_epi32(_mm_set1_epi32(rsm.width), col));
  const __m128i rowInside =
      _mm_andnot_si128(_mm_cmpgt_epi32(zero, row), _mm_cmpgt_epi32(_mm_set1_epi32(rsm.height), row));
  alignas(16) int32_t c[4], r[4];
  _mm_store_si128(reinterpret_cast<__m128i*>(c), _mm_and_si128(col, colInside));
  _mm_store_si128(reinterpret_cast<__m128i*>(r), row);
  const int colMask = _mm_movemask_ps(_mm_castsi128_ps(colInside));
  const int rowMask = _mm_movemask_ps(_mm_castsi128_ps(rowInside));
  // Inside the RSM the four columns are usually consecutive (u + i can round across a power of two): one load.
  const bool consecutive = colMask == 15 && c[3] == c[0] + 3;
  static constexpr int kBits[16] = {0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4};
  const __m128 bias = _mm_set1_ps(zBias_), depth = _mm_set1_ps(pointDepth);
  int lit = 0;
  for (int j = 0; j < 4; ++j) {
    if (!(rowMask & (1 << j))) continue;
    const float* texels = &depthOrInfinity_[static_cast<size_t>(r[j]) * rsm.width];
    const __m128 d =
        consecutive ? _mm_loadu_ps(texels + c[0]) : _mm_setr_ps(texels[c[0]], texels[c[1]], texels[c[2]], texels[c[3]]);
    lit += kBits[_mm_movemask_ps(_mm_cmpge_ps(_mm_add_ps(d, bias), depth)) & colMask];
  }
  return 1.0f - static_cast<float>(lit) / static_cast<float>(16);
}

void ShadowMapLookup::densities(const glm::vec3* pWorld, int count, float* out) const {
  int i = 0;
  if (kernelSize_ == 4)
    for (; i + 4 <= count; i += 4) {
      ShadowProjection p[4];
      const int ok = projectForShadow4(rsm_, pWorld + i, p);
      for (int k = 0; k < 4; ++k) out[i + k] = (ok & (1 << k)) ? kernel4(p[k].u, p[k].v, p[k].pointDepth) : 1.0f;
    }
  for (; i < count; ++i) out[i] = density(pWorld[i]);
}

float ShadowMapLookup::density(const glm::vec3& pWorld) const {
  ShadowProjection p;
  if (!projectForShadow(rsm_, pWorld, p)) return 1.0f;
  if (kernelSize_ == 4) return kernel4(p.u, p.v, p.pointDepth);  // the default kernel
  const auto lit = [this](size_t t, float d) { return litAt(t, d); };
  return shadowDensityFrom(rsm_, p, kernelSize_, lit);
}

}  // namespace rsmref
