// The rasterizer: watertightness (top-left rule, fixed point), near-plane clipping, perspective-correct
// interpolation, depth test, culling, alpha masks, determinism across thread counts.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/mat4x4.hpp>
#include <glm/gtc/constants.hpp>

#include "common/core/parallel.h"
#include "common/raster/gbuffer_render.h"
#include "common/raster/rasterizer.h"
#include "common/raster/rsm_render.h"
#include "common/scene/gltf_loader.h"
#include "common/scene/setup.h"
#include "tests/raster_test_scenes.h"

using namespace rsmref;
using test::addTriangle;

namespace {

Scene doubleSidedScene() {
  Scene s = test::emptyScene();
  s.materials[0].doubleSided = true;
  return s;
}

// NDC of the continuous pixel coordinate (px, py) (pixel i's centre at i + 0.5).
glm::vec2 ndcOf(double px, double py, int w, int h) {
  return glm::vec2(static_cast<float>(2.0 * px / w - 1.0), static_cast<float>(1.0 - 2.0 * py / h));
}

struct CoverageCounts {
  int zero = 0, multiple = 0;
};
CoverageCounts countCoverage(const Scene& scene, const RasterView& base) {
  RasterView view = base;
  view.countCoverage = true;
  const VisibilityBuffer vb = rasterize(scene, view);
  CoverageCounts c;
  for (uint32_t k : vb.coverage) {
    if (k == 0) ++c.zero;
    if (k > 1) ++c.multiple;
  }
  return c;
}

RasterView orthoView(int w, int h) {
  RasterView v;
  v.clipFromWorld = glm::mat4(1.0f);  // world x, y are NDC; z in [−1, 1]
  v.width = w;
  v.height = h;
  v.projection = Projection::Orthographic;
  return v;
}

}  // namespace

// Grid vertices exactly on pixel centres: every shared edge (horizontal, vertical, both diagonals) passes
// through pixel centres, so only the top-left rule decides who owns them.
// The loader welds corners with identical attributes (mesh_weld.cpp, weldVertices), which sends such scenes
// down the rasterizer's shared-vertex path instead of its per-triangle one: the RSM and the G-buffer must be the
// same bits as for the same scene with a vertex per corner.
TEST(RasterVertexSharing, WeldedAndPerCornerVerticesGiveTheSameBuffers) {
  const Scene welded = loadGltf(std::string(RSMREF_SOURCE_DIR) + "/data/cornell-box/cornell-box.gltf");
  ASSERT_LT(welded.positions.size(), welded.indices.size() / 2) << "expected the loader to weld the box's corners";
  Scene corners = welded;
  corners.positions.clear();
  corners.normals.clear();
  corners.texcoords.clear();
  for (size_t i = 0; i < welded.indices.size(); ++i) {
    const uint32_t v = welded.indices[i];
    corners.positions.push_back(welded.positions[v]);
    corners.normals.push_back(welded.normals[v]);
    corners.texcoords.push_back(welded.texcoords[v]);
    corners.indices[i] = static_cast<uint32_t>(i);
  }
  RsmOptions ro;
  ro.size = 64;
  const Light& light = welded.lights.at(0);
  const Rsm a = renderRsm(welded, light, ro), b = renderRsm(corners, light, ro);
  auto same = [](const auto& x, const auto& y) {
    return x.size() == y.size() && std::memcmp(x.data(), y.data(), x.size() * sizeof(x[0])) == 0;
  };
  EXPECT_TRUE(same(a.pWorld, b.pWorld) && same(a.nWorld, b.nWorld) && same(a.flux, b.flux) && same(a.depth, b.depth) &&
              same(a.area, b.area) && same(a.valid, b.valid));
  // The glTF camera, and one close to a wall with a wide field of view: triangles crossing the near plane and
  // vertices behind the camera (clipped, through processTriangle), and many outside the view.
  Camera cameras[2] = {resolveCamera(welded, CameraOverrides{}), resolveCamera(welded, CameraOverrides{})};
  cameras[1].eye = welded.bounds.lower + glm::vec3(0.02f, 0.5f, 0.5f) * welded.bounds.diagonal();
  cameras[1].target = cameras[1].eye + glm::vec3(0.3f, 0.1f, 1.0f);
  cameras[1].yfov = 2.6f;
  cameras[1].znear = 1e-3f;
  for (Camera& camera : cameras) {
    camera.width = 96;
    camera.height = 80;
    const GBuffer ga = renderGBuffer(welded, camera, a, GBufferOptions{}),
                  gb = renderGBuffer(corners, camera, b, GBufferOptions{});
    EXPECT_TRUE(same(ga.pWorld, gb.pWorld) && same(ga.nWorld, gb.nWorld) && same(ga.albedo, gb.albedo) &&
                same(ga.depth, gb.depth) && same(ga.shadowDensity, gb.shadowDensity) && same(ga.valid, gb.valid));
    size_t validPixels = 0;
    for (uint8_t v : ga.valid) validPixels += v;
    EXPECT_GT(validPixels, ga.pixelCount() / 2);
  }
  size_t validTexels = 0;
  for (uint8_t v : a.valid) validTexels += v;
  EXPECT_GT(validTexels, a.texelCount() / 2);
}

