#pragma once
// The edge-aware blur (thesis 4.5) written as the formula reads, one pixel and one tap at a time: the definition
// that edgeAwareBlur's eight-lane rows (post_process.cpp, AVX2 where available) reproduce bit for bit
// (tests/test_estimate_lanes.cpp, EstimatePostProcess.VectorizedBlurEqualsThePixelByPixelFormula).
//   E'(p) = Σ_q w(p, q) E(q) / Σ_q w(p, q),   q = p + k (separable: k along x, then along y; 2-D: k in the square)
//   w(p, q) = exp(−k²/(2σ²)) · max(0, 1 − |d_q − d_p| / (τ d_p)) · max(0, n_p·n_q)^e · valid_q
// with σ = max(1/2, (size − 1)/4), taps −r … r in order (2-D: the product of the two Gaussians, rows then
// columns); e an integer power by squaring when integral. Pixels without a surface, or whose weights sum to 0,
// get 0. Slow: for tests and ports that want the formula, not for rendering.
#include <vector>

#include <glm/vec3.hpp>

#include "common/estimate/post_process.h"
#include "common/raster/gbuffer.h"

namespace rsmref {

std::vector<glm::vec3> edgeAwareBlurPlain(const GBuffer& g, const BlurOptions& o, const std::vector<glm::vec3>& in);

}  // namespace rsmref
