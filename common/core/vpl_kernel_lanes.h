#pragma once
// The VPL kernel of vpl_kernel.h over SIMD lanes, for the estimators' accelerators (radial_sampling_fast.cpp,
// radial_lanes.cpp): not a second formula, the scalar definition's operations lane by lane.
#include <xmmintrin.h>

#include <glm/vec3.hpp>

#include "common/core/vpl_kernel.h"

namespace rsmref {

// vplGeometryTerm over the lanes of a GCC vector of floats (__m128, or the estimators' 8-lane vectors), one pair
// of shading point and pixel light per lane. Not a second formula: lane by lane it performs the same IEEE
// operations in the same order as the scalar vplGeometryTerm (glm::dot is ((x·x + y·y) + z·z); the negation is
// exact; std::max(d2, m) is (d2 < m ? m : d2), NaN and signed zeros included; the final select gives +0), so every
// lane is bit-identical to it (tests CoreKernel.FourWideIsBitIdenticalToTheScalarKernel, …EightWide…).
// In two halves: first per lane d² and the two cosines times d,
template <class VF>
struct VplPairLanes {
  VF d2, cosVplTimesD, cosShadeTimesD;
};
template <class VF>
inline __attribute__((always_inline)) VplPairLanes<VF> vplPairLanes(VF sx, VF sy, VF sz, VF snx, VF sny, VF snz, VF px,
                                                                    VF py, VF pz, VF nx, VF ny, VF nz) {
  const VF tx = sx - px, ty = sy - py, tz = sz - pz;
  return {(tx * tx + ty * ty) + tz * tz, (nx * tx + ny * ty) + nz * tz, -((snx * tx + sny * ty) + snz * tz)};
}
// then G from them, +0 in the lanes where d² or a cosine is not positive (so a caller that finds no lane positive
// may take +0 for all without dividing: the reference's kernel rows).
template <class VF>
inline __attribute__((always_inline)) VF vplGeometryTermOfPair(const VplKernel& kernel, const VplPairLanes<VF>& q,
                                                               VF areaVpl) {
  const VF zero = VF{};
  VF g;
  if (kernel.kind == KernelKind::Thesis) {
    const VF m = zero + kernel.minDistance * kernel.minDistance;
    const VF dd = q.d2 < m ? m : q.d2;
    g = (q.cosVplTimesD * q.cosShadeTimesD) / (dd * dd);
  } else {
    const VF denom = q.d2 + (kernel.discTerm ? areaVpl * kInvPi : zero);
    g = (kInvPi * ((q.cosVplTimesD * q.cosShadeTimesD) / q.d2)) / denom;
  }
  return (q.d2 > zero) & (q.cosVplTimesD > zero) & (q.cosShadeTimesD > zero) ? g : zero;
}

template <class VF>
inline __attribute__((always_inline)) VF vplGeometryTermLanes(const VplKernel& kernel, VF sx, VF sy, VF sz, VF snx,
                                                              VF sny, VF snz, VF px, VF py, VF pz, VF nx, VF ny, VF nz,
                                                              VF areaVpl) {
  return vplGeometryTermOfPair(kernel, vplPairLanes(sx, sy, sz, snx, sny, snz, px, py, pz, nx, ny, nz), areaVpl);
}

// Four pixel lights for one shading point (SSE).
inline __m128 vplGeometryTerm4(const VplKernel& kernel, const glm::vec3& pShade, const glm::vec3& nShade, __m128 px,
                               __m128 py, __m128 pz, __m128 nx, __m128 ny, __m128 nz, __m128 areaVpl) {
  return vplGeometryTermLanes<__m128>(kernel, _mm_set1_ps(pShade.x), _mm_set1_ps(pShade.y), _mm_set1_ps(pShade.z),
                                      _mm_set1_ps(nShade.x), _mm_set1_ps(nShade.y), _mm_set1_ps(nShade.z), px, py, pz,
                                      nx, ny, nz, areaVpl);
}

}  // namespace rsmref