TEST(RasterWatertight, GridThroughPixelCentresCoversEveryPixelOnce) {
  const int w = 64, h = 64;
  Scene s = doubleSidedScene();
  const int lo = -3, hi = 19, step = 4;  // grid lines every 4 pixels, beyond the screen on every side
  const int n = hi - lo + 1;
  for (int j = lo; j <= hi; ++j)
    for (int i = lo; i <= hi; ++i) {
      const glm::vec2 p = ndcOf(step * i + 0.5, step * j + 0.5, w, h);
      s.positions.push_back(glm::vec3(p, 0.0f));
      s.normals.push_back(glm::vec3(0, 0, 1));
    }
  for (int j = 0; j + 1 < n; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      const uint32_t a = j * n + i, b = a + 1, c = a + n + 1, d = a + n;
      if ((i + j) % 2)
        s.indices.insert(s.indices.end(), {a, b, c, a, c, d});
      else
        s.indices.insert(s.indices.end(), {a, b, d, b, c, d});
      s.triangleMaterial.insert(s.triangleMaterial.end(), {0, 0});
    }
  test::finishScene(s);
  const CoverageCounts c = countCoverage(s, orthoView(w, h));
  EXPECT_EQ(c.zero, 0) << "cracks";
  EXPECT_EQ(c.multiple, 0) << "double coverage";
}

// A jittered grid with random diagonals (irregular triangles, slivers) and some vertices snapped onto pixel
// centres, under orthographic and perspective projections.
TEST(RasterWatertight, JitteredGridCoversEveryPixelOnce) {
  std::mt19937 rng(7);
  // Jitter and snapping stay small enough that the mesh never folds over (checked below).
  std::uniform_real_distribution<float> jitter(-0.15f, 0.15f);
  const int w = 96, h = 80, n = 21;
  Scene s = doubleSidedScene();
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const bool border = i == 0 || j == 0 || i == n - 1 || j == n - 1;
      const float cell = 2.6f / (n - 1);
      glm::vec2 p(-1.3f + cell * i, -1.3f + cell * j);
      if (!border) p += cell * glm::vec2(jitter(rng), jitter(rng));
      if (!border && (i * 7 + j * 3) % 5 == 0) {  // exactly on a pixel centre
        const double px = std::floor((p.x + 1.0) * 0.5 * w) + 0.5, py = std::floor((1.0 - p.y) * 0.5 * h) + 0.5;
        p = ndcOf(px, py, w, h);
      }
      s.positions.push_back(glm::vec3(p, 0.0f));
      s.normals.push_back(glm::vec3(0, 0, 1));
    }
  for (int j = 0; j + 1 < n; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      const uint32_t a = j * n + i, b = a + 1, c = a + n + 1, d = a + n;
      if (rng() & 1)
        s.indices.insert(s.indices.end(), {a, b, c, a, c, d});
      else
        s.indices.insert(s.indices.end(), {a, b, d, b, c, d});
      s.triangleMaterial.insert(s.triangleMaterial.end(), {0, 0});
    }
  test::finishScene(s);
  for (size_t t = 0; t < s.triangleCount(); ++t) {
    const glm::vec3 a = s.positions[s.indices[3 * t]], b = s.positions[s.indices[3 * t + 1]],
                    c = s.positions[s.indices[3 * t + 2]];
    ASSERT_GT(glm::cross(b - a, c - a).z, 0.0f) << "the jittered mesh folds at triangle " << t;
  }
  CoverageCounts c = countCoverage(s, orthoView(w, h));
  EXPECT_EQ(c.zero, 0);
  EXPECT_EQ(c.multiple, 0);

  // The same mesh as a tilted plane seen in perspective.
  Scene tilted = s;
  for (auto& p : tilted.positions) p = glm::vec3(p.x * 3.0f, p.y * 3.0f, -4.0f + 0.8f * p.x + 0.5f * p.y);
  test::finishScene(tilted);
  RasterView pv;
  pv.clipFromWorld = glm::perspective(0.9f, float(w) / h, 0.1f, 20.0f);
  pv.width = w;
  pv.height = h;
  c = countCoverage(tilted, pv);
  EXPECT_EQ(c.zero, 0);
  EXPECT_EQ(c.multiple, 0);
}

