// The rasterizer's four-wide accelerators against its plain scalar path (issue 19): prefilter4 and
// prefilterShared4 (and prefilterShared8Avx2, their batches) decide as prefilterTriangle does and give the same snapped
// vertices (so the same set-up values), transformVertices4 (and transformVertices8Avx2) give transformVertex's bits,
// perspectiveBarycentric4Avx2 gives perspectiveBarycentric's, and whole renders with RasterView::lanes on (with and
// without AVX2) and off are the same bits. Scenes: random triangles around the view (many crossing the near plane or
// behind the camera), degenerate ones (repeated and collinear vertices), edge-on ones (in planes through the eye), huge
// ones beyond the guard band, and non-finite vertices; views along and against every axis and oblique, in perspective
// and orthographic projection, at sizes that are not multiples of four or of the tile.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>

#include "common/core/cpu.h"
#include "common/raster/raster_setup.h"
#include "common/raster/raster_setup_lanes.h"
#include "common/raster/raster_tile.h"
#include "common/raster/raster_tile_lanes.h"
#include "common/raster/rasterizer.h"
#include "common/scene/gltf_loader.h"
#include "common/scene/setup.h"
#include "tests/raster_test_scenes.h"

using namespace rsmref;
using namespace rsmref::raster;

namespace {

void addRaw(Scene& s, glm::vec3 a, glm::vec3 b, glm::vec3 c) {
  const uint32_t base = static_cast<uint32_t>(s.positions.size());
  for (const glm::vec3& p : {a, b, c}) {
    s.positions.push_back(p);
    s.normals.push_back(glm::vec3(0, 0, 1));
  }
  s.indices.insert(s.indices.end(), {base, base + 1, base + 2});
  s.triangleMaterial.push_back(static_cast<uint32_t>(s.triangleMaterial.size() % 2));
}

// Triangles around the origin (the views look at it from distance 4), a vertex per corner.
Scene variedScene(uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-6.0f, 6.0f), small(-0.4f, 0.4f);
  Scene s = test::emptyScene();
  Material twoSided = s.materials[0];
  twoSided.doubleSided = true;
  s.materials.push_back(twoSided);
  for (int i = 0; i < 3000; ++i) {
    const glm::vec3 c(u(rng), u(rng), u(rng));
    const glm::vec3 d1(small(rng), small(rng), small(rng)), d2(small(rng), small(rng), small(rng));
    switch (i % 10) {
      case 0:
        addRaw(s, c, c, c + d1);
        break;  // two equal vertices
      case 1:
        addRaw(s, c, c + d1, c + 2.0f * d1);
        break;  // collinear
      case 2:
        addRaw(s, c, c * 1.5f, c + d1);
        break;  // edge-on from the origin's side
      case 3:
        addRaw(s, c, c + 40.0f * d1, c + 40.0f * d2);
        break;  // large: near plane, behind the eye
      case 4:
        addRaw(s, c * 1e4f, c * 1e4f + 1e4f * d1, c + d2);
        break;  // beyond the guard band
      default:
        addRaw(s, c, c + d1, c + d2);
        break;
    }
  }
  const float inf = std::numeric_limits<float>::infinity(), nan = std::numeric_limits<float>::quiet_NaN();
  addRaw(s, glm::vec3(inf, 0, 0), glm::vec3(0, 1, 0), glm::vec3(1, 0, 0));
  addRaw(s, glm::vec3(0, nan, 0), glm::vec3(0, 1, 0), glm::vec3(1, 0, 0));
  addRaw(s, glm::vec3(0, 0, 0), glm::vec3(0, 0.5f, 0), glm::vec3(0.5f, 0, 0));
  while (s.triangleCount() % 4 != 3) addRaw(s, glm::vec3(0), glm::vec3(0, 1, 0), glm::vec3(1, 0, 1));
  test::finishScene(s);
  return s;
}

// A strip over the first vertices of a per-corner scene: triangle t is vertices (t, t + 1, t + 2), each vertex
// shared by three triangles (the rasterizer's shared-vertex path), with two non-finite vertices among them.
Scene sharedVersion(const Scene& perCorner) {
  Scene s = perCorner;
  const uint32_t triangles = static_cast<uint32_t>(perCorner.triangleCount());
  s.positions.resize(triangles + 2);
  s.positions[5].x = std::numeric_limits<float>::infinity();
  s.positions[17].y = std::numeric_limits<float>::quiet_NaN();
  s.normals.resize(s.positions.size());
  s.texcoords.resize(s.positions.size());
  s.indices.clear();
  for (uint32_t t = 0; t < triangles; ++t)
    s.indices.insert(s.indices.end(), {t, t % 2 ? t + 2 : t + 1, t % 2 ? t + 1 : t + 2});
  return s;
}

struct NamedView {
  std::string name;
  RasterView view;
};

std::vector<NamedView> variedViews() {
  std::vector<NamedView> views;
  const glm::vec3 axes[] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}, {0.3f, -0.8f, 0.52f}};
  for (const glm::vec3& axis : axes) {
    const glm::vec3 up = std::abs(axis.y) > 0.9f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0);
    const glm::mat4 viewFromWorld = glm::lookAt(4.0f * axis, glm::vec3(0), up);
    const std::string a = std::to_string(axis.x) + "," + std::to_string(axis.y) + "," + std::to_string(axis.z);
    RasterView p;
    p.clipFromWorld = glm::perspective(1.3f, 1.3f, 0.5f, 30.0f) * viewFromWorld;
    p.width = 101;
    p.height = 78;
    views.push_back({"perspective from " + a, p});
    RasterView o = p;
    o.clipFromWorld = glm::ortho(-5.0f, 5.0f, -5.0f, 5.0f, 0.5f, 12.0f) * viewFromWorld;
    o.projection = Projection::Orthographic;
    o.width = o.height = 67;
    o.cullBackFaces = false;
    views.push_back({"orthographic from " + a, o});
  }
  return views;
}

