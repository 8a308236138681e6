#pragma once
// The RSM as the RSM sampling pass reads it (thesis 4.4), the shading point's projection into it and the
// retrieval of a pixel light at a sample position: what every gather (radial_sampling.h, rsm_gather.h) and
// their accelerators share.
#include <cstdint>
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "common/core/huge_pages.h"
#include "common/raster/rsm.h"

namespace rsmref {

// One 64-byte record per texel (position, area, normal, flux, light-view position), so a retrieval touches one
// cache line (the records are 64-byte aligned). fp16 quantizes as an RGBA16F RSM would (thesis Fig. 4.2).
struct alignas(64) PackedTexel {
  float px, py, pz, area;
  float nx, ny, nz, valid;
  float fr, fg, fb, pad0;
  float lx, ly, lz, pad1;  // position in the light's eye space (for the elevation angle)
};

struct PreparedRsm {
  int width = 0, height = 0;
  glm::mat4 lightFromWorld{1.0f};
  glm::mat4 lightClipFromWorld{1.0f};
  std::vector<PackedTexel, HugePageAllocator<PackedTexel>> texels;  // read at random: huge pages
};
PreparedRsm prepareRsm(const Rsm& rsm, bool fp16);

// The shading point x projected into the RSM: continuous texel coordinates (s, t) (texel (i, j) covers
// [i, i+1) × [j, j+1)) and x in the light's eye space. False when x is behind the light (clip w ≤ 0).
struct RsmProjection {
  float s = 0.0f, t = 0.0f;
  glm::vec3 pLightView{0.0f};
};
bool projectToRsm(const PreparedRsm& rsm, const glm::vec3& pWorld, RsmProjection& out);

// A shading point of the indirect buffer: its pixel (the per-pixel hash's input), x and n in world space and
// x's projection into the RSM.
struct ShadingPoint {
  uint32_t px = 0, py = 0;
  glm::vec3 pWorld{0.0f}, nWorld{0.0f};
  RsmProjection projection;
};

// Texel of a sample position (continuous texel coordinates); false outside the RSM (Algorithm 1 line 9).
// For u ≥ 0, ⌊u⌋ is the truncation, and 0 ≤ ⌊u⌋ < W ⇔ 0 ≤ u < W for integer W: the same texels as floor.
inline bool texelOf(float u, float v, int width, int height, int& tx, int& ty) {
  if (!(u >= 0.0f && v >= 0.0f && u < static_cast<float>(width) && v < static_cast<float>(height))) return false;
  tx = static_cast<int>(u);
  ty = static_cast<int>(v);
  return true;
}

// One retrieved sample, for tests and port debugging.
struct SampleRecord {
  int path = 0, k = 0;  // path j and index along it (rsm: path 0, k = pattern index)
  int texelX = 0, texelY = 0;
  float weight = 0.0f;    // texel²
  float geometry = 0.0f;  // vplGeometryTerm
  int slot = -1;          // mlb only
  float visibility = 1.0f;
};

}  // namespace rsmref