// Many triangles sharing one vertex: a 1024-triangle fan around a pixel centre, and 20000 slivers
// (0.06 pixel wide, hundreds of pixels long) sharing a vertex off-screen.
TEST(RasterWatertight, FansAndSliversCoverEveryPixelOnce) {
  const int w = 64, h = 64;
  {
    Scene s = doubleSidedScene();
    const glm::vec2 centre = ndcOf(20.5, 33.5, w, h);
    const int k = 1024;
    for (int i = 0; i < k; ++i) {
      const double a0 = 2.0 * glm::pi<double>() * i / k, a1 = 2.0 * glm::pi<double>() * (i + 1) / k;
      addTriangle(s, glm::vec3(centre, 0), glm::vec3(centre + 4.0f * glm::vec2(std::cos(a0), std::sin(a0)), 0),
                  glm::vec3(centre + 4.0f * glm::vec2(std::cos(a1), std::sin(a1)), 0));
    }
    // addTriangle duplicates vertices: shared positions, not shared indices, must snap identically too.
    test::finishScene(s);
    const CoverageCounts c = countCoverage(s, orthoView(w, h));
    EXPECT_EQ(c.zero, 0);
    EXPECT_EQ(c.multiple, 0);
  }
  {
    Scene s = doubleSidedScene();
    const glm::vec3 apex(-3.0f, 0.1f, 0.0f);
    const int k = 20000;
    s.positions.push_back(apex);
    s.normals.push_back(glm::vec3(0, 0, 1));
    for (int i = 0; i <= k; ++i) {
      s.positions.push_back(glm::vec3(3.0f, -40.0f + 80.0f * i / k, 0.0f));
      s.normals.push_back(glm::vec3(0, 0, 1));
    }
    for (uint32_t i = 0; i < static_cast<uint32_t>(k); ++i) {
      s.indices.insert(s.indices.end(), {0u, i + 1, i + 2});
      s.triangleMaterial.push_back(0);
    }
    test::finishScene(s);
    const CoverageCounts c = countCoverage(s, orthoView(w, h));
    EXPECT_EQ(c.zero, 0);
    EXPECT_EQ(c.multiple, 0);
  }
}

