#include "common/raster/raster_setup.h"

#include <algorithm>
#include <string>
#include <utility>

#include "common/core/cpu.h"
#include "common/core/error.h"
#include "common/core/parallel.h"
#include "common/raster/raster_setup_lanes.h"
#include "common/raster/raster_tile_lanes.h"

namespace rsmref::raster {

Context makeContext(const RasterView& view) {
  if (view.width < 1 || view.height < 1 || view.width > kMaxRasterSize || view.height > kMaxRasterSize)
    throw Error("raster size " + std::to_string(view.width) + "x" + std::to_string(view.height) + " is outside 1.." +
                std::to_string(kMaxRasterSize));
  Context ctx;
  ctx.width = view.width;
  ctx.height = view.height;
  ctx.perspective = view.projection == Projection::Perspective;
  ctx.cull = view.cullBackFaces;
  ctx.lanes = view.lanes;
  ctx.avx2 = view.lanes && view.avx2 && cpuHasAvx2();
  ctx.guardX = 1.0f + 2.0f * kGuardPixels / view.width;
  ctx.guardY = 1.0f + 2.0f * kGuardPixels / view.height;
  ctx.halfWidthFixed = 0.5 * view.width * kSubPixel;
  ctx.halfHeightFixed = 0.5 * view.height * kSubPixel;
  return ctx;
}

PixelBox pixelBox(const Snapped v[3], const Context& ctx) {
  const int32_t minX = std::min({v[0].fx, v[1].fx, v[2].fx}), maxX = std::max({v[0].fx, v[1].fx, v[2].fx});
  const int32_t minY = std::min({v[0].fy, v[1].fy, v[2].fy}), maxY = std::max({v[0].fy, v[1].fy, v[2].fy});
  // Pixel centres sit at k·256 + 128; the box holds the centres inside [min, max].
  return {std::max<int64_t>(0, ceilDiv(minX - kHalfPixel, kSubPixel)),
          std::min<int64_t>(ctx.width - 1, floorDiv(maxX - kHalfPixel, kSubPixel)),
          std::max<int64_t>(0, ceilDiv(minY - kHalfPixel, kSubPixel)),
          std::min<int64_t>(ctx.height - 1, floorDiv(maxY - kHalfPixel, kSubPixel))};
}

Prefilter prefilterTriangle(const ClipVertex* const v[3], const Context& ctx, Snapped s[3], PixelBox& box) {
  if ((v[0]->outcode | v[1]->outcode | v[2]->outcode) != 0) return Prefilter::Slow;
  if ((v[0]->viewCode & v[1]->viewCode & v[2]->viewCode) != 0) return Prefilter::Drop;
  for (int k = 0; k < 3; ++k) s[k] = v[k]->snapped;
  box = pixelBox(s, ctx);
  return box.empty() ? Prefilter::Drop : Prefilter::Setup;
}

namespace {

// The depth key is affine in screen space: key(p) = Σ key_i · E_i(p) / area; its value at the centre of the
// box's first pixel and its steps per pixel.
void setupDepthPlane(SetupTri& t, const EdgeFunctions& f, const Snapped* const s[3], int64_t areaAbs) {
  const int64_t sx = int64_t(t.px0) * kSubPixel + kHalfPixel, sy = int64_t(t.py0) * kSubPixel + kHalfPixel;
  double k0 = 0.0, kdx = 0.0, kdy = 0.0;
  for (int i = 0; i < 3; ++i) {
    const double key = s[i]->key;
    const int64_t e = int64_t(f.a[i]) * sx + int64_t(f.b[i]) * sy + f.c[i] - topLeftBias(f.a[i], f.b[i]);
    k0 += key * static_cast<double>(e);
    kdx += key * static_cast<double>(f.a[i]);
    kdy += key * static_cast<double>(f.b[i]);
  }
  const double inv = 1.0 / static_cast<double>(areaAbs);
  t.key0 = static_cast<float>(k0 * inv);
  t.keyDx = static_cast<float>(kdx * inv * kSubPixel);
  t.keyDy = static_cast<float>(kdy * inv * kSubPixel);
}

// True where the box is at most 2 × 2 pixels and none of its pixel centres (its corners) passes the edge loop's
// coverage test: such a triangle can write no fragment (most triangles of a large scene are smaller than a pixel
// at 512², and half of those cover no centre), so it needs no set-up record, bin or edge loop. The edge
// functions are the loop's own (rasterizeBox: E_i with the top-left bias, all three ≥ 0), exact in 64 bits;
// branch-free, as whether a centre is covered is a coin toss for these triangles.
bool coversNoCentre(const EdgeFunctions& t, const PixelBox& box) {
  const bool small = box.x1 - box.x0 <= 1 && box.y1 - box.y0 <= 1;
  const int64_t sx0 = box.x0 * kSubPixel + kHalfPixel, sy0 = box.y0 * kSubPixel + kHalfPixel;
  const int64_t dx = std::min<int64_t>(box.x1 - box.x0, 1) * kSubPixel,
                dy = std::min<int64_t>(box.y1 - box.y0, 1) * kSubPixel;
  int64_t out00 = 0, out10 = 0, out01 = 0, out11 = 0;  // sign bit set where some edge is negative there
  for (int i = 0; i < 3; ++i) {
    const int64_t e = int64_t(t.a[i]) * sx0 + int64_t(t.b[i]) * sy0 + t.c[i];
    const int64_t ex = int64_t(t.a[i]) * dx, ey = int64_t(t.b[i]) * dy;
    out00 |= e;
    out10 |= e + ex;
    out01 |= e + ey;
    out11 |= e + ex + ey;
  }
  return small & ((out00 & out10 & out01 & out11) < 0);
}

// setupTriangle; centresTested where the four-wide pre-filter has already dropped the triangles that
// coversNoCentre would (Batch4::dropped), so that the test is not repeated.
void appendSetup(const Snapped v[3], const PixelBox& box, const glm::vec3* bary, uint32_t triangle, bool doubleSided,
                 bool alphaMask, const Context& ctx, Chunk& chunk, bool centresTested) {
  // Most triangles of a large scene cover no pixel centre: reject on the bounding box before anything else.
  if (box.empty()) return;
  const int64_t area = (int64_t(v[1].fx) - v[0].fx) * (int64_t(v[2].fy) - v[0].fy) -
                       (int64_t(v[1].fy) - v[0].fy) * (int64_t(v[2].fx) - v[0].fx);
  if (area == 0) return;
  // Positive area in y-down pixels is clockwise in y-up NDC: the back face (glTF front faces are CCW).
  const bool back = area > 0;
  if (back && ctx.cull && !doubleSided) return;
  int order[3] = {0, 1, 2};
  if (area < 0) std::swap(order[1], order[2]);

  EdgeFunctions f;
  const Snapped* s[3] = {&v[order[0]], &v[order[1]], &v[order[2]]};
  for (int i = 0; i < 3; ++i) {
    const Snapped& p = *s[(i + 1) % 3];
    const Snapped& q = *s[(i + 2) % 3];
    f.a[i] = -(q.fy - p.fy);
    f.b[i] = q.fx - p.fx;
    f.c[i] = -(int64_t(f.a[i]) * p.fx + int64_t(f.b[i]) * p.fy) + topLeftBias(f.a[i], f.b[i]);
  }
  // The vertices' span in x is the largest |B_i| (an edge's x extent), in y the largest |A_i|.
  uint32_t extents = 0;
  for (int i = 0; i < 3; ++i)
    extents |= static_cast<uint32_t>(std::abs(f.a[i])) | static_cast<uint32_t>(std::abs(f.b[i]));
  static_assert((kCompactSpan * kSubPixel & (kCompactSpan * kSubPixel - 1)) == 0, "a power of two");
  const bool compact = extents < uint32_t(kCompactSpan * kSubPixel);
  // With the accelerators, a triangle that covers no pixel centre of its box gets no record (it could write no
  // fragment): boxes of at most 2 × 2 pixels (coversNoCentre), and larger ones of thin compact triangles
  // (kThinArea: the slivers of edge-on surfaces, of which a third of the dining room's light-view records and a
  // sixth of its camera-view records were), whose test is the tile loop's own four-wide coverage test over the
  // box, stopping at the first covered centre.
  if (ctx.lanes && !centresTested) {
    const bool small = box.x1 - box.x0 <= 1 && box.y1 - box.y0 <= 1;
    if (small ? coversNoCentre(f, box)
              : compact && (area < 0 ? -area : area) < kThinArea &&
                    (ctx.avx2 ? coversNoCentreCompactAvx2 : coversNoCentreCompact)(
                        f, static_cast<int>(box.x0), static_cast<int>(box.x1), static_cast<int>(box.y0),
                        static_cast<int>(box.y1)))
      return;
  }
  SetupTri t;
  for (int i = 0; i < 3; ++i) {
    t.c[i] = f.c[i];
    t.invW[i] = s[i]->invW;
    t.ux[i] = s[i]->ux;
    t.uy[i] = s[i]->uy;
  }
  for (int i = 0; i < 2; ++i) {
    t.a01[i] = f.a[i];
    t.b01[i] = f.b[i];
  }
  uint32_t bits = (back ? SetupTri::kBackFacing : 0) | (alphaMask ? SetupTri::kAlphaMask : 0) |
                  (order[1] == 2 ? SetupTri::kSwapped : 0);
  if (bary) {
    const size_t index = chunk.clipBary.size();
    if (index > SetupTri::kMaxClipIndex) throw Error("too many clipped triangles in one raster chunk");
    bits |= SetupTri::kClipped | static_cast<uint32_t>(index) << SetupTri::kClipIndexShift;
    for (int i = 0; i < 3; ++i) chunk.clipBary.push_back(bary[order[i]]);
  }
  t.px0 = static_cast<int16_t>(box.x0);
  t.py0 = static_cast<int16_t>(box.y0);
  t.px1 = static_cast<int16_t>(box.x1);
  t.py1 = static_cast<int16_t>(box.y1);
  setupDepthPlane(t, f, s, area < 0 ? -area : area);
  t.triangle = triangle;
  t.bits = bits | (compact ? SetupTri::kCompact : 0);
  chunk.tris.push_back(t);
}

}  // namespace

void setupTriangle(const Snapped v[3], const glm::vec3* bary, uint32_t triangle, bool doubleSided, bool alphaMask,
                   const Context& ctx, Chunk& chunk) {
  appendSetup(v, pixelBox(v, ctx), bary, triangle, doubleSided, alphaMask, ctx, chunk, false);
}

void setupTriangle(const Snapped v[3], const PixelBox& box, const glm::vec3* bary, uint32_t triangle, bool doubleSided,
                   bool alphaMask, const Context& ctx, Chunk& chunk) {
  appendSetup(v, box, bary, triangle, doubleSided, alphaMask, ctx, chunk, false);
}

namespace {

struct PolyVertex {
  glm::vec4 clip;
  glm::vec3 bary;
};

// Sutherland–Hodgman in homogeneous clip space against the planes the triangle's vertices violate. An edge is
// always cut from its inside end, so the two triangles sharing an edge compute the same new vertex.
int clipPolygon(const glm::vec4 clip[3], uint8_t planes, const Context& ctx, PolyVertex* result) {
  PolyVertex buffers[2][16];
  PolyVertex* in = buffers[0];
  PolyVertex* outp = buffers[1];
  int n = 3;
  for (int i = 0; i < 3; ++i) {
    in[i].clip = clip[i];
    in[i].bary = glm::vec3(0.0f);
    in[i].bary[i] = 1.0f;
  }
  for (int p = 0; p < kPlaneCount; ++p) {
    if (!(planes & (1u << p))) continue;
    int m = 0;
    for (int i = 0; i < n; ++i) {
      const PolyVertex& cur = in[i];
      const PolyVertex& next = in[(i + 1) % n];
      const float dc = planeDistance(cur.clip, p, ctx), dn = planeDistance(next.clip, p, ctx);
      const bool curIn = dc >= 0.0f, nextIn = dn >= 0.0f;
      if (curIn) outp[m++] = cur;
      if (curIn != nextIn) {
        const PolyVertex& inside = curIn ? cur : next;
        const PolyVertex& outside = curIn ? next : cur;
        const float di = curIn ? dc : dn, dout = curIn ? dn : dc;
        const float s = di / (di - dout);
        outp[m].clip = inside.clip + s * (outside.clip - inside.clip);
        outp[m].bary = inside.bary + s * (outside.bary - inside.bary);
        ++m;
      }
    }
    n = m;
    if (n < 3) return 0;
    std::swap(in, outp);
  }
  std::copy(in, in + n, result);
  return n;
}

struct ChunkSetup {
  const SetupInputs& in;
  Chunk& chunk;

