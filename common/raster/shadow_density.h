#pragma once
// Thesis 4.3, Algorithm 4 ("Calculate shadow density for pixel p"): shadow density from the RSM depths,
// percentage-closer filtering with a constant z-bias. The plain definition; the accelerated lookup the G-buffer
// pass uses (shadow_density_fast.h) is tested bit for bit against it (tests ShadowDensity.*).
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
//  * on a point light's cube face (cube_faces.h) a sample past the face's edge takes the edge texel (as a
//    GL_CLAMP_TO_EDGE face of a texture array would): the point is looked up in the face its direction falls in,
//    and near the face's edge half its kernel would otherwise count as shadowed.
//  * for odd k the offsets run −(k−1)/2 … (k−1)/2 (the printed bounds only make sense for even k).
// Algorithm 4 returns the lit fraction; the density stored in the G-buffer is 1 − lit fraction.
#include <algorithm>
#include <cmath>
#include <cstddef>

#include <glm/vec3.hpp>

#include "common/raster/rsm.h"

namespace rsmref {

constexpr int kMaxShadowKernel = 64;
// Throws Error for kernelSize outside 1..kMaxShadowKernel.
void checkShadowKernel(int kernelSize);

// Default z-bias: this fraction of the scene bounds' diagonal. Chosen against Embree shadow rays
// (tests/test_gather_direct_shadow.cpp): at 512² and a 60° cone, 1% leaves acne on walls lit at ~60° incidence
// (12% of the Cornell box's lit pixels wrong), 2% leaves 0.03%; larger biases detach shadows from their casters.
constexpr float kDefaultShadowBiasFraction = 0.02f;

// Algorithm 4's projection of a shading point: its RSM position (u, v) in continuous texel coordinates and its
// linear light depth. False where the point has none (behind a spot light, or not finite): density 1. The sampling
// pass's projection (estimator_window.h) associates the matrices differently: how far apart the two are is measured
// and bounded by RsmProjection.TheTwoFormsAgreeToFloatRounding (docs/algorithms.md).
struct ShadowProjection {
  float u, v, pointDepth;
};
bool projectForShadow(const Rsm& rsm, const glm::vec3& pWorld, ShadowProjection& p);
// 0 fully lit … 1 fully shadowed (throws Error for kernelSize outside 1..kMaxShadowKernel).
float shadowDensity(const Rsm& rsm, const glm::vec3& pWorld, int kernelSize, float zBias);

// Algorithm 4 from the projection, line by line, with the per-sample test of line 6 as litAt(texel index, d_x)
// (shadowDensity: lit when the texel is empty or RSM.depth + zBias ≥ d_x). Returns 1 − lit fraction.
template <class LitAt>
float shadowDensityFrom(const Rsm& rsm, const ShadowProjection& p, int kernelSize, const LitAt& litAt) {
  const int lo = -(kernelSize / 2);
  int lit = 0;                                                   // line 1
  for (int i = lo; i < lo + kernelSize; ++i) {                   // line 2
    for (int j = lo; j < lo + kernelSize; ++j) {                 // line 3
      const float sx = std::floor(p.u + static_cast<float>(i));  // line 4: samplePosition = p + (i, j), its texel
      const float sy = std::floor(p.v + static_cast<float>(j));
      float tx = sx, ty = sy;
      if (!(sx >= 0.0f && sx < static_cast<float>(rsm.width) && sy >= 0.0f && sy < static_cast<float>(rsm.height))) {
        if (rsm.view.cubeFace < 0) continue;                           // line 5
        tx = std::clamp(sx, 0.0f, static_cast<float>(rsm.width - 1));  // a cube face: clamped to its edge
        ty = std::clamp(sy, 0.0f, static_cast<float>(rsm.height - 1));
      }
      const size_t texel = static_cast<size_t>(ty) * rsm.width + static_cast<size_t>(tx);
      if (litAt(texel, p.pointDepth)) ++lit;  // lines 6-7
    }
  }
  return 1.0f - static_cast<float>(lit) / static_cast<float>(kernelSize * kernelSize);  // line 12
}

}  // namespace rsmref