// A floor quad that starts behind the camera: its visible part is exactly the set of pixel rays that hit the
// floor between the near plane and the quad's far edge within its width.
TEST(RasterClipping, NearPlaneCrossingMatchesAnalyticVisiblePart) {
  const int w = 128, h = 96;
  const float tanHalf = 0.5f, aspect = float(w) / h, near = 3.0f, far = 100.0f;
  const float floorY = -1.0f, halfWidth = 4.0f, zBack = 5.0f, zFront = -50.0f;
  Scene s = test::emptyScene();
  test::addQuadGrid(s, {-halfWidth, floorY, zBack}, {halfWidth, floorY, zBack}, {-halfWidth, floorY, zFront}, 1);
  // A wall crossing the near plane obliquely, in front of everything on the left.
  addTriangle(s, {-6.0f, -2.0f, 2.0f}, {-0.5f, -2.0f, -8.0f}, {-0.5f, 3.0f, -8.0f});
  s.materials[0].doubleSided = true;
  test::finishScene(s);
  RasterView view;
  view.clipFromWorld = glm::perspective(2.0f * std::atan(tanHalf), aspect, near, far);
  view.width = w;
  view.height = h;
  const VisibilityBuffer vb = rasterize(s, view);

  auto covered = [&](double px, double py) {
    const double nx = 2.0 * px / w - 1.0, ny = 1.0 - 2.0 * py / h;
    const glm::dvec3 dir(nx * tanHalf * aspect, ny * tanHalf, -1.0);  // eye-space ray, z = −1 at t = 1
    bool hit = false;
    if (dir.y < 0.0) {  // floor: t = depth along −z
      const double t = floorY / dir.y;
      const glm::dvec3 p = dir * t;
      hit |= t >= near && t <= far && std::abs(p.x) <= halfWidth && p.z >= zFront && p.z <= zBack;
    }
    // wall: plane through the three vertices, inside the triangle
    const glm::dvec3 a(-6, -2, 2), b(-0.5, -2, -8), c(-0.5, 3, -8);
    const glm::dvec3 nrm = glm::cross(b - a, c - a);
    const double denom = glm::dot(nrm, dir);
    if (std::abs(denom) > 1e-12) {
      const double t = glm::dot(nrm, a) / denom;
      const glm::dvec3 p = dir * t;
      const double e0 = glm::dot(glm::cross(b - a, p - a), nrm), e1 = glm::dot(glm::cross(c - b, p - b), nrm),
                   e2 = glm::dot(glm::cross(a - c, p - c), nrm);
      hit |= t >= near && t <= far && e0 >= 0 && e1 >= 0 && e2 >= 0;
    }
    return hit;
  };
  int compared = 0, ambiguous = 0, mismatched = 0, visible = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const bool c = covered(x + 0.5, y + 0.5);
      const double e = 0.01;  // pixel centres within 1/100 pixel of a boundary may go either way
      if (covered(x + 0.5 - e, y + 0.5) != c || covered(x + 0.5 + e, y + 0.5) != c ||
          covered(x + 0.5, y + 0.5 - e) != c || covered(x + 0.5, y + 0.5 + e) != c) {
        ++ambiguous;
        continue;
      }
      ++compared;
      visible += c;
      if (c != (vb.triangle[vb.index(x, y)] != kNoTriangle)) ++mismatched;
    }
  EXPECT_EQ(mismatched, 0) << "of " << compared << " pixels (" << ambiguous << " on a boundary skipped)";
  EXPECT_LT(ambiguous, w * h / 100);
  EXPECT_GT(visible, w * h / 4);
  EXPECT_LT(visible, compared - w * h / 8);  // the clipped-away rows at the bottom are really empty
}

// Vertices placed exactly on the fixed-point grid, so that the rasterized triangle is the true one: the
// interpolated world position must be the pixel ray's intersection with the triangle's plane, and a uv that is
// an affine function of world position must interpolate to that function (perspective-correct, not affine in
// screen space).
TEST(RasterInterpolation, PerspectiveCorrectAgainstRayPlaneIntersection) {
  const int w = 256, h = 200;
  const float yfov = 0.9f, aspect = float(w) / h;
  const glm::vec3 eye(0.3f, 1.2f, 2.0f);
  const glm::mat4 cameraFromWorld = glm::lookAt(eye, glm::vec3(-0.2f, 0.1f, -3.0f), glm::vec3(0, 1, 0));
  const glm::mat4 worldFromCamera = glm::inverse(cameraFromWorld);
  const double tanHalf = std::tan(0.5 * yfov);
  auto unproject = [&](double px, double py, double depth) {
    const double nx = 2.0 * px / w - 1.0, ny = 1.0 - 2.0 * py / h;
    const glm::vec4 pEye(float(nx * tanHalf * aspect * depth), float(ny * tanHalf * depth), float(-depth), 1.0f);
    return glm::vec3(worldFromCamera * pEye);
  };
  Scene s = test::emptyScene();
  s.materials[0].doubleSided = true;
  const glm::vec3 p0 = unproject(-10, -20, 2.0), p1 = unproject(300, 40, 5.0), p2 = unproject(100, 290, 9.0);
  addTriangle(s, p0, p1, p2);
  test::finishScene(s);
  for (int i = 0; i < 3; ++i) s.texcoords[i] = glm::vec2(s.positions[i].x, s.positions[i].z);
  RasterView view;
  view.clipFromWorld = glm::perspective(yfov, aspect, 0.1f, 50.0f) * cameraFromWorld;
  view.width = w;
  view.height = h;
  const VisibilityBuffer vb = rasterize(s, view);

  const glm::dvec3 a(p0), b(p1), c(p2), nrm = glm::cross(b - a, c - a);
  int checked = 0;
  double worstP = 0.0, worstUv = 0.0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const size_t i = vb.index(x, y);
      if (vb.triangle[i] == kNoTriangle) continue;
      const glm::dvec3 o(eye);
      const glm::dvec3 target(unproject(x + 0.5, y + 0.5, 1.0));
      const glm::dvec3 dir = target - o;
      const double t = glm::dot(nrm, a - o) / glm::dot(nrm, dir);
      const glm::dvec3 expected = o + t * dir;
      const SurfacePoint sp = interpolateSurface(s, vb.triangle[i], vb.barycentric[i]);
      worstP = std::max(worstP, glm::length(glm::dvec3(sp.pWorld) - expected) / glm::length(expected));
      const glm::dvec2 uvExpected(expected.x, expected.z);
      worstUv = std::max(worstUv, glm::length(glm::dvec2(sp.uv) - uvExpected) / std::max(1.0, glm::length(uvExpected)));
      ++checked;
    }
  EXPECT_GT(checked, w * h / 4);
  EXPECT_LT(worstP, 1e-5);
  EXPECT_LT(worstUv, 1e-5);
}

