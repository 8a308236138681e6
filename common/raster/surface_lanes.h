#pragma once
// The four-wide accelerator of interpolateSurfaceInline (rasterizer.h) for the RSM and G-buffer resolves: a tile
// row's surface points with their positions, normals and texture coordinates interpolated four pixels per SSE
// step, with the same operations per lane, so the same bits (tests/test_raster_surface_lanes.cpp). The row's
// square roots and divisions (the normals' lengths) then run four at a time instead of one after another.
#include <cstdint>

#include <glm/vec3.hpp>

#include "common/raster/rasterizer.h"
#include "common/scene/scene.h"

namespace rsmref {

// out.set(k, interpolateSurfaceInline(scene, triangle[k], barycentric[k])) for every k < count whose triangle is
// not kNoTriangle (count ≤ kMaxRowPixels); the other entries are left unset.
void interpolateSurfaceRow(const Scene& scene, const uint32_t* triangle, const glm::vec3* barycentric, int count,
                           RowSurfaces& out);

}  // namespace rsmref
