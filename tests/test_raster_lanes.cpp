// The rasterizer's four-wide accelerators against its plain scalar path (issue 19): prefilter4 and
// prefilterShared4 decide as prefilterTriangle does and give the same snapped vertices (so the same set-up
// values), transformVertices4 gives transformVertex's bits, and whole renders with RasterView::lanes on and
// off are the same bits. Scenes: random triangles around the view (many crossing the near plane or behind the
// camera), degenerate ones (repeated and collinear vertices), edge-on ones (in planes through the eye), huge
// ones beyond the guard band, and non-finite vertices; views along and against every axis and oblique, in
// perspective and orthographic projection, at sizes that are not multiples of four or of the tile.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>

#include "common/raster/raster_setup.h"
#include "common/raster/raster_setup_lanes.h"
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
  if (!sameBytes(&a.clip, &b.clip, sizeof a.clip) || a.outcode != b.outcode || a.viewCode != b.viewCode) return false;
  return a.outcode != 0 || sameBytes(&a.snapped, &b.snapped, sizeof(Snapped));
}

struct Tally {
  int drop = 0, setup = 0, slow = 0, mismatches = 0;
  void add(Prefilter p) { (p == Prefilter::Drop ? drop : p == Prefilter::Setup ? setup : slow)++; }
};

Prefilter laneAnswer(const Batch4& b, int lane) {
  if (b.slow & (1 << lane)) return Prefilter::Slow;
  return b.setup & (1 << lane) ? Prefilter::Setup : Prefilter::Drop;
}

// One batch's four lanes against prefilterTriangle on the vertices v (three per triangle).
void compareBatch(const Batch4& b, const ClipVertex* const v[4][3], const Context& ctx, Tally& t) {
  for (int lane = 0; lane < 4; ++lane) {
    Snapped s[3];
    const Prefilter scalar = prefilterTriangle(v[lane], ctx, s);
    t.add(scalar);
    if (laneAnswer(b, lane) != scalar)
      ++t.mismatches;
    else if (scalar == Prefilter::Setup && !sameBytes(s, b.s[lane], sizeof s))
      ++t.mismatches;
  }
}

Tally comparePerCorner(const Scene& s, const RasterView& view) {
  const Context ctx = makeContext(view);
  Tally t;
  for (size_t tri = 0; tri + 4 <= s.triangleCount(); tri += 4) {
    Batch4 batch;
    prefilter4(s, static_cast<int64_t>(tri), view.clipFromWorld, ctx, batch);
    ClipVertex local[4][3];
    const ClipVertex* v[4][3];
    for (int l = 0; l < 4; ++l)
      for (int k = 0; k < 3; ++k) {
        transformVertex(s.positions[s.indices[3 * (tri + l) + k]], view.clipFromWorld, ctx, local[l][k]);
        v[l][k] = &local[l][k];
      }
    compareBatch(batch, v, ctx, t);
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
  for (size_t tri = 0; tri + 4 <= s.triangleCount(); tri += 4) {
    Batch4 batch;
    prefilterShared4(s, static_cast<int64_t>(tri), scalar.data(), ctx, batch);
    const ClipVertex* v[4][3];
    for (int l = 0; l < 4; ++l)
      for (int k = 0; k < 3; ++k) v[l][k] = &scalar[s.indices[3 * (tri + l) + k]];
    compareBatch(batch, v, ctx, t);
  }
  return t;
}

::testing::AssertionResult sameRender(const Scene& s, RasterView view) {
  view.lanes = true;
  const VisibilityBuffer fast = rasterize(s, view);
  view.lanes = false;
  const VisibilityBuffer plain = rasterize(s, view);
  size_t covered = 0;
  for (uint32_t t : plain.triangle) covered += t != kNoTriangle;
  if (fast.triangle != plain.triangle) return ::testing::AssertionFailure() << "triangle ids differ";
  if (!sameBytes(fast.barycentric.data(), plain.barycentric.data(), plain.barycentric.size() * sizeof(glm::vec3)))
    return ::testing::AssertionFailure() << "barycentrics differ";
  if (fast.backFacing != plain.backFacing) return ::testing::AssertionFailure() << "back-facing flags differ";
  if (covered < plain.pixelCount() / 20)
    return ::testing::AssertionFailure() << "only " << covered << " pixels covered";
  return ::testing::AssertionSuccess();
}

}  // namespace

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
