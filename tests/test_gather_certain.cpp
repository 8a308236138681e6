// Certain visibility (reference/gather/certain_visibility.h): the hull test is a proof (a triangle in or near the
// hull is never passed as clear), and a gather that skips the proven rays gives the bits of one that casts them
// all, with exactly the same rays occluded.
#include <cstring>

#include <gtest/gtest.h>

#include "common/raster/gbuffer_render.h"
#include "common/raster/light_rsms.h"
#include "common/scene/gltf_loader.h"
#include "common/scene/setup.h"
#include "reference/gather/certain_visibility.h"
#include "reference/gather/gather.h"
#include "reference/gather/gather_set.h"
#include "tests/support.h"
#include "tests/test_gather_fixtures.h"

namespace rsmref {
namespace {

bool sameBits(const std::vector<glm::vec3>& a, const std::vector<glm::vec3>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(glm::vec3)) == 0;
}

// A flat box: the points of a square of side 0.2 at height y (normal +y or −y).
OrientedBox flatBox(float x, float y, float z, const glm::vec3& normal) {
  const std::vector<glm::vec3> p = {{x, y, z}, {x + 0.2f, y, z}, {x, y, z + 0.2f}, {x + 0.2f, y, z + 0.2f}};
  return orientedBoxOf(p.data(), p.size(), normal);
}

// A scene of one triangle (and a far anchor that fixes the scene's size, hence the margin).
Scene oneTriangle(const glm::vec3& a, const glm::vec3& b, const glm::vec3& c) {
  Scene s;
  for (const glm::vec3& p : {a, b, c}) {
    s.positions.push_back(p);
    s.bounds.extend(p);
  }
  for (uint32_t i : {0u, 1u, 2u}) s.indices.push_back(i);
  s.triangleMaterial.push_back(0);
  s.materials.push_back(Material{});
  s.bounds.extend(glm::vec3(-1.0f));
  s.bounds.extend(glm::vec3(2.0f));
  return s;
}

TEST(CertainVisibility, ATriangleBetweenTheBoxesIsNotClear) {
  const OrientedBox floor = flatBox(0.1f, 0.01f, 0.1f, {0, 1, 0}), ceiling = flatBox(0.6f, 0.99f, 0.6f, {0, -1, 0});
  // A small triangle on the segment between the boxes' centres (0.2, 0.01, 0.2) and (0.7, 0.99, 0.7).
  const Scene s = oneTriangle({0.44f, 0.5f, 0.44f}, {0.47f, 0.5f, 0.44f}, {0.44f, 0.5f, 0.47f});
  EXPECT_FALSE(TriangleTree(s).hullClear(floor, ceiling));
}

TEST(CertainVisibility, ATriangleBesideTheHullIsClear) {
  const OrientedBox floor = flatBox(0.1f, 0.01f, 0.1f, {0, 1, 0}), ceiling = flatBox(0.6f, 0.99f, 0.6f, {0, -1, 0});
  // Beside the hull: at x = 0.9 for z near 0.1 the hull is at most x ≈ 0.3 + 0.5·(y − 0.01)/0.98 < 0.9 at y = 0.5.
  const Scene s = oneTriangle({0.9f, 0.5f, 0.05f}, {0.95f, 0.5f, 0.05f}, {0.9f, 0.55f, 0.05f});
  EXPECT_TRUE(TriangleTree(s).hullClear(floor, ceiling));
  // The surface the floor points were lifted from (y = 0, 0.01 below them: far more than the margin) is clear.
  const Scene below = oneTriangle({-1, 0, -1}, {3, 0, -1}, {-1, 0, 3});
  EXPECT_TRUE(TriangleTree(below).hullClear(floor, ceiling));
}

TEST(CertainVisibility, ATriangleWithinTheMarginIsNotClear) {
  const OrientedBox floor = flatBox(0.1f, 0.01f, 0.1f, {0, 1, 0}), ceiling = flatBox(0.6f, 0.99f, 0.6f, {0, -1, 0});
  Scene s = oneTriangle({-1, 0, -1}, {3, 0, -1}, {-1, 0, 3});
  const double margin = TriangleTree(s).margin();
  // The same plane raised to half the margin below the floor points: closer than the margin, so not clear.
  const float y = 0.01f - static_cast<float>(0.5 * margin);
  s = oneTriangle({-1, y, -1}, {3, y, -1}, {-1, y, 3});
  EXPECT_FALSE(TriangleTree(s).hullClear(floor, ceiling));
}

TEST(CertainVisibility, AnEmptySceneIsClearAndAnEmptyBoxIsNot) {
  Scene empty;
  const OrientedBox floor = flatBox(0.1f, 0.01f, 0.1f, {0, 1, 0}), ceiling = flatBox(0.6f, 0.99f, 0.6f, {0, -1, 0});
  EXPECT_TRUE(TriangleTree(empty).hullClear(floor, ceiling));
  EXPECT_FALSE(TriangleTree(empty).hullClear(OrientedBox{}, ceiling));
}

TEST(CertainVisibility, ATiltedBoxHoldsItsPoints) {
  const glm::vec3 n = glm::normalize(glm::vec3(0.3f, 1.0f, -0.2f));
  const std::vector<glm::vec3> p = {{0, 0, 0}, {1, 0.2f, 0.3f}, {-0.5f, 2, 1}, {0.1f, -0.4f, 0.7f}};
  const OrientedBox box = orientedBoxOf(p.data(), p.size(), n);
  for (const glm::vec3& q : p)
    for (int k = 0; k < 3; ++k) EXPECT_LE(std::abs(glm::dot(glm::dvec3(q) - box.centre, box.axis[k])), box.half[k]);
  EXPECT_NEAR(glm::dot(box.axis[0], glm::normalize(glm::dvec3(n))), 1.0, 1e-12);
}

void expectSameAnswerWithFewerRays(const GatherResult& proven, const GatherResult& cast) {
  ASSERT_TRUE(proven.complete && cast.complete);
  EXPECT_TRUE(sameBits(proven.eInd, cast.eInd));
  EXPECT_TRUE(sameBits(proven.eIndNoVis, cast.eIndNoVis));
  EXPECT_EQ(cast.counters.raysCertain, 0u);
  EXPECT_EQ(proven.counters.raysCast + proven.counters.raysCertain, cast.counters.raysCast);
  // Every proven ray was unoccluded: the occluded ones are all still cast, and found.
  EXPECT_EQ(proven.counters.raysOccluded, cast.counters.raysOccluded);
  EXPECT_EQ(proven.counters.culled, cast.counters.culled);
}

// An emitter square over a receiver square with a blocker between them (as the determinism test's).
TEST(CertainVisibility, ASkippedRayChangesNoBitUnderABlocker) {
  Scene scene;
  test::addQuad(scene, {0, 0, 1}, {1, 0, 0}, {0, 0, -1});                // receiver, +y
  test::addQuad(scene, {0, 1, 0}, {1, 0, 0}, {0, 0, 1});                 // emitter, −y
  test::addQuad(scene, {0.3f, 0.5f, 0.3f}, {0.3f, 0, 0}, {0, 0, 0.3f});  // blocker
  const Rsm rsm =
      test::makeRsm(test::squareEmitter({0, 1, 0}, {1, 0, 0}, {0, 0, 1}, 1.0f, 20, {0, -1, 0}, {1.0f, 0.5f, 0.25f}));
  const GBuffer gbuffer = test::squareReceiver({0, 0, 0}, {1, 0, 0}, {0, 0, 1}, 1.0f, 40, {0, 1, 0});
  EmbreeScene embree(scene);
  GatherOptions options;
  options.tileSize = 8;
  const GatherResult proven = gatherReference(embree, rsm, gbuffer, options);
  options.certainVisibility = false;
  const GatherResult cast = gatherReference(embree, rsm, gbuffer, options);
  expectSameAnswerWithFewerRays(proven, cast);
  EXPECT_GT(proven.counters.raysCertain, cast.counters.raysCast / 10);  // the corners far from the blocker's shadow
  EXPECT_GT(proven.counters.raysOccluded, 0u);
}

// Without the blocker nothing stands between the squares: every ray is proven, none cast.
TEST(CertainVisibility, NothingBetweenTwoSquaresCastsNoRay) {
  Scene scene;
  test::addQuad(scene, {0, 0, 1}, {1, 0, 0}, {0, 0, -1});
  test::addQuad(scene, {0, 1, 0}, {1, 0, 0}, {0, 0, 1});
  const Rsm rsm = test::makeRsm(test::squareEmitter({0, 1, 0}, {1, 0, 0}, {0, 0, 1}, 1.0f, 16, {0, -1, 0}, {1, 1, 1}));
  const GBuffer gbuffer = test::squareReceiver({0, 0, 0}, {1, 0, 0}, {0, 0, 1}, 1.0f, 16, {0, 1, 0});
  EmbreeScene embree(scene);
  GatherOptions options;
  options.nearFieldTexels = 0.0f;
  const GatherResult proven = gatherReference(embree, rsm, gbuffer, options);
  options.certainVisibility = false;
  const GatherResult cast = gatherReference(embree, rsm, gbuffer, options);
  expectSameAnswerWithFewerRays(proven, cast);
  EXPECT_EQ(proven.counters.raysCast, 0u);
  EXPECT_EQ(proven.counters.raysCertain, uint64_t(256) * 256);
}

// The bundled several-lights scene (two spots and a point light's six faces, a sphere, a panel): the same bits.
TEST(CertainVisibility, SeveralLightsSceneKeepsItsBits) {
  const Scene scene = loadGltf(resolveScenePath(test::dataDir() + "/several-lights"));
  const ResolvedSetup setup = resolveSetup(scene, SetupOverrides{});
  RsmOptions ro;
  ro.size = 32;
  const std::vector<LightRsms> lights = renderLightRsms(scene, setup.lights, ro);
  Camera cam = setup.camera;
  cam.width = cam.height = 40;
  const GBuffer gbuffer = renderGBuffer(scene, cam, lights[0], GBufferOptions{});
  EmbreeScene embree(scene);
  GatherOptions options;
  const GatherResult proven = gatherReference(GatherSet(embree, lights, gbuffer, options));
  options.certainVisibility = false;
  const GatherResult cast = gatherReference(GatherSet(embree, lights, gbuffer, options));
  expectSameAnswerWithFewerRays(proven, cast);
  ASSERT_EQ(proven.lightInd.size(), cast.lightInd.size());
  for (size_t l = 0; l < proven.lightInd.size(); ++l) EXPECT_TRUE(sameBits(proven.lightInd[l], cast.lightInd[l]));
  EXPECT_GT(proven.counters.raysCertain, cast.counters.raysCast / 5);
}

}  // namespace
}  // namespace rsmref
