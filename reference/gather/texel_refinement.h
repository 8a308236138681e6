#pragma once
// Pixel lights on a discontinuity of the RSM, resolved into sub-texels for the reference's near field.
//
// An RSM samples the lit surfaces at texel centres. A texel that straddles a crease is assigned whole to the
// surface its centre hits, and a texel whose centre misses a surface's edge is no pixel light at all, so a
// shading point closer to a lit crease than about half a texel misses part of the adjacent surface's light —
// the one place where a sum over the RSM's pixel lights stays far from the one-bounce integral however the
// kernel treats them (docs/reference.md, "Near field"). Such texels are found from their neighbours (a
// neighbour of another validity, another orientation or another plane), and each is resolved by casting the
// light's own rays through m × m sub-texel centres into the scene (Embree, the RSM's culling of back faces and
// its alpha test). Where every ray hits one of two or three planes, and each pair of them splits the samples
// along the image of their crease line, the texel is split exactly: each plane gets the part of the texel
// square on its side of those lines, as a patch on that plane (the texel's light rays through the part's
// corners) with flux ρ · (Φ/(ρ·Δω) of the texel or a valid neighbour) · Δω_part (spot: the part's exact solid
// angle; directional: its share of the cross-section). Otherwise (a miss, a curved surface, a step between
// parallel planes) every hit is a sub-texel pixel light of its own, the same formula over the sub-texel.
// Shading points within the near field of such a texel gather these lights instead of it; farther ones keep
// the texel's pixel light.
#include <array>
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

#include "common/raster/rsm.h"
#include "reference/gather/embree_scene.h"

namespace rsmref {

// Sub-texels per texel side.
constexpr int kRefinementSubdivisions = 4;

// Most vertices of a light's patch: a texel square clipped by two crease lines has at most six.
constexpr int kMaxPatchVertices = 8;

struct SubTexelLight {
  glm::vec3 p, n, flux;
  glm::vec3 rayOrigin;                             // the lifted ray end (ray_ends.h, seen from the light)
  std::array<glm::vec3, kMaxPatchVertices> patch;  // its footprint: a convex polygon on its plane
  int patchVertices = 0;
  float patchArea = 0.0f;  // 0: no finite footprint (grazing): a point with area pointArea
  float pointArea = 0.0f;
};

struct RefinedTexel {
  glm::vec3 centre{0.0f};         // where the near-field distance is measured from (the texel's centre hit)
  float nearD2 = 0.0f;            // squared near-field radius
  uint32_t first = 0, count = 0;  // its sub-texel lights
  int vpl = -1;                   // the texel's own pixel light in the gather's list, or -1 (the centre missed)
  int texelX = 0, texelY = 0;     // the texel (for the estimator's window)
};

struct TexelRefinement {
  std::vector<RefinedTexel> texels;  // in RSM row-major order
  std::vector<SubTexelLight> lights;
  int splitTexels = 0;       // split exactly between the planes they straddle
  int subsampledTexels = 0;  // resolved into sub-texel pixel lights
};

// The refinement of every discontinuous texel of rsm. vplOfTexel[i]: the gather's pixel light of texel i or -1.
// nearFieldTexels: the near-field radius in texel sizes. Deterministic (no dependence on threads).
TexelRefinement refineDiscontinuities(const EmbreeScene& scene, const Rsm& rsm, const std::vector<int>& vplOfTexel,
                                      float nearFieldTexels, float rayEpsilon);

}  // namespace rsmref