// Two interpenetrating triangles: each pixel shows the nearer one (analytic depths), in either submission order.
TEST(RasterDepth, NearerSurfaceWinsInEitherOrder) {
  const int w = 96, h = 96;
  const glm::mat4 proj = glm::perspective(1.0f, 1.0f, 0.5f, 20.0f);
  for (int order = 0; order < 2; ++order) {
    Scene s = test::emptyScene();
    s.materials[0].doubleSided = true;
    const glm::vec3 A[3] = {{-3, -3, -3}, {3, -3, -5}, {0, 3, -4}};
    const glm::vec3 B[3] = {{-3, -3, -5}, {3, -3, -3}, {0, 3, -4.5f}};
    if (order == 0) {
      addTriangle(s, A[0], A[1], A[2]);
      addTriangle(s, B[0], B[1], B[2]);
    } else {
      addTriangle(s, B[0], B[1], B[2]);
      addTriangle(s, A[0], A[1], A[2]);
    }
    test::finishScene(s);
    RasterView view;
    view.clipFromWorld = proj;
    view.width = w;
    view.height = h;
    const VisibilityBuffer vb = rasterize(s, view);
    int checked = 0, wrong = 0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const size_t i = vb.index(x, y);
        if (vb.triangle[i] == kNoTriangle) continue;
        const SurfacePoint sp = interpolateSurface(s, vb.triangle[i], vb.barycentric[i]);
        const glm::vec3 dir = glm::normalize(sp.pWorld);
        // depth of the other triangle's plane along the same ray
        const uint32_t other = 1 - vb.triangle[i];
        const glm::vec3 q0 = s.positions[3 * other], q1 = s.positions[3 * other + 1], q2 = s.positions[3 * other + 2];
        const glm::vec3 n = glm::cross(q1 - q0, q2 - q0);
        const float tOther = glm::dot(n, q0) / glm::dot(n, dir);
        const float tMine = glm::length(sp.pWorld);
        // is the other triangle there at all (inside its edges)?
        const glm::vec3 p = dir * tOther;
        const bool inside = glm::dot(glm::cross(q1 - q0, p - q0), n) >= 0 &&
                            glm::dot(glm::cross(q2 - q1, p - q1), n) >= 0 &&
                            glm::dot(glm::cross(q0 - q2, p - q2), n) >= 0;
        if (!inside || std::abs(tOther - tMine) < 1e-3f) continue;
        ++checked;
        if (tOther < tMine) ++wrong;
      }
    EXPECT_GT(checked, 1000);
    EXPECT_EQ(wrong, 0) << "order " << order;
  }
}

