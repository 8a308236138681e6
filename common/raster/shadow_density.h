#pragma once
// Shadow density from the RSM depths (thesis 4.3, Algorithm 4: percentage-closer filtering with a constant
// z-bias).
//
// Algorithm 4 as printed, for the projection (u, v) of x into the RSM in continuous texel units (row 0 at the
// top) and x's linear light depth d_x:
//   for i, j in −k/2 … k/2 − 1:  sample texel (⌊u + i⌋, ⌊v + j⌋); if inside the RSM and lit, count it
//   return count / k²
// Differences from the printed text, on purpose:
//  * the printed test is "RSM.depth − zBias ≥ p.depth", but the text says the bias "shifts all depth values on
//    RSM a little bit farther"; we implement the text: lit when RSM.depth + zBias ≥ d_x.
//  * a sample inside the RSM where no surface was rasterized (mask 0) counts as lit: nothing blocks the light.
//  * samples outside the RSM count as not lit and the denominator stays k² (as printed). For a spot light
//    those points are outside the cone (f = 0) anyway; directional RSM boxes are padded (rsm_render.cpp).
//  * for odd k the offsets run −(k−1)/2 … (k−1)/2 (the printed bounds only make sense for even k).
// Algorithm 4 returns the lit fraction; the density stored in the G-buffer is 1 − lit fraction.
#include <vector>

#include <glm/vec3.hpp>

#include "common/raster/rsm.h"

namespace rsmref {

constexpr int kMaxShadowKernel = 64;

// Default z-bias: this fraction of the scene bounds' diagonal. Chosen against Embree shadow rays
// (tests/test_gather_direct_shadow.cpp): at 512² and a 60° cone, 1% leaves acne on walls lit at ~60° incidence
// (12% of the Cornell box's lit pixels wrong), 2% leaves 0.03%; larger biases detach shadows from their casters.
constexpr float kDefaultShadowBiasFraction = 0.02f;

// Algorithm 4's projection of a shading point: its RSM position (u, v) in continuous texel coordinates and its
// linear light depth. False where the point has none (behind a spot light, or not finite): density 1.
struct ShadowProjection {
  float u, v, pointDepth;
};
bool projectForShadow(const Rsm& rsm, const glm::vec3& pWorld, ShadowProjection& p);
// The same for four points, one per SSE lane, with the same operations: bit k of the result is projectForShadow's
// answer for point k, and p[k] its projection where that is true.
int projectForShadow4(const Rsm& rsm, const glm::vec3* pWorld, ShadowProjection p[4]);

// 0 fully lit … 1 fully shadowed (throws Error for kernelSize outside 1..kMaxShadowKernel).
float shadowDensity(const Rsm& rsm, const glm::vec3& pWorld, int kernelSize, float zBias);

// The same for many points: keeps one array of RSM depths with +∞ where no surface was rasterized, so each
// sample is one load. Results are bit-identical to shadowDensity.
class ShadowMapLookup {
 public:
  ShadowMapLookup(const Rsm& rsm, int kernelSize, float zBias);
  float density(const glm::vec3& pWorld) const;
  // density() of count points into out, the same bits; with the default kernel the projections are computed
  // four points at a time, one per SSE lane (the G-buffer pass calls this once per tile row).
  void densities(const glm::vec3* pWorld, int count, float* out) const;

 private:
  float kernel4(float u, float v, float pointDepth) const;
  // Algorithm 4's per-sample test. ∞ + bias ≥ d holds for every finite d: an empty texel is lit, as in
  // shadowDensity.
  bool litAt(size_t texel, float pointDepth) const { return depthOrInfinity_[texel] + zBias_ >= pointDepth; }
  const Rsm& rsm_;
  int kernelSize_;
  float zBias_;
  std::vector<float> depthOrInfinity_;
};

}  // namespace rsmref
