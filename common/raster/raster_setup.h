#pragma once
// The rasterizer's first half (rasterizer.h, steps 1 and 2): vertices to clip space and fixed point, trivial
// rejection, homogeneous clipping, triangle set-up (edge functions, depth plane) and binning into tiles. This
// file is the plain scalar definition; raster_setup_lanes.h computes the same values four at a time, and
// RasterView::lanes = false turns that accelerator off (tests/test_raster_lanes.cpp checks both give the same
// bits). Internal to common/raster: the tests include it to compare the two.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include <emmintrin.h>

#include "common/raster/rasterizer.h"
#include "common/scene/scene.h"

namespace rsmref::raster {

constexpr int kSubPixelBits = 8;
constexpr int64_t kSubPixel = int64_t(1) << kSubPixelBits;
constexpr int64_t kHalfPixel = kSubPixel / 2;
constexpr int kTileSize = 32;
static_assert(kTileSize <= kMaxRowPixels, "a tile row is one PixelRow");
// Pixels beyond each viewport edge that a triangle may reach before it is clipped: with kMaxRasterSize this
// keeps fixed-point coordinates within ±2^23 and edge-function products within ±2^48.
constexpr int kGuardPixels = 8192;
constexpr int64_t kTriangleGrain = 4096;

enum : uint8_t { kNearBit = 1, kFarBit = 2, kInvalidBit = 64 };
constexpr int kPlaneCount = 6;  // near, far, left, right, bottom, top (the last four: guard band)

struct Context {
  int width, height;
  bool perspective;
  bool cull;
  bool lanes;                              // RasterView::lanes: use the four-wide accelerators
  bool avx2;                               // lanes, RasterView::avx2 and a CPU with AVX2: the AVX2 ones too
  float guardX, guardY;                    // guard-band half-extent in NDC units
  double halfWidthFixed, halfHeightFixed;  // W/2 and H/2 in fixed-point units
};
// Throws Error where the view's size is outside 1..kMaxRasterSize.
Context makeContext(const RasterView& view);

// Signed distance-like value of a clip-space point to clip plane p (inside where ≥ 0).
inline float planeDistance(const glm::vec4& c, int p, const Context& ctx) {
  switch (p) {
    case 0:
      return c.z + c.w;
    case 1:
      return c.w - c.z;
    case 2:
      return c.x + ctx.guardX * c.w;
    case 3:
      return ctx.guardX * c.w - c.x;
    case 4:
      return c.y + ctx.guardY * c.w;
    default:
      return ctx.guardY * c.w - c.y;
  }
}

inline uint8_t outcodeOf(const glm::vec4& c, const Context& ctx) {
  // One test catches NaN and ±inf in any component (inf − inf and NaN propagate).
  if (!std::isfinite(c.x + c.y + c.z + c.w)) return kInvalidBit;
  // planeDistance for p = 0..5, spelled out (the same operations) so that it compiles to straight-line code.
  const float gxw = ctx.guardX * c.w, gyw = ctx.guardY * c.w;
  return static_cast<uint8_t>((c.z + c.w < 0.0f ? 1u : 0u) | (c.w - c.z < 0.0f ? 2u : 0u) |
                              (c.x + gxw < 0.0f ? 4u : 0u) | (gxw - c.x < 0.0f ? 8u : 0u) |
                              (c.y + gyw < 0.0f ? 16u : 0u) | (gyw - c.y < 0.0f ? 32u : 0u));
}

struct Snapped {
  int32_t fx = 0, fy = 0;     // fixed-point pixel coordinates (8 sub-pixel bits), y down
  double ux = 0.0, uy = 0.0;  // the same before rounding (attribute interpolation, perspectiveBarycentric)
  float invW = 1.0f;
  float key = 0.0f;  // depth key: −1/w (perspective) or z_ndc (orthographic)
};

// Round to nearest (ties to even: SSE2 cvtsd2si under the default MXCSR rounding), without a libm call.
inline int32_t roundToInt(double v) { return static_cast<int32_t>(_mm_cvtsd_si64(_mm_set_sd(v))); }

// The one place clip coordinates become fixed-point pixel coordinates, so shared vertices snap identically.
inline bool snapVertex(const glm::vec4& c, const Context& ctx, Snapped& s) {
  if (!(c.w > 0.0f)) return false;
  const double invW = 1.0 / static_cast<double>(c.w);
  s.ux = (static_cast<double>(c.x) * invW + 1.0) * ctx.halfWidthFixed;
  s.uy = (1.0 - static_cast<double>(c.y) * invW) * ctx.halfHeightFixed;
  s.fx = roundToInt(s.ux);
  s.fy = roundToInt(s.uy);
  s.invW = static_cast<float>(invW);
  s.key = ctx.perspective ? static_cast<float>(-invW) : static_cast<float>(static_cast<double>(c.z) * invW);
  return true;
}

// Sides of the viewport itself (not clip planes: nothing is clipped against them). A triangle whose vertices are
// all inside the near/far/guard planes and all beyond one viewport side covers no pixel centre: with w > 0,
// x > w snaps every vertex to fx ≥ W·256, beyond the last centre (W − ½ pixels), and likewise for the other
// sides, so setupTriangle would reject it on its bounding box. Rejecting it before snapping and setup gives
// the same result for less work (most triangles of a large scene lie outside the camera's view).
enum : uint8_t { kViewLeft = 1, kViewRight = 2, kViewBottom = 4, kViewTop = 8 };

inline uint8_t viewCodeOf(const glm::vec4& c) {
  return static_cast<uint8_t>((c.x < -c.w ? kViewLeft : 0) | (c.x > c.w ? kViewRight : 0) |
                              (c.y < -c.w ? kViewBottom : 0) | (c.y > c.w ? kViewTop : 0));
}

// The pre-filter reads every triangle's outcodes and snapped fx, fy, most of them to drop the triangle: those
// come first, so that they share a cache line (40-byte records: the first 16 bytes straddle a line for one
// vertex in eight). The clip coordinates are not kept: only the rare triangles that need clipping read them, and
// clipPosition gives them again, the same bits (a large scene's vertex records do not fit in the cache, and
// 16 bytes of 56 were the clip coordinates).
struct ClipVertex {
  uint8_t outcode;
  uint8_t viewCode;
  Snapped snapped;  // meaningful where outcode == 0
};

// A world position in clip space (glm's mat4 × vec4: (m0·x + m1·y) + (m2·z + m3·1)).
inline glm::vec4 clipPosition(const glm::vec3& pWorld, const glm::mat4& clipFromWorld) {
  return clipFromWorld * glm::vec4(pWorld, 1.0f);
}

// Vertex processing: a pure function of the world position, so a vertex shared by index and a duplicate at the
// same position give the same bits (watertightness does not depend on how the mesh is indexed). A vertex inside
// every clip plane is snapped; one with w ≤ 0 there gets kInvalidBit. clip: clipPosition's value.
inline void transformVertex(const glm::vec4& clip, const Context& ctx, ClipVertex& cv) {
  cv.outcode = outcodeOf(clip, ctx);
  cv.viewCode = viewCodeOf(clip);
  if (cv.outcode == 0 && !snapVertex(clip, ctx, cv.snapped)) cv.outcode = kInvalidBit;
}
inline void transformVertex(const glm::vec3& pWorld, const glm::mat4& clipFromWorld, const Context& ctx,
                            ClipVertex& cv) {
  transformVertex(clipPosition(pWorld, clipFromWorld), ctx, cv);
}

inline int64_t floorDiv(int64_t a, int64_t b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }
inline int64_t ceilDiv(int64_t a, int64_t b) { return -floorDiv(-a, b); }

// The pixels whose centres (k·256 + 128) lie inside the snapped vertices' bounding box, clipped to the viewport;
// empty where x0 > x1 or y0 > y1.
struct PixelBox {
  int64_t x0, x1, y0, y1;
  bool empty() const { return x0 > x1 || y0 > y1; }
};
PixelBox pixelBox(const Snapped v[3], const Context& ctx);

// What the pre-filter decides for a triangle: Slow where a vertex lies outside a clip plane, is not finite or has
// w ≤ 0 (processTriangle clips or rejects it); Drop where it lies beyond one viewport side or its box holds no
// pixel centre; Setup where it goes to setupTriangle unclipped.
enum class Prefilter : uint8_t { Drop, Setup, Slow };

// The plain definition of the pre-filter (raster_setup_lanes.h: four triangles at a time). v: the triangle's
// vertices through transformVertex; s receives their snapped positions and box their pixelBox where the answer
// is Setup.
Prefilter prefilterTriangle(const ClipVertex* const v[3], const Context& ctx, Snapped s[3], PixelBox& box);

// A triangle's edge functions E_i(p) = A_i·p.x + B_i·p.y + C_i in fixed point (E_i is the edge opposite vertex
// i, positive inside), with the top-left bias folded into C_i.
struct EdgeFunctions {
  int32_t a[3], b[3];
  int64_t c[3];
};

// A triangle ready to rasterize, in two cache lines: the first holds what the tile loop reads for every triangle
// binned to a tile (rasterizeBins, rasterizeBox, rasterizeBoxFourWide), the second what only the resolve reads,
// for the triangles that win a pixel (perspectiveBarycentric), so that the loop reads one line per triangle and
// set-up writes two (a large scene's records do not fit in the cache: every line is a miss). To fit the first
// line, A_2 and B_2 are not stored: the A_i are differences of the vertices' y (A_0 = y_1 − y_2, A_1 = y_2 − y_0,
// A_2 = y_0 − y_1) and sum to 0, and so do the B_i; edges() gives all three, exactly.
struct alignas(64) SetupTri {
  // The tile loop's line.
  int32_t a01[2], b01[2];  // A_0, A_1 and B_0, B_1
  int64_t c[3];
  float key0, keyDx, keyDy;    // depth key at the centre of pixel (px0, py0) and per-pixel steps
  int16_t px0, py0, px1, py1;  // pixel bounding box, inclusive, clipped to the viewport
  uint32_t bits;               // the flags below, and above kClipIndexShift the index of the clip barycentrics
  // The resolve's line.
  double ux[3], uy[3];  // unsnapped vertex positions, fixed-point units (Snapped::ux, uy)
  float invW[3];
  uint32_t triangle;

