#pragma once
// The four-wide accelerators of the rasterizer's set-up (raster_setup.h): transformVertex for four vertices and
// prefilterTriangle for four triangles, one per SSE lane, with the same IEEE operations in the same order (glm's
// mat4 × vec4 is (m0·x + m1·y) + (m2·z + m3·1); cvtpd2dq rounds as cvtsd2si does, and the snapped coordinates of
// vertices inside the guard band fit in 32 bits). Optional: Context::lanes = false takes the scalar functions
// instead, and tests/test_raster_lanes.cpp checks that both give the same bits.
#include <cstdint>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "common/raster/raster_setup.h"
#include "common/scene/scene.h"

namespace rsmref::raster {

// prefilterTriangle for four consecutive triangles: bit l of slow / setup is lane l's answer Slow / Setup (the
// others are Drop); s[l] and boxOf(l) are lane l's snapped vertices and pixel box where it is Setup. Bit l of
// dropped is set where lane l is Setup and setupTriangle would append no record for it because its snapped area
// is 0, it is a culled back face, or (its box at most 2 × 2 pixels, its vertices within 4 pixels of each other:
// bit l of centresTested) it covers no pixel centre: processBatches
// skips those, so that whether a triangle is kept is decided once, in the lanes, rather than by branches per
// triangle that go either way at random for the many tiny triangles of a large scene.
struct Batch4 {
  Snapped s[4][3];
  alignas(16) int32_t box[4][4];  // pixelBox's x0, x1, y0, y1, each for the four lanes
  PixelBox boxOf(int lane) const { return PixelBox{box[0][lane], box[1][lane], box[2][lane], box[3][lane]}; }
  int slow = 0;
  int setup = 0;
  int dropped = 0;
  int centresTested = 0;  // lanes whose ≤ 2 × 2 centre test the lanes made (exact only for short spans)
};

// Triangles tri .. tri + 3 with their vertices transformed here, per triangle corner (meshes that share none).
// doubleSided: bit l set where triangle tri + l's material is double-sided (Batch4::dropped's back faces).
void prefilter4(const Scene& scene, int64_t tri, const glm::mat4& clipFromWorld, const Context& ctx, int doubleSided,
                Batch4& out);

// Triangles tri .. tri + 3 whose vertices are already transformed (vertices, indexed by the scene's indices).
void prefilterShared4(const Scene& scene, int64_t tri, const ClipVertex* vertices, const Context& ctx, int doubleSided,
                      Batch4& out);

// prefilterShared4 for the eight triangles tri .. tri + 7 in AVX2 lanes: out[0] and out[1] are prefilterShared4's
// batches for tri and tri + 4, bit for bit where they are meaningful (the masks; s and boxOf for the Setup lanes).
// doubleSided: bit l for triangle tri + l. Only where cpuHasAvx2().
void prefilterShared8Avx2(const Scene& scene, int64_t tri, const ClipVertex* vertices, const Context& ctx,
                          int doubleSided, Batch4 out[2]);

// transformVertex for the four vertices p[0..3]: the same clip coordinates, outcodes, view codes and snapped
// positions.
void transformVertices4(const glm::vec3* p, const glm::mat4& clipFromWorld, const Context& ctx, ClipVertex* out);

// transformVertices4 for the eight vertices p[0..7] in AVX2 lanes, the same records. Only where cpuHasAvx2().
void transformVertices8Avx2(const glm::vec3* p, const glm::mat4& clipFromWorld, const Context& ctx, ClipVertex* out);

}  // namespace rsmref::raster