  bool alphaMaskOf(int64_t tri) const {
    const Material& material = in.scene.materials[in.scene.triangleMaterial[tri]];
    return in.view.alphaTest && material.alphaMode == AlphaMode::Mask;
  }
  bool doubleSidedOf(int64_t tri) const { return in.scene.materials[in.scene.triangleMaterial[tri]].doubleSided; }

  // A triangle inside every clip plane, with its pixel box.
  void setupUnclipped(const Snapped s[3], const PixelBox& box, int64_t tri) const {
    setupTriangle(s, box, nullptr, static_cast<uint32_t>(tri), doubleSidedOf(tri), alphaMaskOf(tri), in.ctx, chunk);
  }

  // A triangle with a vertex outside a clip plane: rejected where all are outside one plane or one is invalid,
  // else clipped (its clip coordinates computed again, as transformVertex computed them) and set up as a fan.
  void clipAndSetup(const ClipVertex* const v[3], int64_t tri) const {
    const uint8_t all = v[0]->outcode & v[1]->outcode & v[2]->outcode;
    const uint8_t any = v[0]->outcode | v[1]->outcode | v[2]->outcode;
    if (all != 0 || (any & kInvalidBit)) return;
    const uint32_t* idx = &in.scene.indices[static_cast<size_t>(tri) * 3];
    const glm::vec4 clip[3] = {clipPosition(in.scene.positions[idx[0]], in.view.clipFromWorld),
                               clipPosition(in.scene.positions[idx[1]], in.view.clipFromWorld),
                               clipPosition(in.scene.positions[idx[2]], in.view.clipFromWorld)};
    PolyVertex poly[16];
    const int n = clipPolygon(clip, any, in.ctx, poly);
    if (n < 3) return;
    Snapped snapped[16];
    for (int i = 0; i < n; ++i)
      if (!snapVertex(poly[i].clip, in.ctx, snapped[i])) return;
    for (int i = 1; i + 1 < n; ++i) {
      const Snapped s[3] = {snapped[0], snapped[i], snapped[i + 1]};
      const glm::vec3 b[3] = {poly[0].bary, poly[i].bary, poly[i + 1].bary};
      setupTriangle(s, b, static_cast<uint32_t>(tri), doubleSidedOf(tri), alphaMaskOf(tri), in.ctx, chunk);
    }
  }

