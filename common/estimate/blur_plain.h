#pragma once
// The edge-aware blur (thesis 4.5) written as the formula reads, one pixel and one tap at a time: the definition
// that edgeAwareBlur's eight-lane rows (post_process.cpp, AVX2 where available) reproduce bit for bit
// (tests/test_estimate_lanes.cpp, EstimatePostProcess.VectorizedBlurEqualsThePixelByPixelFormula).
//   E'(p) = Σ_q w(p, q) E(q) / Σ_q w(p, q),   q = p + k (separable: k along x, then along y; 2-D: k in the square)
//   w(p, q) = exp(−k²/(2σ²)) · max(0, 1 − |d_q − d_p| / (τ d_p)) · max(0, n_p·n_q)^e · valid_q
// with σ = max(1/2, (size − 1)/4), taps −r … r in order (2-D: the product of the two Gaussians, rows then
// columns); e an integer power by squaring when integral. Pixels without a surface, or whose weights sum to 0,
// get 0. Slow: for tests and ports that want the formula, not for rendering. The upsampling's per-pixel definition
// (below) is here for the same reason.
#include <vector>

#include <glm/vec3.hpp>

#include "common/estimate/post_process.h"
#include "common/raster/gbuffer.h"

namespace rsmref {

std::vector<glm::vec3> edgeAwareBlurPlain(const GBuffer& g, const BlurOptions& o, const std::vector<glm::vec3>& in);

// The upsampling (post_process.h, docs/port-contract.md "Upsampling") of G-buffer pixel (x, y), as the formula
// reads: f = (x·w/W, y·h/H), the four indirect pixels (⌊f⌋, ⌊f⌋ + 1, clamped to the buffer) with the bilinear
// weights (1 − t, t) per axis, taps in the order (x0, y0), (x1, y0), (x0, y1), (x1, y1) and those without a surface
// skipped; Σ w E / Σ w, or 0 where the weights sum to 0 or the G-buffer pixel has no surface. upsampleIndirect's
// eight-pixel rows reproduce it bit for bit (EstimatePostProcess.VectorizedUpsamplingEqualsThePixelByPixelFormula).
glm::vec3 upsampledPixelPlain(const IndirectBuffer& ind, const std::vector<glm::vec3>& signal, const GBuffer& g, int x,
                              int y);
std::vector<glm::vec3> upsampleIndirectPlain(const IndirectBuffer& ind, const std::vector<glm::vec3>& signal,
                                             const GBuffer& g);

}  // namespace rsmref