bool sameBytes(const void* a, const void* b, size_t n) { return std::memcmp(a, b, n) == 0; }

bool sameVertex(const ClipVertex& a, const ClipVertex& b) {
  if (a.outcode != b.outcode || a.viewCode != b.viewCode) return false;
  return a.outcode != 0 || sameBytes(&a.snapped, &b.snapped, sizeof(Snapped));
}

bool sameBox(const PixelBox& a, const PixelBox& b) {
  return a.x0 == b.x0 && a.x1 == b.x1 && a.y0 == b.y0 && a.y1 == b.y1;
}

struct Tally {
  int drop = 0, setup = 0, slow = 0, mismatches = 0;
  int keptAtSetup = 0, droppedAtSetup = 0;  // of the Setup answers: a record appended by setupTriangle, or none
  int leftToSetup = 0;  // Setup answers with a box of at most 2 × 2 pixels whose centre test the lanes left
  void add(Prefilter p) { (p == Prefilter::Drop ? drop : p == Prefilter::Setup ? setup : slow)++; }
};

int doubleSidedBits(const Scene& s, size_t tri) {
  int bits = 0;
  for (int l = 0; l < 4; ++l) bits |= s.materials[s.triangleMaterial[tri + l]].doubleSided ? 1 << l : 0;
  return bits;
}

Prefilter laneAnswer(const Batch4& b, int lane) {
  if (b.slow & (1 << lane)) return Prefilter::Slow;
  return b.setup & (1 << lane) ? Prefilter::Setup : Prefilter::Drop;
}

// One batch's four lanes (triangles tri .. tri + 3 of scene) against prefilterTriangle on the vertices v (three
// per triangle), and Batch4::dropped against whether setupTriangle appends a record.
void compareBatch(const Batch4& b, const Scene& scene, size_t tri, const ClipVertex* const v[4][3], const Context& ctx,
                  Tally& t) {
  for (int lane = 0; lane < 4; ++lane) {
    Snapped s[3];
    PixelBox box{};
    const Prefilter scalar = prefilterTriangle(v[lane], ctx, s, box);
    t.add(scalar);
    if (laneAnswer(b, lane) != scalar)
      ++t.mismatches;
    else if (scalar == Prefilter::Setup && !sameBytes(s, b.s[lane], sizeof s))
      ++t.mismatches;
    else if (scalar == Prefilter::Setup && !sameBox(box, b.boxOf(lane)))
      ++t.mismatches;
    else if (scalar == Prefilter::Setup && !sameBox(box, pixelBox(s, ctx)))
      ++t.mismatches;
    if (scalar != Prefilter::Setup) {
      if (b.dropped & (1 << lane)) ++t.mismatches;  // only Setup lanes are dropped
      continue;
    }
    Chunk scratch;
    const bool doubleSided = scene.materials[scene.triangleMaterial[tri + lane]].doubleSided;
    setupTriangle(s, box, nullptr, static_cast<uint32_t>(tri + lane), doubleSided, false, ctx, scratch);
    const bool kept = !scratch.tris.empty();
    (kept ? t.keptAtSetup : t.droppedAtSetup)++;
    // A lane the lanes dropped has no record; one whose centres they tested and kept has one.
    const bool dropped = (b.dropped & (1 << lane)) != 0, tested = (b.centresTested & (1 << lane)) != 0;
    if ((dropped && kept) || (!dropped && !kept && tested)) ++t.mismatches;
    if (!tested && box.x1 - box.x0 <= 1 && box.y1 - box.y0 <= 1) ++t.leftToSetup;
  }
}

Tally comparePerCorner(const Scene& s, const RasterView& view) {
  const Context ctx = makeContext(view);
  Tally t;
  for (size_t tri = 0; tri + 4 <= s.triangleCount(); tri += 4) {
    Batch4 batch;
    prefilter4(s, static_cast<int64_t>(tri), view.clipFromWorld, ctx, doubleSidedBits(s, tri), batch);
    ClipVertex local[4][3];
    const ClipVertex* v[4][3];
    for (int l = 0; l < 4; ++l)
      for (int k = 0; k < 3; ++k) {
        transformVertex(s.positions[s.indices[3 * (tri + l) + k]], view.clipFromWorld, ctx, local[l][k]);
        v[l][k] = &local[l][k];
      }
    compareBatch(batch, s, tri, v, ctx, t);
  }
  return t;
}