  // Flags. kSwapped: setup vertices 1 and 2 are scene vertices 2 and 1 (order {0, 2, 1}, else {0, 1, 2});
  // kClipped: the vertices are instead points of the scene triangle with barycentrics clipBary(…)[0..2], the
  // chunk's clipBary from index clipBaryIndex(); kCompact: the vertices span under kCompactSpan pixels
  // (raster_tile_lanes.cpp: 32-bit edges).
  static constexpr uint32_t kBackFacing = 1, kAlphaMask = 2, kCompact = 4, kSwapped = 8, kClipped = 16;
  static constexpr int kClipIndexShift = 8;
  static constexpr uint32_t kMaxClipIndex = (1u << (32 - kClipIndexShift)) - 1;

  EdgeFunctions edges() const {
    return {{a01[0], a01[1], -(a01[0] + a01[1])}, {b01[0], b01[1], -(b01[0] + b01[1])}, {c[0], c[1], c[2]}};
  }
  bool backFacing() const { return bits & kBackFacing; }
  bool alphaMask() const { return bits & kAlphaMask; }
  bool compact() const { return bits & kCompact; }
  bool swapped() const { return bits & kSwapped; }
  bool clipped() const { return bits & kClipped; }
  uint32_t clipBaryIndex() const { return bits >> kClipIndexShift; }
  int order(int i) const { return swapped() && i ? 3 - i : i; }  // setup vertex i is scene vertex order(i)
};
static_assert(sizeof(SetupTri) == 128 && offsetof(SetupTri, ux) == 64, "two cache lines, split as above");
// SetupTri::compact: the snapped vertices span under this many pixels in x and in y.
constexpr int kCompactSpan = 64;
// The snapped area's magnitude (twice the triangle's area, in fixed-point units²) under which setupTriangle, with
// the accelerators, tests a compact triangle's box for a covered centre: one pixel. The records that cover no
// centre are thin (edge-on slivers: a third of the dining room's light-view records); a larger triangle nearly
// always covers one, and the test would cost more than it saves.
constexpr int64_t kThinArea = 2 * kSubPixel * kSubPixel;

// Top-left rule: an edge with A > 0 (dy < 0 in y-down pixels: a left edge) or A == 0 and B > 0 (horizontal,
// interior below: a top edge) owns the pixel centres on it; the others do not (bias −1 on integer E).
// Bitwise, not short-circuit: which edges are top-left is a coin toss, and a branch per edge mispredicts.
inline int64_t topLeftBias(int32_t a, int32_t b) { return int64_t((a > 0) | ((a == 0) & (b > 0))) - 1; }

// The triangles of one chunk of kTriangleGrain scene triangles, set up and binned in triangle order. A clipped
// record's barycentrics are clipBary[t.clipBaryIndex() .. + 2].
struct Chunk {
  std::vector<SetupTri> tris;
  std::vector<glm::vec3> clipBary;
  std::vector<uint32_t> binStart;  // per tile, into binEntries (size tiles + 1)
  std::vector<uint32_t> binEntries;
};

// One triangle, set up (appended to chunk.tris) unless it covers no pixel centre or is culled. Where ctx.lanes,
// a triangle whose box is at most 2 × 2 pixels, or a thin compact one (kThinArea, kCompactSpan), none of whose
// centres it covers is dropped too (it could write no fragment: the same bits, with fewer records). bary: the three
// vertices' barycentrics in the scene triangle when clipped (appended to chunk.clipBary), or null.
void setupTriangle(const Snapped v[3], const glm::vec3* bary, uint32_t triangle, bool doubleSided, bool alphaMask,
                   const Context& ctx, Chunk& chunk);
// The same for a triangle whose pixelBox(v, ctx) the caller has (the pre-filter computed it): box must equal it.
void setupTriangle(const Snapped v[3], const PixelBox& box, const glm::vec3* bary, uint32_t triangle, bool doubleSided,
                   bool alphaMask, const Context& ctx, Chunk& chunk);

// What a chunk's set-up reads: the scene, the view, and the transformed vertices (null where the scene's
// vertices are transformed per triangle corner instead: meshes that share none).
struct SetupInputs {
  const Scene& scene;
  const RasterView& view;
  const Context& ctx;
  const ClipVertex* vertices;
};

// Sets up scene triangles [begin, end) into chunk in triangle order (the four-wide pre-filters where
// ctx.lanes), then bins them into the view's tiles.
void setupChunk(const SetupInputs& in, int64_t begin, int64_t end, Chunk& chunk);

}  // namespace rsmref::raster