  // The plain path of one triangle: its vertices (transformed here for meshes that share none), the pre-filter,
  // then set-up or clipping.
  void processTriangle(int64_t tri) const {
    const uint32_t* idx = &in.scene.indices[static_cast<size_t>(tri) * 3];
    ClipVertex local[3];
    const ClipVertex* v[3];
    for (int k = 0; k < 3; ++k) {
      if (in.vertices) {
        v[k] = &in.vertices[idx[k]];
      } else {
        transformVertex(in.scene.positions[idx[k]], in.view.clipFromWorld, in.ctx, local[k]);
        v[k] = &local[k];
      }
    }
    Snapped s[3];
    PixelBox box;
    switch (prefilterTriangle(v, in.ctx, s, box)) {
      case Prefilter::Drop:
        return;
      case Prefilter::Setup:
        setupUnclipped(s, box, tri);
        return;
      case Prefilter::Slow:
        clipAndSetup(v, tri);
        return;
    }
  }

  // Four triangles at a time through the common case (all vertices inside the clip planes): transform, view-side
  // and bounding-box rejection in SSE, per lane the same as processTriangle; lanes for the slow path take
  // processTriangle itself, in triangle order. With shared vertices and ctx.avx2, eight at a time
  // (prefilterShared8Avx2, the same batches). Returns the first triangle it left.
  int64_t processBatches(int64_t tri, int64_t end) const {
    Batch4 batch[2];  // once per chunk: its Snapped members are value-initialized
    if (in.vertices && in.ctx.avx2)
      for (; tri + 8 <= end; tri += 8) {
        const int doubleSided = doubleSidedBits(tri, 8);
        prefilterShared8Avx2(in.scene, tri, in.vertices, in.ctx, doubleSided, batch);
        visitBatch(batch[0], tri, doubleSided & 15);
        visitBatch(batch[1], tri + 4, doubleSided >> 4);
      }
    for (; tri + 4 <= end; tri += 4) {
      const int doubleSided = doubleSidedBits(tri, 4);
      if (in.vertices)
        prefilterShared4(in.scene, tri, in.vertices, in.ctx, doubleSided, batch[0]);
      else
        prefilter4(in.scene, tri, in.view.clipFromWorld, in.ctx, doubleSided, batch[0]);
      visitBatch(batch[0], tri, doubleSided);
    }
    return tri;
  }