Tally compareShared(const Scene& s, const RasterView& view) {
  const Context ctx = makeContext(view);
  Tally t;
  std::vector<ClipVertex> lanes(s.positions.size()), scalar(s.positions.size());
  size_t i = 0;
  for (; i + 4 <= s.positions.size(); i += 4) transformVertices4(&s.positions[i], view.clipFromWorld, ctx, &lanes[i]);
  for (; i < s.positions.size(); ++i) transformVertex(s.positions[i], view.clipFromWorld, ctx, lanes[i]);
  for (size_t k = 0; k < s.positions.size(); ++k) {
    transformVertex(s.positions[k], view.clipFromWorld, ctx, scalar[k]);
    if (!sameVertex(lanes[k], scalar[k])) ++t.mismatches;
  }
  if (cpuHasAvx2()) {  // transformVertices8Avx2 likewise
    std::vector<ClipVertex> eight(s.positions.size());
    for (size_t k = 0; k + 8 <= s.positions.size(); k += 8) {
      transformVertices8Avx2(&s.positions[k], view.clipFromWorld, ctx, &eight[k]);
      for (size_t l = k; l < k + 8; ++l) t.mismatches += sameVertex(eight[l], scalar[l]) ? 0 : 1;
    }
  }
  for (size_t tri = 0; tri + 4 <= s.triangleCount(); tri += 4) {
    Batch4 batch;
    prefilterShared4(s, static_cast<int64_t>(tri), scalar.data(), ctx, doubleSidedBits(s, tri), batch);
    const ClipVertex* v[4][3];
    for (int l = 0; l < 4; ++l)
      for (int k = 0; k < 3; ++k) v[l][k] = &scalar[s.indices[3 * (tri + l) + k]];
    compareBatch(batch, s, tri, v, ctx, t);
  }
  // prefilterShared8Avx2's two batches against prefilterShared4's, field for field where they are meaningful.
  for (size_t tri = 0; cpuHasAvx2() && tri + 8 <= s.triangleCount(); tri += 8) {
    Batch4 eight[2], four[2];
    prefilterShared8Avx2(s, static_cast<int64_t>(tri), scalar.data(), ctx,
                         doubleSidedBits(s, tri) | doubleSidedBits(s, tri + 4) << 4, eight);
    for (int h = 0; h < 2; ++h) {
      prefilterShared4(s, static_cast<int64_t>(tri + 4 * h), scalar.data(), ctx, doubleSidedBits(s, tri + 4 * h),
                       four[h]);
      const Batch4 &a = eight[h], &b = four[h];
      if (a.slow != b.slow || a.setup != b.setup || a.dropped != b.dropped || a.centresTested != b.centresTested)
        ++t.mismatches;
      for (int l = 0; l < 4; ++l)
        if ((b.setup & (1 << l)) && (!sameBytes(a.s[l], b.s[l], sizeof a.s[l]) || !sameBox(a.boxOf(l), b.boxOf(l))))
          ++t.mismatches;
    }
  }
  return t;
}

// The plain render against the lanes' with the four-wide (SSE2) and, where the CPU has AVX2, the eight-wide loops.
::testing::AssertionResult sameRender(const Scene& s, RasterView view) {
  view.lanes = false;
  const VisibilityBuffer plain = rasterize(s, view);
  for (bool avx2 : {false, true}) {
    view.lanes = true;
    view.avx2 = avx2;
    const VisibilityBuffer fast = rasterize(s, view);
    const char* isa = avx2 ? " (AVX2)" : " (SSE2)";
    if (fast.triangle != plain.triangle) return ::testing::AssertionFailure() << "triangle ids differ" << isa;
    if (!sameBytes(fast.barycentric.data(), plain.barycentric.data(), plain.barycentric.size() * sizeof(glm::vec3)))
      return ::testing::AssertionFailure() << "barycentrics differ" << isa;
    if (fast.backFacing != plain.backFacing) return ::testing::AssertionFailure() << "back-facing flags differ" << isa;
  }
  size_t covered = 0;
  for (uint32_t t : plain.triangle) covered += t != kNoTriangle;
  if (covered < plain.pixelCount() / 20)
    return ::testing::AssertionFailure() << "only " << covered << " pixels covered";
  return ::testing::AssertionSuccess();
}

// Triangles given in pixel coordinates of a W × H orthographic view (screenView): world x, y = pixel x, H − y,
// so that vertices can be put exactly on pixel centres and tile edges. Slivers across many tiles, triangles
// with vertices and edges on tile boundaries (multiples of 32) and on pixel centres, one covering the whole
// view, tiny ones (inside one pixel, or covering one centre), degenerate ones (repeated and collinear
// vertices), and each of them also wound the other way (back-facing: culled on the single-sided material,
// drawn on the double-sided one), at depths that interleave.
// With leftOnly, no whole-view triangle and every vertex left of x = w / 3: the right tiles have nothing binned.
Scene screenScene(int w, int h, uint32_t seed, bool leftOnly = false) {
  std::mt19937 rng(seed);
  const float xMax = leftOnly ? w / 3.0f : w + 20.0f;
  std::uniform_real_distribution<float> ux(-20.0f, xMax), uy(-20.0f, h + 20.0f), unit(0.0f, 1.0f);
  std::uniform_int_distribution<int> tileX(0, leftOnly ? 0 : w / 32 + 1), tileY(0, h / 32 + 1);
  Scene s = test::emptyScene();
  Material twoSided = s.materials[0];
  twoSided.doubleSided = true;
  s.materials.push_back(twoSided);
  auto at = [&](float x, float y) {
    return glm::vec3(leftOnly ? std::min(x, xMax) : x, static_cast<float>(h) - y, unit(rng) * 2.0f - 1.0f);
  };
  auto add = [&](glm::vec3 a, glm::vec3 b, glm::vec3 c) {
    addRaw(s, a, b, c);
    addRaw(s, a, c, b);
  };
  if (!leftOnly) add(at(-5, -5), at(3.0f * w, -5), at(-5, 3.0f * h));  // the whole view
  for (int i = 0; i < 400; ++i) {
    const float x = ux(rng), y = uy(rng);
    const float tx = 32.0f * tileX(rng), ty = 32.0f * tileY(rng);
    switch (i % 8) {
      case 0:  // a sliver across the view
        add(at(x, y), at(ux(rng), uy(rng)), at(x + 0.7f * unit(rng), y + 0.7f * unit(rng)));
        break;
      case 1:  // corners on tile corners, edges along tile edges
        add(at(tx, ty), at(tx + 32.0f * (1 + i % 3), ty), at(tx, ty + 32.0f * (1 + i % 2)));
        break;
      case 2:  // vertices on pixel centres next to tile edges
        add(at(tx + 0.5f, ty - 0.5f), at(tx + 40.5f, ty + 0.5f), at(tx - 0.5f, ty + 33.5f));
        break;
      case 3:  // tiny: inside one pixel, or around one centre
        add(at(x, y), at(x + 0.3f, y), at(x, y + 0.3f));
        add(at(std::floor(x) + 0.4f, std::floor(y) + 0.4f), at(std::floor(x) + 0.7f, std::floor(y) + 0.45f),
            at(std::floor(x) + 0.45f, std::floor(y) + 0.7f));
        break;
      case 4:  // degenerate: a repeated vertex, collinear vertices
        add(at(x, y), at(x, y), at(x + 30.0f, y + 7.0f));
        add(at(x, y), at(x + 10.0f, y + 20.0f), at(x + 20.0f, y + 40.0f));
        break;
      case 5:  // wide and flat, nearly horizontal edges
        add(at(x, y), at(x + 90.0f, y + 0.9f), at(x + 45.0f, y + 3.0f));
        break;
      default:  // medium
        add(at(x, y), at(x + 70.0f * unit(rng), y + 5.0f), at(x + 10.0f, y + 60.0f * unit(rng)));
        break;
    }
  }
  test::finishScene(s);
  return s;
}