TEST(RasterCulling, SingleSidedBackFacesCulledDoubleSidedFlagged) {
  Scene s = test::emptyScene();
  Material twoSided = s.materials[0];
  twoSided.doubleSided = true;
  s.materials.push_back(twoSided);
  // Left: front-facing (CCW seen from +z), single-sided. Middle: back-facing single-sided. Right: back-facing
  // double-sided.
  addTriangle(s, {-0.9f, -0.5f, 0}, {-0.4f, -0.5f, 0}, {-0.65f, 0.5f, 0}, 0);
  // (The copies are shifted by whole pixels, 20 and 40, so they cover the same number of pixels.)
  addTriangle(s, {-0.275f, -0.5f, 0}, {-0.025f, 0.5f, 0}, {0.225f, -0.5f, 0}, 0);
  addTriangle(s, {0.35f, -0.5f, 0}, {0.6f, 0.5f, 0}, {0.85f, -0.5f, 0}, 1);
  test::finishScene(s);
  const VisibilityBuffer vb = rasterize(s, orthoView(64, 32));
  int seen[3] = {0, 0, 0}, backFlags[3] = {0, 0, 0};
  for (size_t i = 0; i < vb.pixelCount(); ++i)
    if (vb.triangle[i] != kNoTriangle) {
      ++seen[vb.triangle[i]];
      backFlags[vb.triangle[i]] += vb.backFacing[i];
    }
  EXPECT_GT(seen[0], 50);
  EXPECT_EQ(backFlags[0], 0);
  EXPECT_EQ(seen[1], 0);
  EXPECT_EQ(seen[2], seen[0]);
  EXPECT_EQ(backFlags[2], seen[2]);
  RasterView noCull = orthoView(64, 32);
  noCull.cullBackFaces = false;
  const VisibilityBuffer all = rasterize(s, noCull);
  int middle = 0;
  for (uint32_t t : all.triangle) middle += t == 1;
  EXPECT_EQ(middle, seen[0]);
}

// A MASK material whose texture's alpha is 0 on the left half: the quad behind shows through there.
TEST(RasterAlphaMask, MaskedTexelsDiscardFragments) {
  const int w = 64, h = 32;
  Scene s = test::emptyScene();
  Texture tex;
  tex.width = 2;
  tex.height = 1;
  tex.texels = {glm::vec4(1, 1, 1, 0), glm::vec4(1, 1, 1, 1)};
  tex.wrapS = tex.wrapT = WrapMode::ClampToEdge;
  s.textures.push_back(tex);
  Material masked = s.materials[0];
  masked.baseColorTexture = 0;
  masked.alphaMode = AlphaMode::Mask;
  masked.alphaCutoff = 0.5f;
  s.materials.push_back(masked);
  // Back quad at z = 0.5, front masked quad at z = −0.5 (orthographic: the key is z_ndc = z, smaller is nearer).
  test::addQuadGrid(s, {-1, -1, 0.5f}, {1, -1, 0.5f}, {-1, 1, 0.5f}, 1, 0);
  test::addQuadGrid(s, {-1, -1, -0.5f}, {1, -1, -0.5f}, {-1, 1, -0.5f}, 1, 1);
  test::finishScene(s);
  // uv = (u from x, v from y) on the front quad.
  for (size_t v = 4; v < 8; ++v)
    s.texcoords[v] = glm::vec2((s.positions[v].x + 1) * 0.5f, (1 - s.positions[v].y) * 0.5f);
  const VisibilityBuffer vb = rasterize(s, orthoView(w, h));
  // Bilinear alpha = clamp((u − 0.25)/0.5): ≥ 0.5 exactly for u ≥ 0.5, i.e. the right half of the screen.
  int wrong = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      if (x == w / 2 - 1 || x == w / 2) continue;
      const bool front = vb.triangle[vb.index(x, y)] >= 2;
      if (front != (x >= w / 2)) ++wrong;
    }
  EXPECT_EQ(wrong, 0);
}

TEST(RasterDeterminism, OneAndTwoThreadsBitIdentical) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-3.0f, 3.0f);
  Scene s = test::emptyScene();
  for (int i = 0; i < 30000; ++i) {
    const glm::vec3 c(u(rng), u(rng), -6.0f + u(rng));
    addTriangle(s, c, c + 0.3f * glm::vec3(u(rng), u(rng), u(rng)), c + 0.3f * glm::vec3(u(rng), u(rng), u(rng)));
  }
  test::finishScene(s);
  RasterView view;
  view.clipFromWorld = glm::perspective(1.2f, 1.0f, 1.0f, 20.0f);  // near plane cuts many triangles
  view.width = 300;
  view.height = 300;
  view.cullBackFaces = true;
  VisibilityBuffer one, two;
  {
    ThreadLimit limit(1);
    one = rasterize(s, view);
  }
  {
    ThreadLimit limit(2);
    two = rasterize(s, view);
  }
  ASSERT_EQ(one.triangle, two.triangle);
  EXPECT_EQ(0, std::memcmp(one.barycentric.data(), two.barycentric.data(), one.barycentric.size() * sizeof(glm::vec3)));
  EXPECT_EQ(one.backFacing, two.backFacing);
  int covered = 0;
  for (uint32_t t : one.triangle) covered += t != kNoTriangle;
  EXPECT_GT(covered, 300 * 300 / 2);
}
