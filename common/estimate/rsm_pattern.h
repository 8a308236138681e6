#pragma once
// The original RSM sampling pattern (Dachsbacher & Stamminger 2005, "Reflective Shadow Maps", section 3): around
// the shading point's projection (s, t) on the RSM, N samples at
//   (s + r_max ξ1 sin 2πξ2,  t + r_max ξ1 cos 2πξ2)
// from ONE precomputed, well-distributed pattern shared by every pixel (the paper uses a precomputed Poisson
// distribution, thesis 3.1). Ours is the Hammersley set in (ξ1, ξ2) (docs/port-contract.md, "RSM pattern"):
//   ξ1_i = (i + 1/2)/N,   ξ2_i = radicalInverse₂(i) (bits of i mirrored about the binary point),  i = 0..N−1
// deterministic, stratified in ξ1 and low-discrepancy in the pair, so the sum converges as N grows.
//
// Since ξ1 is uniform, the radius is uniform in [0, r_max]: the area density of a sample is 1/(2π r_max · r),
// falling with distance as the paper wants.
// Weights (texel² each sample stands for; E = Σ w_i Φ_p G):
//   paper:    w_i = ξ1_i² · π r_max² / Σ_j ξ1_j²   — the paper's ξ1² weighting; the paper leaves the scale
//             open, we scale so the weights sum to the disc area π r_max² (a constant integrand is exact).
//   unbiased: w_i = 2π r_max² ξ1_i / N            — the inverse area density / N: Σ w f → ∫_{disc} f dA, the
//             all-texel sum within r_max. Also sums to π r_max² exactly.
// The paper's ξ1² over-weights far samples relative to their density ∝ 1/r (ξ1² vs ξ1); the gap between the two
// is a result `rsmref estimate --weights` exposes.
#include <cstdint>
#include <vector>

namespace rsmref {

enum class RsmWeights { Paper, Unbiased };

struct RsmPattern {
  std::vector<float> du, dv;  // texel offsets
  std::vector<float> weight;  // texel²
  std::vector<float> xi1, xi2;
};

float radicalInverse2(uint32_t i);
// The largest sample count (the parameter rsmSamples's range, common/contract/params.h).
inline constexpr int kMaxRsmSamples = 1 << 20;
RsmPattern makeRsmPattern(int sampleCount, float rmaxTexels, RsmWeights weights);

}  // namespace rsmref