RasterView screenView(int w, int h) {
  RasterView v;
  v.clipFromWorld = glm::ortho(0.0f, static_cast<float>(w), 0.0f, static_cast<float>(h), -2.0f, 2.0f);
  v.width = w;
  v.height = h;
  v.projection = Projection::Orthographic;
  return v;
}

}  // namespace

TEST(RasterLanes, RowSpansHoldEveryCoveredPixel) {
  // rowSpan against the exact 64-bit edge functions of set-up triangles over boxes inside one tile: every
  // covered offset lies in the span, and the span reaches at most two pixels past the covered run (so the
  // span loop skips what a whole-box loop would test).
  const int w = 200, h = 150;
  const Scene s = screenScene(w, h, 7);
  RasterView view = screenView(w, h);
  view.cullBackFaces = false;
  const Context ctx = makeContext(view);
  std::vector<ClipVertex> vertices(s.positions.size());
  for (size_t i = 0; i < vertices.size(); ++i) transformVertex(s.positions[i], view.clipFromWorld, ctx, vertices[i]);
  Chunk chunk;
  setupChunk(SetupInputs{s, view, ctx, vertices.data()}, 0, static_cast<int64_t>(s.triangleCount()), chunk);
  int rows = 0, coveredRows = 0, emptyRows = 0, skipped = 0;
  for (const SetupTri& t : chunk.tris)
    for (int ty = t.py0 / kTileSize; ty <= t.py1 / kTileSize; ++ty)
      for (int tx = t.px0 / kTileSize; tx <= t.px1 / kTileSize; ++tx) {
        const int xs = std::max<int>(t.px0, tx * kTileSize), xe = std::min<int>(t.px1, tx * kTileSize + kTileSize - 1);
        const int ys = std::max<int>(t.py0, ty * kTileSize), ye = std::min<int>(t.py1, ty * kTileSize + kTileSize - 1);
        const int64_t sx = int64_t(xs) * kSubPixel + kHalfPixel, sy = int64_t(ys) * kSubPixel + kHalfPixel;
        const EdgeFunctions f = t.edges();
        int64_t e[3], stepX[3], stepY[3];
        for (int i = 0; i < 3; ++i) {
          e[i] = int64_t(f.a[i]) * sx + int64_t(f.b[i]) * sy + f.c[i];
          stepX[i] = int64_t(f.a[i]) * kSubPixel;
          stepY[i] = int64_t(f.b[i]) * kSubPixel;
        }
        const SpanBounds bounds = makeSpanBounds(e, stepX, stepY);
        for (int dy = 0; dy <= ye - ys; ++dy) {
          int first = -1, last = -1;
          for (int k = 0; k <= xe - xs; ++k) {
            bool in = true;
            for (int i = 0; i < 3; ++i) in = in && e[i] + stepX[i] * k + stepY[i] * dy >= 0;
            if (in) {
              if (first < 0) first = k;
              last = k;
            }
          }
          int k0 = -1, k1 = -1;
          const bool some = rowSpan(bounds, dy, xe - xs, k0, k1);
          ++rows;
          if (first < 0) {
            emptyRows += some ? 0 : 1;
            continue;
          }
          ++coveredRows;
          ASSERT_TRUE(some) << "triangle " << t.triangle << " row " << ys + dy;
          EXPECT_LE(0, k0);
          EXPECT_LE(k1, xe - xs);
          EXPECT_LE(k0, first) << "triangle " << t.triangle << " row " << ys + dy;
          EXPECT_GE(k1, last) << "triangle " << t.triangle << " row " << ys + dy;
          if (k0 < first - 2 || k1 > last + 2) ++skipped;
        }
      }
  EXPECT_EQ(skipped, 0) << "spans wider than the covered run by more than two pixels";
  EXPECT_GT(coveredRows, 2000);
  EXPECT_GT(emptyRows, 500) << "rows whose box holds no covered pixel are mostly recognised";
  EXPECT_GT(rows, coveredRows + emptyRows / 2);
}

