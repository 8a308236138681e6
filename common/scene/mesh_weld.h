#pragma once
// Vertex welding for the glTF loader (gltf_loader.h). Internal to common/scene.
#include <cstddef>
#include <cstdint>

#include "common/scene/scene.h"

namespace rsmref {

// Merges the vertices from `base` on whose position, normal and uv are the same bits into one (the first), and
// renumbers the indices from firstIndex on. Files often store a vertex per triangle corner (the dining room:
// 808,612 vertices, 143,692 distinct); every attribute read through an index is unchanged, so every output is
// the same bits, while the rasterizer transforms each distinct vertex once and the vertex arrays shrink.
void weldVertices(Scene& scene, uint32_t base, size_t firstIndex);

}  // namespace rsmref
