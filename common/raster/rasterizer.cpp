#include "common/raster/rasterizer.h"

#include <algorithm>
#include <memory>
#include <mutex>
#include <utility>

#include <glm/geometric.hpp>

#include "common/core/huge_pages.h"
#include "common/core/parallel.h"
#include "common/raster/raster_setup.h"
#include "common/raster/raster_setup_lanes.h"
#include "common/raster/raster_tile.h"

namespace rsmref {
namespace {

using raster::Chunk;
using raster::ClipVertex;

constexpr int64_t kVertexGrain = 16384;

// Per-call working memory, pooled so that repeated renders reuse their pages (fresh multi-megabyte buffers
// cost a page fault per 4 KiB). A pool rather than thread_local: a rasterize call may run inside a TBB task.
struct Scratch {
  std::vector<ClipVertex> vertices;
  std::vector<Chunk> chunks;
};
std::mutex scratchMutex;
std::vector<std::unique_ptr<Scratch>> scratchPool;

std::unique_ptr<Scratch> acquireScratch() {
  std::lock_guard<std::mutex> lock(scratchMutex);
  if (scratchPool.empty()) return std::make_unique<Scratch>();
  std::unique_ptr<Scratch> s = std::move(scratchPool.back());
  scratchPool.pop_back();
  return s;
}
void releaseScratch(std::unique_ptr<Scratch> s) {
  std::lock_guard<std::mutex> lock(scratchMutex);
  if (scratchPool.size() < 4) scratchPool.push_back(std::move(s));
}

// 1. Every scene vertex to clip space and fixed point (four at a time where ctx.lanes, eight where ctx.avx2).
void transformSceneVertices(const Scene& scene, const RasterView& view, const raster::Context& ctx,
                            std::vector<ClipVertex>& vertices) {
  const int64_t vertexCount = static_cast<int64_t>(scene.positions.size());
  resizeAdvisingHugePages(vertices, static_cast<size_t>(vertexCount));  // read at random through the indices
  parallelForChunks(vertexCount, kVertexGrain, [&](int64_t begin, int64_t end) {
    int64_t i = begin;
    if (ctx.avx2)
      for (; i + 8 <= end; i += 8)
        raster::transformVertices8Avx2(&scene.positions[i], view.clipFromWorld, ctx, &vertices[i]);
    if (ctx.lanes)
      for (; i + 4 <= end; i += 4)
        raster::transformVertices4(&scene.positions[i], view.clipFromWorld, ctx, &vertices[i]);
    for (; i < end; ++i) raster::transformVertex(scene.positions[i], view.clipFromWorld, ctx, vertices[i]);
  });
}

void rasterizeImpl(const Scene& scene, const RasterView& view, PixelSink& sink, std::vector<uint32_t>* coverage) {
  const raster::Context ctx = raster::makeContext(view);
  std::unique_ptr<Scratch> scratchOwner = acquireScratch();
  Scratch& scratch = *scratchOwner;

  // 1. Vertices. Meshes that do not share vertices (≥ 2 per triangle) are transformed per triangle instead, which
  // saves a round trip of the vertex array through memory; the results are the same bits either way.
  const int64_t triangleCount = static_cast<int64_t>(scene.triangleCount());
  const bool perTriangleVertices = static_cast<int64_t>(scene.positions.size()) >= 2 * triangleCount;
  if (!perTriangleVertices) transformSceneVertices(scene, view, ctx, scratch.vertices);

  // 2. Triangle setup and binning, one task per chunk of kTriangleGrain triangles (chunk boundaries must not
  // depend on how TBB splits).
  const int64_t chunkCount = (triangleCount + raster::kTriangleGrain - 1) / raster::kTriangleGrain;
  std::vector<Chunk>& chunks = scratch.chunks;
  chunks.resize(static_cast<size_t>(chunkCount));
  const raster::SetupInputs in{scene, view, ctx, perTriangleVertices ? nullptr : scratch.vertices.data()};
  parallelForChunks(chunkCount, 1, [&](int64_t chunkBegin, int64_t chunkEnd) {
    for (int64_t c = chunkBegin; c < chunkEnd; ++c) {
      const int64_t begin = c * raster::kTriangleGrain;
      raster::setupChunk(in, begin, std::min(triangleCount, begin + raster::kTriangleGrain),
                         chunks[static_cast<size_t>(c)]);
    }
  });

  // 3 + 4. Rasterize each tile in triangle order, then resolve its pixels.
  parallelForTiles(view.width, view.height, raster::kTileSize,
                   [&](const Tile& tile) { raster::rasterizeTile(scene, ctx, chunks, tile, sink, coverage); });
  releaseScratch(std::move(scratchOwner));
}

}  // namespace

void rasterize(const Scene& scene, const RasterView& view, PixelSink& sink) {
  rasterizeImpl(scene, view, sink, nullptr);
}

VisibilityBuffer rasterize(const Scene& scene, const RasterView& view) {
  VisibilityBuffer vb;
  vb.width = view.width;
  vb.height = view.height;
  const size_t pixels = static_cast<size_t>(std::max(0, view.width)) * static_cast<size_t>(std::max(0, view.height));
  if (view.width >= 1 && view.height >= 1 && view.width <= kMaxRasterSize && view.height <= kMaxRasterSize) {
    vb.triangle.resize(pixels);
    vb.barycentric.resize(pixels);
    vb.backFacing.resize(pixels);
    if (view.countCoverage) vb.coverage.assign(pixels, 0);
  }
  struct Writer : PixelSink {
    VisibilityBuffer& vb;
    explicit Writer(VisibilityBuffer& v) : vb(v) {}
    void pixel(int x, int y, uint32_t triangle, const glm::vec3& b, bool backFacing) override {
      const size_t i = vb.index(x, y);
      vb.triangle[i] = triangle;
      vb.barycentric[i] = b;
      vb.backFacing[i] = backFacing ? 1 : 0;
    }
  } writer(vb);
  rasterizeImpl(scene, view, writer, view.countCoverage ? &vb.coverage : nullptr);
  return vb;
}

SurfacePoint interpolateSurface(const Scene& scene, uint32_t triangle, const glm::vec3& b) {
  return interpolateSurfaceInline(scene, triangle, b);
}

}  // namespace rsmref