TEST(RasterLanes, ScreenSpaceEdgeCasesAreTheSameBitsWithAndWithoutLanes) {
  // Sizes that are not multiples of the tile (or of four), one smaller than a tile, and one of exact tiles.
  for (const auto& [w, h] : std::vector<std::pair<int, int>>{{200, 150}, {97, 61}, {21, 13}, {128, 64}})
    for (uint32_t seed : {11u, 12u}) {
      const Scene s = screenScene(w, h, seed);
      for (bool cull : {true, false}) {
        RasterView view = screenView(w, h);
        view.cullBackFaces = cull;
        EXPECT_TRUE(sameRender(s, view)) << w << "x" << h << " seed " << seed << (cull ? " culled" : " unculled");
      }
    }
  // Tiles with nothing binned: every triangle in the left third of the view (sameRender asks ≥ 5 % covered).
  const Scene left = screenScene(300, 100, 13, true);
  RasterView view = screenView(300, 100);
  view.cullBackFaces = false;
  const VisibilityBuffer vb = rasterize(left, view);
  bool rightEmpty = true;
  for (int y = 0; y < vb.height; ++y)
    for (int x = 128; x < vb.width; ++x) rightEmpty = rightEmpty && vb.triangle[vb.index(x, y)] == kNoTriangle;
  EXPECT_TRUE(rightEmpty);
  EXPECT_TRUE(sameRender(left, view)) << "left third only";
}

TEST(RasterLanes, PrefilterLanesDecideAsTheScalarPrefilter) {
  for (uint32_t seed : {1u, 2u}) {
    const Scene perCorner = variedScene(seed), shared = sharedVersion(perCorner);
    for (const NamedView& nv : variedViews()) {
      const Tally a = comparePerCorner(perCorner, nv.view), b = compareShared(shared, nv.view);
      EXPECT_EQ(a.mismatches, 0) << nv.name << " (a vertex per corner), seed " << seed;
      EXPECT_EQ(b.mismatches, 0) << nv.name << " (shared vertices), seed " << seed;
      // The scenes reach every answer in every view, so a lane that always said one thing would fail here.
      for (const Tally& t : {a, b}) {
        EXPECT_GT(t.drop, 50) << nv.name;
        EXPECT_GT(t.setup, 50) << nv.name;
        EXPECT_GT(t.slow, 50) << nv.name;
        EXPECT_GT(t.keptAtSetup, 50) << nv.name;
        EXPECT_GT(t.droppedAtSetup, 10) << nv.name;
      }
    }
  }
}

TEST(RasterLanes, RendersWithAndWithoutLanesAreTheSameBits) {
  const Scene perCorner = variedScene(3), shared = sharedVersion(perCorner);
  for (const NamedView& nv : variedViews()) {
    EXPECT_TRUE(sameRender(perCorner, nv.view)) << nv.name << " (a vertex per corner)";
    EXPECT_TRUE(sameRender(shared, nv.view)) << nv.name << " (shared vertices)";
  }
  // The bundled Cornell box (welded: shared vertices) from its camera and from its light.
  const Scene box = loadGltf(std::string(RSMREF_SOURCE_DIR) + "/data/cornell-box/cornell-box.gltf");
  Camera camera = resolveCamera(box, CameraOverrides{});
  RasterView view;
  view.clipFromWorld =
      glm::perspective(camera.yfov, 1.0f, 0.05f, 50.0f) * glm::lookAt(camera.eye, camera.target, camera.up);
  view.width = view.height = 130;
  EXPECT_TRUE(sameRender(box, view)) << "the Cornell box from its camera";
  const Light& light = box.lights.at(0);
  view.clipFromWorld = glm::perspective(2.0f * light.outerConeAngle, 1.0f, 0.05f, 50.0f) *
                       glm::lookAt(light.position, light.position + light.direction, glm::vec3(0, 0, 1));
  EXPECT_TRUE(sameRender(box, view)) << "the Cornell box from its light";
}

