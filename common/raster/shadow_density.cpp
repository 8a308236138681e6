#include "common/raster/shadow_density.h"

#include <cmath>
#include <limits>
#include <string>

#include <glm/vec4.hpp>

#include <emmintrin.h>

#include "common/core/error.h"
#include "common/core/parallel.h"

namespace rsmref {
namespace {

void checkKernel(int kernelSize) {
  if (kernelSize < 1 || kernelSize > kMaxShadowKernel)
    throw Error("shadow kernel " + std::to_string(kernelSize) + " is outside 1.." + std::to_string(kMaxShadowKernel));
}

// Algorithm 4's projection of the shading point: its RSM position (u, v) in continuous texel coordinates and its
// linear light depth. False where the point has no projection (behind a spot light, or not finite): density 1.
struct ShadowProjection {
  float u, v, pointDepth;
};
bool projectForShadow(const Rsm& rsm, const glm::vec3& pWorld, ShadowProjection& p) {
  const glm::vec4 pLight = rsm.view.lightFromWorld * glm::vec4(pWorld, 1.0f);
  const glm::vec4 clip = rsm.view.clipFromLight * pLight;
  if (!(clip.w > 0.0f)) return false;  // behind a spot light: outside the RSM
  p.pointDepth = -pLight.z;
  p.u = (clip.x / clip.w * 0.5f + 0.5f) * static_cast<float>(rsm.width);
  p.v = (0.5f - clip.y / clip.w * 0.5f) * static_cast<float>(rsm.height);
  return std::isfinite(p.u) && std::isfinite(p.v);
}

// Algorithm 4 (shadow_density.h). litAt(texel index, pointDepth) decides one sample inside the RSM.
// kFixedKernel > 0 compiles the loops for that kernel size (fully unrolled); the operations are the same.
template <int kFixedKernel, class LitAt>
float algorithm4(const Rsm& rsm, const glm::vec3& pWorld, int kernelSizeArg, const LitAt& litAt) {
  const int kernelSize = kFixedKernel > 0 ? kFixedKernel : kernelSizeArg;
  ShadowProjection p;
  if (!projectForShadow(rsm, pWorld, p)) return 1.0f;
  const float u = p.u, v = p.v, pointDepth = p.pointDepth;
  const int lo = -(kernelSize / 2);
  // samplePosition = p.position + (i, j), as printed, in float; the texel is its floor.
  int columns[kMaxShadowKernel], rows[kMaxShadowKernel];
  int nc = 0, nr = 0;
  for (int i = lo; i < lo + kernelSize; ++i) {
    const float sx = std::floor(u + static_cast<float>(i));
    if (sx >= 0.0f && sx < static_cast<float>(rsm.width)) columns[nc++] = static_cast<int>(sx);
    const float sy = std::floor(v + static_cast<float>(i));
    if (sy >= 0.0f && sy < static_cast<float>(rsm.height)) rows[nr++] = static_cast<int>(sy);
  }
  int lit = 0;
  for (int r = 0; r < nr; ++r) {
    const size_t row = static_cast<size_t>(rows[r]) * rsm.width;
    for (int c = 0; c < nc; ++c) lit += litAt(row + columns[c], pointDepth) ? 1 : 0;
  }
  return 1.0f - static_cast<float>(lit) / static_cast<float>(kernelSize * kernelSize);
}

}  // namespace

float shadowDensity(const Rsm& rsm, const glm::vec3& pWorld, int kernelSize, float zBias) {
  checkKernel(kernelSize);
  return algorithm4<0>(rsm, pWorld, kernelSize, [&](size_t t, float pointDepth) {
    return !rsm.valid[t] || rsm.depth[t] + zBias >= pointDepth;
  });
}

ShadowMapLookup::ShadowMapLookup(const Rsm& rsm, int kernelSize, float zBias)
    : rsm_(rsm), kernelSize_(kernelSize), zBias_(zBias) {
  checkKernel(kernelSize);
  depthOrInfinity_.resize(rsm.texelCount());
  parallelForChunks(static_cast<int64_t>(depthOrInfinity_.size()), 16384, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i)
      depthOrInfinity_[i] = rsm.valid[i] ? rsm.depth[i] : std::numeric_limits<float>::infinity();
  });
}

