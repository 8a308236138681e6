#pragma once
// MlbSlotMap::slot (micro_linear_buffer.h) over SIMD lanes, for the estimators' accelerators
// (radial_sampling_fast.cpp, radial_lanes.cpp): the same operations lane by lane (h2 = dx·dx + dy·dy,
// s = dz·|dz|, one product and comparison per boundary, M − 1 of them, so meant for small M), hence the same
// counts (tests EstimateSlotMap.FourWideEqualsScalar, …EightWide…).
#include <cstdint>

#include <emmintrin.h>

#include "common/estimate/micro_linear_buffer.h"

namespace rsmref {

// The per-pixel accelerator uses the four-wide form up to this many slots.
constexpr int kMaxFourWideSlots = 17;

// VF: a GCC vector of floats (__m128, or the estimators' 8-lane vectors); the result has one slot per lane.
// c: the boundaries c_1 … c_n (n = M − 1) as floats, or already splatted into VF lanes (the same products).
template <class VF, class C, class VI = decltype(VF{} < VF{})>
inline __attribute__((always_inline)) VI mlbSlotLanesOf(const C* c, int n, VF dx, VF dy, VF dz) {
  const VF h2 = dx * dx + dy * dy;
  const VF s = dz * (VF)((VI)dz & 0x7fffffff);  // dz·|dz|
  VI idx = VI{};
  for (int k = 0; k < n; ++k) idx -= (VI)(s >= h2 * c[k]);  // a true comparison is −1
  return idx;
}
// The same count with the boundaries padded by NaN to a multiple of four, at least four, four per step (the
// eight-lane sampler: for the thesis's M = 5 one step, taken without a test). A padded boundary adds 0 (s ≥ h2·NaN
// is false whatever s and h2), so the count is mlbSlotLanesOf's; the four comparisons are summed in pairs, which
// integers do exactly.
constexpr int kSlotBoundaryStep = 4;
constexpr int paddedSlotBoundaries(int n) {
  return ((n > 0 ? n : 1) + kSlotBoundaryStep - 1) / kSlotBoundaryStep * kSlotBoundaryStep;
}
// nPadded: paddedSlotBoundaries(n) (≥ kSlotBoundaryStep).
template <class VF, class C, class VI = decltype(VF{} < VF{})>
inline __attribute__((always_inline)) VI mlbSlotLanesPadded(const C* c, int nPadded, VF dx, VF dy, VF dz) {
  const VF h2 = dx * dx + dy * dy;
  const VF s = dz * (VF)((VI)dz & 0x7fffffff);  // dz·|dz|
  VI negatedIdx = VI{};
  int k = 0;
  do {
    negatedIdx +=
        ((VI)(s >= h2 * c[k]) + (VI)(s >= h2 * c[k + 1])) + ((VI)(s >= h2 * c[k + 2]) + (VI)(s >= h2 * c[k + 3]));
  } while ((k += kSlotBoundaryStep) < nPadded);
  return VI{} - negatedIdx;
}
template <class VF, class VI = decltype(VF{} < VF{})>
inline __attribute__((always_inline)) VI mlbSlotLanes(const MlbSlotMap& map, VF dx, VF dy, VF dz) {
  return mlbSlotLanesOf<VF>(map.signedSquaredTangents().data(), map.slots() - 1, dx, dy, dz);
}
inline __m128i mlbSlot4(const MlbSlotMap& map, __m128 dx, __m128 dy, __m128 dz) {
  return (__m128i)mlbSlotLanes<__m128>(map, dx, dy, dz);
}

}  // namespace rsmref
