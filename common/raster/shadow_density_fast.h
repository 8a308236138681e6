#pragma once
// An accelerator of Algorithm 4 (shadow_density.h) for the G-buffer pass: the same bits as shadowDensity (tests
// ShadowDensity.*), from one array of RSM depths with +∞ where no surface was rasterized (one load per sample),
// the default 4 × 4 kernel's columns and rows in SSE2 lanes, and the projections of four points at a time.
#include <vector>

#include <glm/vec3.hpp>

#include "common/raster/rsm.h"
#include "common/raster/shadow_density.h"

namespace rsmref {

// projectForShadow for four points, one per SSE lane, with the same operations: bit k of the result is
// projectForShadow's answer for point k, and p[k] its projection where that is true.
int projectForShadow4(const Rsm& rsm, const glm::vec3* pWorld, ShadowProjection p[4]);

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