  int doubleSidedBits(int64_t tri, int n) const {  // bit l: triangle tri + l's material is double-sided
    int bits = 0;
    for (int lane = 0; lane < n; ++lane) bits |= doubleSidedOf(tri + lane) ? 1 << lane : 0;
    return bits;
  }

  // The batch's lanes to visit, in triangle order: one loop exit per batch instead of a branch per lane.
  void visitBatch(const Batch4& batch, int64_t tri, int doubleSided) const {
    for (int todo = batch.slow | (batch.setup & ~batch.dropped); todo != 0; todo &= todo - 1) {
      const int lane = __builtin_ctz(static_cast<unsigned>(todo));
      if (batch.slow & (1 << lane))
        processTriangle(tri + lane);
      else
        appendSetup(batch.s[lane], batch.boxOf(lane), nullptr, static_cast<uint32_t>(tri + lane),
                    (doubleSided >> lane) & 1, alphaMaskOf(tri + lane), in.ctx, chunk,
                    (batch.centresTested >> lane) & 1);
    }
  }
};

// Bins the chunk's triangles into the tiles their boxes touch, in triangle order: counts, offsets, fill.
void binChunk(Chunk& chunk, int width, int height) {
  const int tilesX = (width + kTileSize - 1) / kTileSize;
  const int tiles = tileCount(width, height, kTileSize);
  chunk.binStart.assign(static_cast<size_t>(tiles) + 1, 0);
  for (const SetupTri& t : chunk.tris)
    for (int ty = t.py0 / kTileSize; ty <= t.py1 / kTileSize; ++ty)
      for (int tx = t.px0 / kTileSize; tx <= t.px1 / kTileSize; ++tx) ++chunk.binStart[ty * tilesX + tx + 1];
  for (int i = 0; i < tiles; ++i) chunk.binStart[i + 1] += chunk.binStart[i];
  chunk.binEntries.resize(chunk.binStart[tiles]);
  std::vector<uint32_t> fill(chunk.binStart.begin(), chunk.binStart.end() - 1);
  for (uint32_t k = 0; k < chunk.tris.size(); ++k) {
    const SetupTri& t = chunk.tris[k];
    for (int ty = t.py0 / kTileSize; ty <= t.py1 / kTileSize; ++ty)
      for (int tx = t.px0 / kTileSize; tx <= t.px1 / kTileSize; ++tx) chunk.binEntries[fill[ty * tilesX + tx]++] = k;
  }
}

}  // namespace

void setupChunk(const SetupInputs& in, int64_t begin, int64_t end, Chunk& chunk) {
  chunk.tris.clear();
  chunk.clipBary.clear();
  const ChunkSetup setup{in, chunk};
  int64_t tri = in.ctx.lanes ? setup.processBatches(begin, end) : begin;
  for (; tri < end; ++tri) setup.processTriangle(tri);
  binChunk(chunk, in.ctx.width, in.ctx.height);
}

}  // namespace rsmref::raster
