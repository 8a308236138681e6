#pragma once
// The four-wide accelerator of the tile raster (raster_tile.cpp): a set-up triangle's edge loop over its box
// inside one tile, four pixels per SSE2 step, with the same coverage, depth keys and '<' test as the scalar loop.
// Optional: Context::lanes = false takes the scalar loop instead (tests/test_raster_lanes.cpp).
#include "common/raster/raster_setup.h"

namespace rsmref::raster {

// The loop over [xs, xe] × [ys, ye] (inside one tile). The edge functions are affine, so if they fit in 32 bits
// at the box's corners they do at every pixel of it, and 32-bit lanes (stepped modulo 2^32) give the same signs;
// lanes past a row's end are masked and their depth and winner entries rewritten with their own values (the
// tile's arrays are padded by three entries). Returns false, doing nothing, where the corners do not fit.
// depth and winner are the tile's, indexed by (y − y0) · rowStride + (x − x0).
bool rasterizeBoxFourWide(const SetupTri& t, int xs, int xe, int ys, int ye, float* depth, const SetupTri** winner,
                          int rowStride, int x0, int y0);

}  // namespace rsmref::raster
