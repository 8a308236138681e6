#pragma once
// An accelerator of radialSampling (radial_sampling.h, Algorithms 1 and 5) for one shading point with the
// contract's slot mapping: the samples of whole paths are placed first and their RSM records prefetched (a 512²
// RSM is 16 MiB of records; issuing the reads together lets the memory system overlap the misses), then the
// kernel and the slot are evaluated four pixel lights at a time (vpl_kernel_lanes.h,
// micro_linear_buffer_lanes.h) and the sums taken in Algorithm 1's order, with a buffer of up to 16 slots held
// in registers. The same bits as radialSampling (test EstimateLanes.*). Estimator::Schedule::PerPixel.
#include "common/estimate/estimate_method.h"
#include "common/estimate/radial_sampling.h"

namespace rsmref {

// method Radial (slotMap and mlb unused) or Mlb with variant; mlb is the scratch buffer for more than 16 slots.
RadialSums radialSamplingFast(const RadialSampling& setup, const ShadingPoint& x, EstimateMethod method,
                              const MlbSlotMap& slotMap, MlbVariant variant, MicroLinearBuffer& mlb,
                              EstimatorStats& stats);

}  // namespace rsmref