namespace {

// Triangles of at most a couple of pixels in a W × H screenView, their vertices on a lattice of 1/8 pixel (so
// that vertices sit on pixel centres and edges run through them: top-left ties): inside one pixel, around one
// centre, with axis-parallel edges through centres, slivers, degenerate ones (a repeated vertex, collinear
// vertices), and some tall narrow ones (up to 64 pixels tall), each also wound the other way, at random depths.
Scene tinyScene(int w, int h, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> pixelX(-1, w), pixelY(-1, h), eighth(0, 7), size(1, 14);
  std::uniform_real_distribution<float> depth(-1.0f, 1.0f);
  Scene s = test::emptyScene();
  Material twoSided = s.materials[0];  // addRaw alternates the two materials
  twoSided.doubleSided = true;
  s.materials.push_back(twoSided);
  auto at = [&](int px, int py, int ex, int ey) {  // pixel (px, py) plus (ex, ey) eighths, y down
    return glm::vec3(px + ex / 8.0f, static_cast<float>(h) - (py + ey / 8.0f), depth(rng));
  };
  for (int i = 0; i < 6000; ++i) {
    const int px = pixelX(rng), py = pixelY(rng), ex = eighth(rng), ey = eighth(rng);
    const int dx = size(rng), dy = size(rng);
    glm::vec3 a = at(px, py, ex, ey), b, c;
    switch (i % 6) {
      case 0:  // right angle at a, legs along the axes
        b = at(px, py, ex + dx, ey);
        c = at(px, py, ex, ey + dy);
        break;
      case 1:  // right angle at a pixel centre
        a = at(px, py, 4, 4);
        b = at(px, py, 4 - dx, 4);
        c = at(px, py, 4, 4 + dy);
        break;
      case 2:  // a sliver
        b = at(px, py, ex + 2 * dx, ey + 1);
        c = at(px, py, ex + dx, ey + 1);
        break;
      case 3:  // degenerate: repeated, then collinear
        b = i % 12 == 3 ? a : at(px, py, ex + dx, ey + dy);
        c = at(px, py, ex + 2 * dx, ey + 2 * dy);
        break;
      case 4:  // tall and narrow: up to 4 pixels wide, up to 64 (narrow boxes of the four-wide loop)
        b = at(px, py, ex + 2 * dx, ey + 37 * dy);
        c = at(px, py, ex + dx / 2, ey + 10 * dy);
        if (i % 12 == 10) {  // a long sliver from far outside the view into its corner: a small clamped box
          a = at(-300, -200 - dy, ex, ey);
          b = at(0, 0, ex + dx, ey + 2);
          c = at(-300, -200 - dy, ex + 5, ey + 4);
        }
        break;
      default:
        b = at(px, py, ex + dx, ey + eighth(rng) - 3);
        c = at(px, py, ex + eighth(rng) - 3, ey + dy);
        break;
    }
    addRaw(s, a, b, c);
    addRaw(s, a, c, b);
  }
  while (s.triangleCount() % 4 != 2) addRaw(s, at(1, 1, 0, 0), at(1, 1, 9, 0), at(1, 1, 0, 9));
  test::finishScene(s);
  return s;
}

bool coversSomeCentre(const SetupTri& t) {  // the edge loop's test (rasterizeBox) at every centre of the box
  const EdgeFunctions f = t.edges();
  for (int64_t y = t.py0; y <= t.py1; ++y)
    for (int64_t x = t.px0; x <= t.px1; ++x) {
      bool in = true;
      for (int i = 0; i < 3; ++i)
        in = in &&
             int64_t(f.a[i]) * (x * kSubPixel + kHalfPixel) + int64_t(f.b[i]) * (y * kSubPixel + kHalfPixel) + f.c[i] >=
                 0;
      if (in) return true;
    }
  return false;
}

bool sameRecord(const SetupTri& p, const SetupTri& q) {  // every byte: the record has no padding
  return sameBytes(&p, &q, sizeof p);
}

}  // namespace

TEST(RasterLanes, TrianglesCoveringNoCentreAreDroppedAtSetUpWithTheSameBits) {
  const int w = 70, h = 45;
  const Scene s = tinyScene(w, h, 21);
  for (bool cull : {true, false}) {
    RasterView view = screenView(w, h);
    view.cullBackFaces = cull;
    EXPECT_TRUE(sameRender(s, view)) << (cull ? "culled" : "unculled");
    // Fragments per pixel before the depth test: a dropped triangle that covered a centre would be missing.
    view.countCoverage = true;
    view.lanes = true;
    const VisibilityBuffer fast = rasterize(s, view);
    view.lanes = false;
    const VisibilityBuffer plain = rasterize(s, view);
    EXPECT_EQ(fast.coverage, plain.coverage) << (cull ? "culled" : "unculled");
    EXPECT_EQ(fast.triangle, plain.triangle) << (cull ? "culled" : "unculled");
  }
  // The lanes' pre-filter marks exactly the triangles setupTriangle drops (Batch4::dropped), tiny ones above all.
  for (bool cull : {true, false}) {
    RasterView view = screenView(w, h);
    view.cullBackFaces = cull;
    const Tally a = comparePerCorner(s, view), b = compareShared(sharedVersion(s), view);
    EXPECT_EQ(a.mismatches, 0) << (cull ? "culled" : "unculled") << ", a vertex per corner";
    EXPECT_EQ(b.mismatches, 0) << (cull ? "culled" : "unculled") << ", shared vertices";
    for (const Tally& t : {a, b}) {
      EXPECT_GT(t.keptAtSetup, 1000);
      EXPECT_GT(t.droppedAtSetup, 1000);
      EXPECT_GT(t.leftToSetup, 20) << "long slivers with a small clamped box";
    }
  }
  // The records: the plain set-up's, less exactly those that cover no centre with boxes up to 2 × 2 pixels or
  // thin compact ones (kThinArea, coversNoCentreCompact).
  RasterView view = screenView(w, h);
  view.cullBackFaces = false;
  view.lanes = false;
  const Context plainCtx = makeContext(view);
  view.lanes = true;
  const Context lanesCtx = makeContext(view);
  std::vector<ClipVertex> vertices(s.positions.size());
  for (size_t i = 0; i < vertices.size(); ++i)
    transformVertex(s.positions[i], view.clipFromWorld, plainCtx, vertices[i]);
  Chunk plain, lanes;
  const int64_t n = static_cast<int64_t>(s.triangleCount());
  setupChunk(SetupInputs{s, view, plainCtx, vertices.data()}, 0, n, plain);
  setupChunk(SetupInputs{s, view, lanesCtx, vertices.data()}, 0, n, lanes);
  size_t k = 0, dropped = 0, droppedWide = 0, droppedBins = 0, keptSmall = 0, keptWide = 0, mismatches = 0;
  for (const SetupTri& t : plain.tris) {
    const bool small = t.px1 - t.px0 <= 1 && t.py1 - t.py0 <= 1;
    const EdgeFunctions f = t.edges();
    const bool thin = t.compact() && int64_t(f.b[2]) * f.a[1] - int64_t(f.a[2]) * f.b[1] < kThinArea;  // |area|
    if ((small || thin) && !coversSomeCentre(t)) {
      ++dropped;
      droppedWide += small ? 0 : 1;
      droppedBins +=
          size_t(t.px1 / kTileSize - t.px0 / kTileSize + 1) * size_t(t.py1 / kTileSize - t.py0 / kTileSize + 1);
      continue;
    }
    keptSmall += small ? 1 : 0;
    keptWide += !small && thin ? 1 : 0;
    if (k >= lanes.tris.size() || !sameRecord(t, lanes.tris[k])) ++mismatches;
    ++k;
  }
  EXPECT_EQ(mismatches, 0u);
  EXPECT_EQ(k, lanes.tris.size());
  EXPECT_GT(dropped, 1000u) << "the scene has many triangles that cover no centre";
  EXPECT_GT(keptSmall, 1000u) << "and many small ones that cover one";
  EXPECT_GT(droppedWide, 200u) << "slivers in boxes over 2 x 2 pixels that cover no centre";
  EXPECT_GT(keptWide, 60u) << "and thin compact triangles over 2 x 2 pixels that cover one";
  EXPECT_GT(droppedBins, dropped) << "some dropped boxes straddle a tile edge";
  EXPECT_EQ(lanes.binEntries.size() + droppedBins, plain.binEntries.size());
}

