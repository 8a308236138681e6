#pragma once
// The estimator's window: the pixel lights an RSM gather can reach from a shading point. Every estimator
// (radial_pattern.h, rsm_pattern.h) samples within r_max texels of the point's projection into the RSM and
// drops samples beyond it, so its expectation is the sum over the texels of that disc (the unbiased weights:
// exactly ∫_disc f dA). `rsmref reference --window-of` gathers over the same disc, texel by texel, so that
// `rsmref compare` can split an estimate's error into the light the window cannot reach (truncation) and the
// error within it (sampling, visibility): docs/compare.md, "Error split with truncation".
//
// Rule (one definition, for the estimator, the reference and the port contract): with (s, t) the projection's
// continuous texel coordinates (texel (i, j) covers [i, i+1) × [j, j+1)) and R = r_max · RSM width in texels,
// texel (i, j) is inside the window when its centre is within R: (i + ½ − s)² + (j + ½ − t)² ≤ R². A texel cut
// by the disc's edge counts whole or not at all (the midpoint rule for the disc's area; docs/results.md measures
// the difference). A point behind the light has no projection and so an empty window: the estimator returns
// 0 there.
#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

namespace rsmref {

// The projection of pWorld into an RSM of width × height texels seen through lightClipFromWorld (the light's
// clip-from-light times light-from-world): continuous texel coordinates (s, t), NDC ((2x+1)/W − 1,
// 1 − (2y+1)/H) at the centre of texel (x, y). False when the point is behind the light (clip w ≤ 0).
inline bool rsmTexelCoordinates(const glm::mat4& lightClipFromWorld, int width, int height, const glm::vec3& pWorld,
                                float& s, float& t) {
  const glm::vec4 clip = lightClipFromWorld * glm::vec4(pWorld, 1.0f);
  if (!(clip.w > 0.0f)) return false;
  s = (clip.x / clip.w + 1.0f) * 0.5f * static_cast<float>(width);
  t = (1.0f - clip.y / clip.w) * 0.5f * static_cast<float>(height);
  return true;
}

// Texel (texelX, texelY) is inside the window of radius rmaxTexels around the projection (s, t).
inline bool estimatorWindowContains(float s, float t, int texelX, int texelY, float rmaxTexels) {
  const float dx = static_cast<float>(texelX) + 0.5f - s, dy = static_cast<float>(texelY) + 0.5f - t;
  return dx * dx + dy * dy <= rmaxTexels * rmaxTexels;
}

}  // namespace rsmref
