#pragma once
// The original RSM's gather (Dachsbacher & Stamminger 2005, "Reflective Shadow Maps", section 3; thesis 3.1): the
// plain definition. For every sample i of the one pattern all pixels share (rsm_pattern.h), in pattern order:
//   samplePosition = (s + du_i, t + dv_i);  if it is inside the RSM and its texel holds a surface:
//   E += w_i · Φ_p · vplGeometryTerm(x, n; x_p, n_p, A_p)
// No visibility. The eight-lane accelerator (radial_lanes.h) is tested bit for bit against it (EstimateLanes.*).
#include <vector>

#include <glm/vec3.hpp>

#include "common/core/vpl_kernel.h"
#include "common/estimate/indirect_buffer.h"
#include "common/estimate/prepared_rsm.h"
#include "common/estimate/rsm_pattern.h"

namespace rsmref {

// The irradiance at x. trace, when given, receives every retrieved sample (path 0, k = the pattern index).
glm::vec3 rsmGather(const PreparedRsm& rsm, const RsmPattern& pattern, const VplKernel& kernel, const ShadingPoint& x,
                    EstimatorStats& stats, std::vector<SampleRecord>* trace = nullptr);

}  // namespace rsmref