TEST(RasterLanes, Avx2LanesRunWhereTheCpuHasAvx2) {
  // sameRender's AVX2 renders take the AVX2 lanes only where Context::avx2 says so.
  RasterView view = screenView(64, 64);
  view.lanes = false;
  EXPECT_FALSE(makeContext(view).avx2) << "the plain path takes no lanes";
  view.lanes = true;
  view.avx2 = false;
  EXPECT_FALSE(makeContext(view).avx2);
  view.avx2 = true;
  EXPECT_EQ(makeContext(view).avx2, cpuHasAvx2());
  if (!cpuHasAvx2()) GTEST_SKIP() << "this CPU has no AVX2: the AVX2 lanes were not compared";
}

TEST(RasterLanes, FourPixelBarycentricsAreThePlainOnesBitForBit) {
  if (!cpuHasAvx2()) GTEST_SKIP() << "this CPU has no AVX2: perspectiveBarycentric4Avx2 cannot run";
  RasterView view = screenView(512, 512);
  view.lanes = false;
  const Context ctx = makeContext(view);
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> coord(-2000, 140000), pixel(0, 511);
  std::uniform_real_distribution<double> jitter(-0.5, 0.5);
  std::uniform_real_distribution<float> invW(0.01f, 4.0f);
  Chunk chunk;
  for (uint32_t tri = 0; chunk.tris.size() < 3000; ++tri) {
    Snapped v[3];
    const double x0 = coord(rng), y0 = coord(rng);
    for (int k = 0; k < 3; ++k) {
      v[k].fx = coord(rng);
      v[k].fy = coord(rng);
      v[k].ux = v[k].fx + jitter(rng);
      v[k].uy = v[k].fy + jitter(rng);
      v[k].invW = invW(rng);
      if (tri % 5 == 0) {  // unsnapped vertices on one line: the weights' sum is 0, the plain path's fallback
        v[k].ux = x0 + 1024.0 * k;
        v[k].uy = y0 + 512.0 * k;
        v[k].invW = 1.0f;  // the edge functions are exact integers summing to 0
      }
    }
    const glm::vec3 bary[3] = {{0.7f, 0.2f, 0.1f}, {0.1f, 0.8f, 0.1f}, {0.3f, 0.3f, 0.4f}};
    setupTriangle(v, tri % 7 == 0 ? bary : nullptr, tri, true, false, ctx, chunk);
  }
  std::uniform_int_distribution<size_t> pick(0, chunk.tris.size() - 1);
  int decided = 0, undecided = 0, differ = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    const SetupTri* t[4];
    const size_t first = pick(rng);
    for (int l = 0; l < 4; ++l) t[l] = &chunk.tris[trial % 3 ? pick(rng) : first];  // some groups share a winner
    const int x = pixel(rng), y = pixel(rng);
    glm::vec3 out[4];
    const int left = perspectiveBarycentric4Avx2(t, x, y, out);
    for (int l = 0; l < 4; ++l) {
      if (left & (1 << l)) {
        ++undecided;
        continue;
      }
      ++decided;
      const glm::vec3* clipBary = t[l]->clipped() ? &chunk.clipBary[t[l]->clipBaryIndex()] : nullptr;
      const glm::vec3 plain = perspectiveBarycentric(*t[l], clipBary, x + l, y);
      differ += !sameBytes(&plain, &out[l], sizeof plain);
    }
  }
  EXPECT_EQ(differ, 0) << "of " << decided << " lanes";
  EXPECT_GT(decided, 40000);
  EXPECT_GT(undecided, 10000) << "clipped and degenerate records are left to the plain path";
}

