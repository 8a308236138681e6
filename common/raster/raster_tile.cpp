#include "common/raster/raster_tile.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <xmmintrin.h>

#include "common/raster/raster_tile_lanes.h"

namespace rsmref::raster {

namespace {

// perspectiveBarycentric's value into out (inline for resolveTile's per-pixel loop: a call that returns a vec3
// builds it on the stack and reloads it, and the reload stalls on store forwarding).
inline void perspectiveBarycentricInto(const SetupTri& t, const glm::vec3* clipBary, int x, int y, glm::vec3& out) {
  // Coverage is decided on the snapped vertices (watertight, top-left rule); the attributes are interpolated at
  // the pixel centre from the unsnapped ones, as a GPU does, so that a texel's position lies on the ray through
  // its centre (snapping moves a vertex by up to 1/512 pixel, which at grazing incidence is millimetres of
  // position: ports/gl/README.md). Pixels covered only because of snapping get barycentrics slightly outside
  // [0, 1], as on a GPU.
  const double sx = double(x) * kSubPixel + kHalfPixel, sy = double(y) * kSubPixel + kHalfPixel;
  double w[3], sum = 0.0;
  for (int i = 0; i < 3; ++i) {
    const int p = (i + 1) % 3, q = (i + 2) % 3;
    const double e = -(t.uy[q] - t.uy[p]) * (sx - t.ux[p]) + (t.ux[q] - t.ux[p]) * (sy - t.uy[p]);
    w[i] = e * static_cast<double>(t.invW[i]);
    sum += w[i];
  }
  if (!(std::fabs(sum) > 0.0) || !std::isfinite(sum)) {
    // A sliver whose unsnapped vertices are collinear (its snapped ones are not, or it would not be set up):
    // the snapped edge functions, which are positive inside, give its barycentrics.
    const int64_t fx = int64_t(x) * kSubPixel + kHalfPixel, fy = int64_t(y) * kSubPixel + kHalfPixel;
    const EdgeFunctions f = t.edges();
    sum = 0.0;
    for (int i = 0; i < 3; ++i) {
      const int64_t e = int64_t(f.a[i]) * fx + int64_t(f.b[i]) * fy + f.c[i] - topLeftBias(f.a[i], f.b[i]);
      w[i] = static_cast<double>(e) * static_cast<double>(t.invW[i]);
      sum += w[i];
    }
  }
  if (!clipBary) {
    // order is {0, 1, 2} or {0, 2, 1} (setupTriangle), so b[order[i]] = w_i / sum is a select, not an indexed
    // store (which a following vec3 load could not forward from).
    const float f0 = static_cast<float>(w[0] / sum), f1 = static_cast<float>(w[1] / sum),
                f2 = static_cast<float>(w[2] / sum);
    const bool inOrder = !t.swapped();
    out.x = f0;
    out.y = inOrder ? f1 : f2;
    out.z = inOrder ? f2 : f1;
    return;
  }
  glm::dvec3 b(0.0);
  for (int i = 0; i < 3; ++i) b += (w[i] / sum) * glm::dvec3(clipBary[i]);
  out = glm::vec3(b);
}

}  // namespace

glm::vec3 perspectiveBarycentric(const SetupTri& t, const glm::vec3* clipBary, int x, int y) {
  glm::vec3 b;
  perspectiveBarycentricInto(t, clipBary, x, y, b);
  return b;
}

const glm::vec3* clipBaryOf(const SetupTri& t, const std::vector<Chunk>& chunks) {
  return t.clipped() ? &chunks[t.triangle / kTriangleGrain].clipBary[t.clipBaryIndex()] : nullptr;
}

namespace {

// A tile's depth keys and winning triangles, row-major with the tile's width as stride. Padded: the four-wide
// row loop reads and writes back (unchanged) up to three entries past a row's end.
struct TileDepth {
  std::array<float, kTileSize * kTileSize + 4> depth;
  std::array<const SetupTri*, kTileSize * kTileSize + 4> winner;
};

// What the scalar edge loop needs beside the triangle and its box.
struct TileTarget {
  const Scene& scene;
  const std::vector<Chunk>& chunks;
  const Tile& tile;
  int viewWidth;
  std::vector<uint32_t>* coverage;
  TileDepth& buffers;
};

// True where an alpha-masked triangle's base-colour alpha at pixel (x, y) is below its material's cutoff.
bool alphaDiscards(const Scene& scene, const std::vector<Chunk>& chunks, const SetupTri& t, int x, int y) {
  const glm::vec3 b = perspectiveBarycentric(t, clipBaryOf(t, chunks), x, y);
  const SurfacePoint sp = interpolateSurface(scene, t.triangle, b);
  const Material& m = scene.materials[scene.triangleMaterial[t.triangle]];
  return scene.baseColor(t.triangle, sp.uv).a < m.alphaCutoff;
}

// The plain edge loop over [xs, xe] × [ys, ye]: coverage (E_i ≥ 0 for all three edges), alpha mask, the depth key
// key0 + keyDx·(x − px0) + keyDy·(y − py0) in float and the strict '<' test, so ties keep the earlier triangle.
void rasterizeBox(const SetupTri& t, int xs, int xe, int ys, int ye, const TileTarget& out) {
  const EdgeFunctions f = t.edges();
  const int64_t sx = int64_t(xs) * kSubPixel + kHalfPixel;
  const int64_t step0 = int64_t(f.a[0]) * kSubPixel, step1 = int64_t(f.a[1]) * kSubPixel,
                step2 = int64_t(f.a[2]) * kSubPixel;
  const int tw = out.tile.x1 - out.tile.x0;
  for (int y = ys; y <= ye; ++y) {
    const int64_t sy = int64_t(y) * kSubPixel + kHalfPixel;
    int64_t e0 = int64_t(f.a[0]) * sx + int64_t(f.b[0]) * sy + f.c[0];
    int64_t e1 = int64_t(f.a[1]) * sx + int64_t(f.b[1]) * sy + f.c[1];
    int64_t e2 = int64_t(f.a[2]) * sx + int64_t(f.b[2]) * sy + f.c[2];
    const float keyRow = t.key0 + t.keyDy * static_cast<float>(y - t.py0);
    const int row = (y - out.tile.y0) * tw - out.tile.x0;
    for (int x = xs; x <= xe; ++x, e0 += step0, e1 += step1, e2 += step2) {
      if ((e0 | e1 | e2) < 0) continue;
      if (t.alphaMask() && alphaDiscards(out.scene, out.chunks, t, x, y)) continue;
      if (out.coverage) ++(*out.coverage)[static_cast<size_t>(y) * out.viewWidth + x];
      const float key = keyRow + t.keyDx * static_cast<float>(x - t.px0);
      if (key < out.buffers.depth[row + x]) {
        out.buffers.depth[row + x] = key;
        out.buffers.winner[row + x] = &t;
      }
    }
  }
}

// Every triangle binned to the tile, in triangle order.
void rasterizeBins(const std::vector<Chunk>& chunks, bool lanes, const TileTarget& out) {
  const Tile& tile = out.tile;
  const int tw = tile.x1 - tile.x0;
  for (const Chunk& chunk : chunks) {
    const uint32_t binEnd = chunk.binStart[tile.index + 1];
    for (uint32_t e = chunk.binStart[tile.index]; e < binEnd; ++e) {
      const SetupTri& t = chunk.tris[chunk.binEntries[e]];
      if (e + 4 < binEnd)  // the edge loop's line of a triangle a few entries ahead
        _mm_prefetch(reinterpret_cast<const char*>(&chunk.tris[chunk.binEntries[e + 4]]), _MM_HINT_T0);
      const int xs = std::max<int>(t.px0, tile.x0), xe = std::min<int>(t.px1, tile.x1 - 1);
      const int ys = std::max<int>(t.py0, tile.y0), ye = std::min<int>(t.py1, tile.y1 - 1);
      if (lanes && !t.alphaMask() && !out.coverage &&
          rasterizeBoxFourWide(t, xs, xe, ys, ye, out.buffers.depth.data(), out.buffers.winner.data(), tw, tile.x0,
                               tile.y0))
        continue;
      rasterizeBox(t, xs, xe, ys, ye, out);
    }
  }
}

// Each pixel's winner to (triangle, barycentrics, back-facing), handed to the sink a row at a time. avx2
// (Context::avx2): the barycentrics of four covered pixels at a time where they are (perspectiveBarycentric4Avx2).
void resolveTile(const Tile& tile, const std::vector<Chunk>& chunks, const SetupTri* const* winner, bool avx2,
                 PixelSink& sink) {
  const int tw = tile.x1 - tile.x0;
  uint32_t rowTriangle[kTileSize];
  glm::vec3 rowBarycentric[kTileSize];
  uint8_t rowBackFacing[kTileSize];
  for (int y = tile.y0; y < tile.y1; ++y) {
    const SetupTri* const* row = winner + (y - tile.y0) * tw;
    uint32_t decided = 0;  // pixels whose barycentrics the lanes gave
    if (avx2)
      for (int k = 0; k + 4 <= tw; k += 4) {
        if (!row[k] || !row[k + 1] || !row[k + 2] || !row[k + 3]) continue;
        const int undecided = perspectiveBarycentric4Avx2(row + k, tile.x0 + k, y, rowBarycentric + k);
        decided |= static_cast<uint32_t>(~undecided & 15) << k;
      }
    for (int j = 0; j < tw; ++j) {
      const SetupTri* t = row[j];
      const bool done = (decided >> j) & 1;
      if (t) {
        rowTriangle[j] = t->triangle;
        if (!done) perspectiveBarycentricInto(*t, clipBaryOf(*t, chunks), tile.x0 + j, y, rowBarycentric[j]);
        rowBackFacing[j] = t->backFacing() ? 1 : 0;
      } else {
        rowTriangle[j] = kNoTriangle;
        rowBarycentric[j] = glm::vec3(0.0f);
        rowBackFacing[j] = 0;
      }
    }
    sink.row(PixelRow{y, tile.x0, tw, rowTriangle, rowBarycentric, rowBackFacing});
  }
}

}  // namespace

void rasterizeTile(const Scene& scene, const Context& ctx, const std::vector<Chunk>& chunks, const Tile& tile,
                   PixelSink& sink, std::vector<uint32_t>* coverage) {
  TileDepth buffers;
  buffers.depth.fill(std::numeric_limits<float>::infinity());
  buffers.winner.fill(nullptr);
  rasterizeBins(chunks, ctx.lanes, TileTarget{scene, chunks, tile, ctx.width, coverage, buffers});
  resolveTile(tile, chunks, buffers.winner.data(), ctx.avx2, sink);
}

}  // namespace rsmref::raster
