#pragma once
// Thesis 3.2 and 4.4, Algorithm 1 ("Sample RSM for a shading point") and Algorithm 5 ("Sample RSM with minimal
// branches"): the plain definition of the radial gather, with or without the micro linear buffer's visibility
// (micro_linear_buffer.h: Algorithms 2, 3, 6). Scalar, one sample at a time in path order, near to far; the
// accelerators (radial_sampling_fast.h, radial_lanes.h) are tested bit for bit against it (EstimateLanes.*).
//
// Algorithm 1 as the thesis prints it, and where each line is:
//    1: irradiance ⇐ 0
//    2: for each sampling direction θ do                      path j (radial_pattern.h: radialPath)
//    3:   for each sampling radius r along a path do          sample k = 0..S−1, near to far
//    4:     slightly jitter θ                                  per path, not per sample (radial_pattern.h)
//    5:     slightly scale and jitter r                        radialSample: r_k, and its weight w_k
//    6-8:   samplePosition ⇐ proj_p + (r cos θ, r sin θ)      (r > r_max after the scale jitter: dropped)
//    9:     if samplePosition is inside the RSM then          texelOf (prepared_rsm.h)
//   10:       retrieve pixel light p                           a texel without a surface is skipped
//   11:       ν ⇐ visibility of p (Algorithm 2 or 3)           "visible" without a micro linear buffer
//   12-15:    if ν = visible: irradiance += w · E_p            E_p = Φ_p · vplGeometryTerm (Eq. 3.2)
//   20: return irradiance
// Algorithm 5 (its body was lost in the thesis's text extraction; reconstructed from thesis 4.4, which says: the
// slots start at 1, the slot value is looked up, decremented after the lookup, clamped to [0, 1] and multiplied
// with the contribution, which is always evaluated) differs in lines 11-15 only:
//   11: ν ⇐ Algorithm 6 (lookup, then decrement; propagate ν₋₁ when idx = idx₋₁)
//   12: irradiance ⇐ irradiance + clamp(ν, 0, 1) · (w · E_p)
// Both start a new micro linear buffer on every path (the buffer belongs to one line through the projection,
// thesis 3.2). The bounds test of line 9 stays a branch in Algorithm 5: a texel outside the RSM has no data.
#include <functional>
#include <vector>

#include <glm/vec3.hpp>

#include "common/core/vpl_kernel.h"
#include "common/estimate/indirect_buffer.h"
#include "common/estimate/micro_linear_buffer.h"
#include "common/estimate/prepared_rsm.h"
#include "common/estimate/radial_pattern.h"

namespace rsmref {

// What a radial gather reads: the RSM, the pattern (with R = pattern.rmaxTexels) and the kernel of Eq. 3.2.
struct RadialSampling {
  const PreparedRsm* rsm = nullptr;
  RadialPatternParams pattern;
  VplKernel kernel;
};

// The irradiance at the shading point with visibility (= without, when there is no micro linear buffer) and
// without it, from the same samples.
struct RadialSums {
  glm::vec3 irradiance{0.0f}, irradianceNoVis{0.0f};
};

// Lines 1-2 of Algorithms 2, 3 and 6 (elevation angle to slot) for a pixel light displaced by (dx, dy, dz) in the
// light's eye space: another mapping than the contract's MlbSlotMap::slot (a planted fault,
// GoldenHooks::slotMapping); its result is clamped to [0, M − 1].
using SlotMapping = std::function<int(float dx, float dy, float dz)>;

// Algorithm 1 without visibility (the radial estimator). trace, when given, receives every retrieved sample.
RadialSums radialSampling(const RadialSampling& setup, const ShadingPoint& x, EstimatorStats& stats,
                          std::vector<SampleRecord>* trace = nullptr);
// Algorithm 1 with Algorithm 2 or 3, or Algorithm 5 with 6, as mlb.variant() says; mlb is the scratch buffer
// (any state: every path begins a new one) with slotMap.slots() slots.
RadialSums radialSampling(const RadialSampling& setup, const ShadingPoint& x, const MlbSlotMap& slotMap,
                          MicroLinearBuffer& mlb, EstimatorStats& stats, std::vector<SampleRecord>* trace = nullptr);
// The same with another slot mapping, for an mlb of `slots` slots.
RadialSums radialSampling(const RadialSampling& setup, const ShadingPoint& x, const SlotMapping& slotMapping, int slots,
                          MicroLinearBuffer& mlb, EstimatorStats& stats, std::vector<SampleRecord>* trace = nullptr);

}  // namespace rsmref