TEST(RasterLanes, SetUpRecordsHoldThePlainEdgeFunctionsAndVertices) {
  // The two-line record (SetupTri) stores A_0, A_1, B_0, B_1 and derives A_2, B_2: edges() against the plain
  // definition from the snapped vertices in set-up order (E_i opposite vertex i: A_i = p_y − q_y, B_i = q_x − p_x,
  // C_i = −(A_i·p_x + B_i·p_y) + topLeftBias for p, q the next two), with the resolve's fields (unsnapped
  // positions, 1/w, scene vertex order, winding) beside them. Unclipped records of a screen scene whose
  // triangles reach beyond the view (long edges: A_i, B_i of 2^14 and more).
  const int w = 200, h = 150;
  const Scene s = screenScene(w, h, 11);
  RasterView view = screenView(w, h);
  view.cullBackFaces = false;
  for (bool lanes : {false, true}) {
    view.lanes = lanes;
    const Context ctx = makeContext(view);
    std::vector<ClipVertex> vertices(s.positions.size());
    for (size_t i = 0; i < vertices.size(); ++i) transformVertex(s.positions[i], view.clipFromWorld, ctx, vertices[i]);
    Chunk chunk;
    setupChunk(SetupInputs{s, view, ctx, vertices.data()}, 0, static_cast<int64_t>(s.triangleCount()), chunk);
    int checked = 0, mismatches = 0, swapped = 0, back = 0, large = 0;
    for (const SetupTri& t : chunk.tris) {
      ASSERT_FALSE(t.clipped()) << "the screen scene lies inside the guard band";
      const Snapped* v[3];
      for (int i = 0; i < 3; ++i) v[i] = &vertices[s.indices[3 * size_t(t.triangle) + size_t(t.order(i))]].snapped;
      const EdgeFunctions f = t.edges();
      for (int i = 0; i < 3; ++i) {
        const Snapped& p = *v[(i + 1) % 3];
        const Snapped& q = *v[(i + 2) % 3];
        const int32_t a = p.fy - q.fy, b = q.fx - p.fx;
        const int64_t c = -(int64_t(a) * p.fx + int64_t(b) * p.fy) + topLeftBias(a, b);
        mismatches += (f.a[i] != a || f.b[i] != b || f.c[i] != c) ? 1 : 0;
        mismatches += sameBytes(&t.ux[i], &v[i]->ux, 8) && sameBytes(&t.uy[i], &v[i]->uy, 8) &&
                              sameBytes(&t.invW[i], &v[i]->invW, 4)
                          ? 0
                          : 1;
        large += std::abs(a) >= (1 << 14) || std::abs(b) >= (1 << 14) ? 1 : 0;
      }
      // Set-up order winds positive inside; the scene order's area sign says whether the back face is seen.
      const int64_t area = (int64_t(f.b[2]) * f.a[1] - int64_t(f.a[2]) * f.b[1]);
      mismatches += area <= 0 ? 1 : 0;
      swapped += t.swapped() ? 1 : 0;
      back += t.backFacing() ? 1 : 0;
      mismatches += t.backFacing() != t.swapped() ? 0 : 1;  // y-down positive area is the back face (setupTriangle)
      ++checked;
    }
    EXPECT_EQ(mismatches, 0) << (lanes ? "lanes" : "plain");
    EXPECT_GT(checked, 500);
    EXPECT_GT(swapped, 100);
    EXPECT_GT(back, 100);
    EXPECT_GT(large, 10);
  }
}

TEST(RasterLanes, CompactCoverageTestIsTheEdgeLoopsOverTheWholeBox) {
  // coversNoCentreCompact (and its AVX2 lanes) against every centre of the box through the 64-bit edge functions, for
  // compact records (vertices within 64 pixels) of random triangles: slivers, small and medium ones, some reaching past
  // the view's edges (clamped boxes), some with vertices on pixel centres (E = 0: the top-left rule decides).
  const int w = 300, h = 200;
  RasterView view = screenView(w, h);
  view.lanes = false;  // keep every record
  const Context ctx = makeContext(view);
  std::mt19937 rng(17);
  std::uniform_int_distribution<int> pos(-40 * 256, (w + 40) * 256), off(-60 * 256, 60 * 256), thin(-300, 300);
  Chunk chunk;
  for (uint32_t tri = 0; tri < 40000; ++tri) {
    Snapped v[3];
    v[0].fx = pos(rng);
    v[0].fy = pos(rng) % (h * 256 + 40 * 256);
    if (tri % 5 == 0) v[0].fx = v[0].fx / 256 * 256 + 128;  // on a pixel centre
    v[1].fx = v[0].fx + off(rng);
    v[1].fy = v[0].fy + off(rng);
    if (tri % 2 == 0) {  // a sliver: the third vertex near the edge v0 → v1
      v[2].fx = (v[0].fx + v[1].fx) / 2 + thin(rng);
      v[2].fy = (v[0].fy + v[1].fy) / 2 + thin(rng);
    } else {
      v[2].fx = v[0].fx + off(rng) / (1 + static_cast<int>(tri % 7));
      v[2].fy = v[0].fy + off(rng) / (1 + static_cast<int>(tri % 5));
    }
    for (Snapped& p : v) {
      p.ux = p.fx;
      p.uy = p.fy;
    }
    setupTriangle(v, nullptr, tri, true, false, ctx, chunk);
  }
  int compared = 0, empty = 0, covered = 0, mismatches = 0;
  for (const SetupTri& t : chunk.tris) {
    if (!t.compact() || (t.px1 - t.px0 <= 1 && t.py1 - t.py0 <= 1)) continue;
    const bool none = coversNoCentreCompact(t.edges(), t.px0, t.px1, t.py0, t.py1);
    mismatches += none == !coversSomeCentre(t) ? 0 : 1;
    if (cpuHasAvx2()) mismatches += coversNoCentreCompactAvx2(t.edges(), t.px0, t.px1, t.py0, t.py1) == none ? 0 : 1;
    (none ? empty : covered)++;
    ++compared;
  }
  EXPECT_EQ(mismatches, 0) << "of " << compared;
  EXPECT_GT(empty, 1000);
  EXPECT_GT(covered, 5000);
}
