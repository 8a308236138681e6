#pragma once
// The four-wide accelerator of the tile raster (raster_tile.cpp): a set-up triangle's edge loop over its box
// inside one tile, four pixels per SSE2 step, with the same coverage, depth keys and '<' test as the scalar loop.
// Optional: Context::lanes = false takes the scalar loop instead (tests/test_raster_lanes.cpp).
#include <cstdint>

#include <glm/vec3.hpp>

#include "common/raster/raster_setup.h"

namespace rsmref::raster {

// Boxes at least this wide run each row over its span (rowSpan) rather than the box's full width: most of a
// wide box lies outside a thin or slanted triangle.
constexpr int kMinSpanBoxWidth = 24;

// The bounds of one box's row spans: the edge functions e_i + stepX_i·k + stepY_i·dy at box offset (k, dy)
// (e_i at the box's first pixel, all within ±2^31 over the box) give each edge's boundary k = q0_i + slope_i·dy,
// a lower bound (lo*) where stepX_i > 0, an upper one (hi*) where stepX_i < 0.
constexpr double kNoBound = 1e30;
struct SpanBounds {
  double loQ0[3], loSlope[3], hiQ0[3], hiSlope[3];
};
SpanBounds makeSpanBounds(const int64_t e[3], const int64_t stepX[3], const int64_t stepY[3]);

// A conservative span of row dy: offsets k ∈ [k0, k1] ⊆ [0, last] outside which some edge function is
// negative; false where the row holds no covered offset. Every offset with all three ≥ 0 lies inside it (the
// loop's own coverage test decides within it).
bool rowSpan(const SpanBounds& s, int dy, int last, int& k0, int& k1);

// The loop over [xs, xe] × [ys, ye] (inside one tile). The edge functions are affine, so if they fit in 32 bits
// at the box's corners they do at every pixel of it, and 32-bit lanes (stepped modulo 2^32) give the same signs;
// lanes past a row's end are masked and their depth and winner entries rewritten with their own values (the
// tile's arrays are padded by three entries). Where the corners do not fit (large triangles) a box that one edge
// leaves entirely, or that all three cover entirely, is still decided here from the corners' exact values (an
// affine function's extremes over a box are at its corners): nothing to do, or the depth test at every pixel.
// Returns false, doing nothing, for the other boxes whose corners do not fit.
// depth and winner are the tile's, indexed by (y − y0) · rowStride + (x − x0).
bool rasterizeBoxFourWide(const SetupTri& t, int xs, int xe, int ys, int ye, float* depth, const SetupTri** winner,
                          int rowStride, int x0, int y0);

// True where no pixel centre of the box [x0, x1] × [y0, y1] passes the edge loop's coverage test (E_i ≥ 0 for all
// three edges) for a compact triangle (SetupTri::compact) whose snapped vertices' bounding box holds the box:
// four centres per step in 32-bit lanes (exact: rasterizeNarrowBox's bound, each centre and the three lanes past a
// row's end within (kCompactSpan + 3) pixels of every vertex), each row over its span (rowSpan) where the box is
// at least kMinSpanBoxWidth pixels wide. Returns at the first covered centre.
bool coversNoCentreCompact(const EdgeFunctions& f, int x0, int x1, int y0, int y1);
// The same, eight centres per step in AVX2 lanes (the same 32-bit sums per lane). Only where cpuHasAvx2().
bool coversNoCentreCompactAvx2(const EdgeFunctions& f, int x0, int x1, int y0, int y1);

// perspectiveBarycentric (raster_tile.h) at the four pixels (x + l, y), l = 0..3, whose winners t[l] are not
// null, in AVX2 double lanes with the same operations per lane; the results into out[l]. Returns the lanes left
// undecided, whose out[l] the caller computes with perspectiveBarycentric: a clipped triangle's, or where the
// weights' sum is zero or not finite (its fallback to the snapped edge functions). Only where cpuHasAvx2().
int perspectiveBarycentric4Avx2(const SetupTri* const t[4], int x, int y, glm::vec3 out[4]);

}  // namespace rsmref::raster