float ShadowMapLookup::density(const glm::vec3& pWorld) const {
  // ∞ + bias ≥ d holds for every finite d: an empty texel is lit, as in shadowDensity.
  const auto litAt = [&](size_t t, float pointDepth) { return depthOrInfinity_[t] + zBias_ >= pointDepth; };
  // The default kernel (4) and the other even ones a port is likely to use, specialised.
  switch (kernelSize_) {
    case 2: return algorithm4<2>(rsm_, pWorld, kernelSize_, litAt);
    case 4: {
      // algorithm4<4> with the kernel's four columns and rows in SSE2 lanes: the same float sums u + i, floors
      // (exact through truncation for |x| < 2^22, where every float with a fraction converts exactly) and
      // bounds tests, and the same per-sample test; samples outside the RSM are masked out of the count.
      const Rsm& rsm = rsm_;
      ShadowProjection p;
      if (!projectForShadow(rsm, pWorld, p)) return 1.0f;
      const float u = p.u, v = p.v, pointDepth = p.pointDepth;
      if (!(std::fabs(u) < 4194304.0f && std::fabs(v) < 4194304.0f)) return algorithm4<4>(rsm_, pWorld, 4, litAt);
      const __m128 offsets = _mm_setr_ps(-2.0f, -1.0f, 0.0f, 1.0f);
      auto floorLanes = [](__m128 x) {  // floor, as an integer, for |x| < 2^23
        const __m128i t = _mm_cvttps_epi32(x);
        return _mm_add_epi32(t, _mm_castps_si128(_mm_cmpgt_ps(_mm_cvtepi32_ps(t), x)));
      };
      const __m128i col = floorLanes(_mm_add_ps(_mm_set1_ps(u), offsets));
      const __m128i row = floorLanes(_mm_add_ps(_mm_set1_ps(v), offsets));
      const __m128i zero = _mm_setzero_si128();
      const __m128i colInside = _mm_andnot_si128(_mm_cmpgt_epi32(zero, col), _mm_cmpgt_epi32(_mm_set1_epi32(rsm.width), col));
      const __m128i rowInside = _mm_andnot_si128(_mm_cmpgt_epi32(zero, row), _mm_cmpgt_epi32(_mm_set1_epi32(rsm.height), row));
      alignas(16) int32_t c[4], r[4];
      _mm_store_si128(reinterpret_cast<__m128i*>(c), _mm_and_si128(col, colInside));
      _mm_store_si128(reinterpret_cast<__m128i*>(r), row);
      const int colMask = _mm_movemask_ps(_mm_castsi128_ps(colInside));
      const int rowMask = _mm_movemask_ps(_mm_castsi128_ps(rowInside));
      static constexpr int kBits[16] = {0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4};
      const __m128 bias = _mm_set1_ps(zBias_), depth = _mm_set1_ps(pointDepth);
      int lit = 0;
      for (int j = 0; j < 4; ++j) {
        if (!(rowMask & (1 << j))) continue;
        const float* texels = &depthOrInfinity_[static_cast<size_t>(r[j]) * rsm.width];
        const __m128 d = _mm_setr_ps(texels[c[0]], texels[c[1]], texels[c[2]], texels[c[3]]);
        lit += kBits[_mm_movemask_ps(_mm_cmpge_ps(_mm_add_ps(d, bias), depth)) & colMask];
      }
      return 1.0f - static_cast<float>(lit) / static_cast<float>(16);
    }
    case 8: return algorithm4<8>(rsm_, pWorld, kernelSize_, litAt);
    default: return algorithm4<0>(rsm_, pWorld, kernelSize_, litAt);
  }
}

}  // namespace rsmref
