#pragma once
// The rasterizer's second half (rasterizer.h, steps 3 and 4): one 32×32 tile at a time, every triangle binned
// to it in triangle order through the incremental edge-function loop and the depth test, then each pixel's
// winner resolved to perspective-correct barycentrics and handed to the sink a row at a time. The four-wide
// edge loop (raster_tile_lanes.h) is an accelerator of the scalar loop here.
#include <cstdint>
#include <vector>

#include "common/core/parallel.h"
#include "common/raster/raster_setup.h"
#include "common/raster/rasterizer.h"

namespace rsmref::raster {

// Perspective-correct barycentrics for the scene triangle at the centre of pixel (x, y): λ_i/w_i normalised.
// clipBary: a clipped record's three barycentrics in the scene triangle (clipBaryOf), else null.
glm::vec3 perspectiveBarycentric(const SetupTri& t, const glm::vec3* clipBary, int x, int y);

// A record's clip barycentrics where it is clipped (else null), from the chunk of its scene triangle: chunks[k]
// holds scene triangles [k·kTriangleGrain, (k + 1)·kTriangleGrain) (rasterize()).
const glm::vec3* clipBaryOf(const SetupTri& t, const std::vector<Chunk>& chunks);

// Rasterizes and resolves one tile from the binned chunks (chunks[k] of scene triangles from k·kTriangleGrain).
// coverage (tests, RasterView::countCoverage): the fragments per pixel of the whole view, or null.
void rasterizeTile(const Scene& scene, const Context& ctx, const std::vector<Chunk>& chunks, const Tile& tile,
                   PixelSink& sink, std::vector<uint32_t>* coverage);

}  // namespace rsmref::raster
