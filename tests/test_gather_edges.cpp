// The gather at edges and contacts, where a shading point or a pixel light lies on two surfaces at once:
// points on the shared edge of two perpendicular rectangles (and 1e-6 to either side of it) against the
// closed-form irradiance of a polygon emitter, a box standing on a floor, an empty convex room rendered with
// pixel centres exactly on its edges (nothing can occlude there: every ray must pass), and a wall ten times
// thinner than the ray offset ε, which must still block every ray.
#include <cmath>
#include <cstdio>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/constants.hpp>
#include <gtest/gtest.h>

#include "common/raster/gbuffer_render.h"
#include "common/raster/rsm_render.h"
#include "common/raster/texel_footprint.h"
#include "reference/gather/gather.h"
#include "reference/gather/ray_ends.h"
#include "tests/test_gather_fixtures.h"

namespace rsmref {
namespace {

using test::addQuad;

// Projected solid angle of a convex polygon lying wholly above the tangent plane of x (normal n): Lambert's
// contour formula, Ω⊥ = ½ Σ_i γ_i · n·(û_i × û_{i+1}) / |û_i × û_{i+1}|, γ_i the angle between the unit vectors
// û_i toward consecutive vertices. A uniform Lambertian emitter of radiance L gives E = L · Ω⊥ at x.
double projectedSolidAngle(const glm::dvec3& x, const glm::dvec3& n, const std::vector<glm::dvec3>& polygon) {
  double sum = 0.0;
  for (size_t i = 0; i < polygon.size(); ++i) {
    const glm::dvec3 a = glm::normalize(polygon[i] - x), b = glm::normalize(polygon[(i + 1) % polygon.size()] - x);
    const glm::dvec3 c = glm::cross(a, b);
    sum += 0.5 * std::acos(std::clamp(glm::dot(a, b), -1.0, 1.0)) * glm::dot(n, c) / glm::length(c);
  }
  return std::abs(sum);
}

TEST(GatherEdges, PolygonFormulaMatchesThePointLimit) {
  // A 1 mm square 2 m away, tilted: Ω⊥ → A cos θ_p cos θ_x / d² (the formula the tests below rely on).
  const glm::dvec3 x(0.0), n(0, 1, 0), c(0.3, 2.0, 0.1), m = glm::normalize(glm::dvec3(0, -1, -0.4));
  const glm::dvec3 u = glm::normalize(glm::cross(m, glm::dvec3(1, 0, 0))), v = glm::cross(m, u);
  const double s = 1e-3;
  const std::vector<glm::dvec3> square = {c - 0.5 * s * u - 0.5 * s * v, c + 0.5 * s * u - 0.5 * s * v,
                                          c + 0.5 * s * u + 0.5 * s * v, c - 0.5 * s * u + 0.5 * s * v};
  const glm::dvec3 d = c - x;
  const double expected = s * s * glm::dot(n, d) * glm::dot(m, -d) / std::pow(glm::dot(d, d), 2.0);
  EXPECT_NEAR(projectedSolidAngle(x, n, square) / expected, 1.0, 1e-6);
}

// A floor (y = 0, normal +y) and a wall (z = 0, normal +z) meeting along the x axis, lit by a tilted square
// emitter that faces the edge; nothing stands between the emitter and either surface.
struct ConcaveEdge {
  Scene scene;
  Rsm rsm;
  std::vector<glm::dvec3> emitter;
  double radiance = 0.0;  // L = Φ / (π A)
  ConcaveEdge() {
    addQuad(scene, {0, 0, 2}, {2, 0, 0}, {0, 0, -2});  // floor, normal +y
    addQuad(scene, {0, 0, 0}, {2, 0, 0}, {0, 2, 0});   // wall, normal +z
    const glm::vec3 c(1.0f, 1.0f, 1.0f), m = glm::normalize(glm::vec3(0, -1, -1));
    const glm::vec3 u(1, 0, 0), v = glm::normalize(glm::vec3(0, 1, -1));
    const float side = 0.8f;
    const glm::vec3 corner = c - 0.5f * side * u - 0.5f * side * v;
    addQuad(scene, corner, side * v, side * u);  // the emitter's own surface, facing m
    rsm = test::makeRsm(test::squareEmitter(corner, u, v, side, 64, m, glm::vec3(1.0f)));
    emitter = {glm::dvec3(corner), glm::dvec3(corner + side * u), glm::dvec3(corner + side * u + side * v),
               glm::dvec3(corner + side * v)};
    radiance = 1.0 / (glm::pi<double>() * double(side) * side);
  }
};

struct EdgePoint {
  glm::vec3 p, n;
};

std::vector<EdgePoint> edgePoints() {
  std::vector<EdgePoint> points;
  for (float x : {0.5f, 1.0f, 1.37f})
    for (float off : {0.0f, 1e-6f, -1e-6f, 1e-7f}) {
      points.push_back({{x, off, 0.0f}, {0, 0, 1}});  // on the wall, at (or just past) the floor
      points.push_back({{x, 0.0f, off}, {0, 1, 0}});  // on the floor, at (or just past) the wall
    }
  return points;
}

void expectExact(const ConcaveEdge& s, const std::vector<EdgePoint>& points, const std::vector<glm::vec3>& eInd,
                 const std::vector<glm::vec3>& eIndNoVis, const char* what) {
  for (size_t i = 0; i < points.size(); ++i) {
    const double exact = s.radiance * projectedSolidAngle(glm::dvec3(points[i].p), glm::dvec3(points[i].n), s.emitter);
    EXPECT_NEAR(eInd[i].x / exact, 1.0, 2e-3) << what << ": point (" << points[i].p.x << ", " << points[i].p.y << ", "
                                              << points[i].p.z << ") normal y = " << points[i].n.y;
    // Nothing occludes: every ray passes, so visibility changes no bit.
    EXPECT_EQ(eInd[i], eIndNoVis[i]) << what << ": point " << i;
  }
}

TEST(GatherEdges, PointsOnAConcaveEdgeGetTheClosedForm) {
  const ConcaveEdge s;
  const std::vector<EdgePoint> points = edgePoints();
  std::vector<glm::vec3> p, n;
  for (const auto& e : points) {
    p.push_back(e.p);
    n.push_back(e.n);
  }
  GBuffer g = test::makeGBuffer(static_cast<int>(points.size()), 1, p, n);
  // The camera that sees these points: in front of both surfaces.
  g.cameraFromWorld = glm::lookAt(glm::vec3(1.0f, 1.5f, 2.0f), glm::vec3(1.0f, 0.0f, 0.0f), glm::vec3(0, 1, 0));
  g.clipFromCamera = glm::perspective(1.0f, 1.0f, 0.01f, 10.0f);
  EmbreeScene embree(s.scene);
  const GatherResult r = gatherReference(embree, s.rsm, g, GatherOptions{});
  EXPECT_EQ(r.counters.raysOccluded, 0u);
  expectExact(s, points, r.eInd, r.eIndNoVis, "G-buffer");

  // The irradiance meter (no viewer: adjacent surfaces are left to their front side).
  Gather gather(embree, s.rsm, g, GatherOptions{});
  std::vector<glm::dvec3> e, eNoVis;
  GatherCounters counters;
  gather.gatherPoints(p, n, e, eNoVis, counters);
  EXPECT_EQ(counters.raysOccluded, 0u);
  std::vector<glm::vec3> ef(e.begin(), e.end()), efNoVis(eNoVis.begin(), eNoVis.end());
  expectExact(s, points, ef, efNoVis, "--points");
}

TEST(GatherEdges, RayEndsLeaveEveryAdjacentSurfaceToTheViewersSide) {
  const ConcaveEdge s;
  EmbreeScene embree(s.scene);
  const float eps = 1e-3f;
  // On the edge, lifted along the floor's normal: moved off the wall's plane too, to the camera's side.
  const glm::vec3 end = liftedRayEnd(embree, {1, 0, 0}, {0, 1, 0}, eps, ViewerSide::atPoint({1, 1, 3}));
  EXPECT_FLOAT_EQ(end.y, eps);
  EXPECT_GT(end.z, 0.0f);
  EXPECT_LT(end.z, 1e-4f);
  EXPECT_EQ(end.x, 1.0f);
  // Behind the wall by rounding: brought back in front.
  EXPECT_GT(liftedRayEnd(embree, {1, 0, -1e-6f}, {0, 1, 0}, eps, ViewerSide::atPoint({1, 1, 3})).z, 0.0f);
  // Away from every other surface: exactly p + ε·n, as before.
  const glm::vec3 p(1.0f, 0.0f, 0.5f);
  EXPECT_EQ(liftedRayEnd(embree, p, {0, 1, 0}, eps, ViewerSide::atPoint({1, 1, 3})), p + eps * glm::vec3(0, 1, 0));
  // The viewer decides the side: seen from behind the wall, the end goes behind it.
  EXPECT_LT(liftedRayEnd(embree, {1, 0, 0}, {0, 1, 0}, eps, ViewerSide::atPoint({1, 1, -3})).z, 0.0f);
  EXPECT_GT(liftedRayEnd(embree, {1, 0, 0}, {0, 1, 0}, eps, ViewerSide::winding()).z, 0.0f);
}

// Inward-facing quads of the box room [lo, hi] (the faces listed in faces: floor, ceiling, left, right, back,
// front as bits 0..5).
void addRoom(Scene& scene, glm::vec3 lo, glm::vec3 hi, unsigned faces = 0x3F) {
  const glm::vec3 d = hi - lo;
  if (faces & 1) addQuad(scene, {lo.x, lo.y, hi.z}, {d.x, 0, 0}, {0, 0, -d.z});
  if (faces & 2) addQuad(scene, {lo.x, hi.y, lo.z}, {d.x, 0, 0}, {0, 0, d.z});
  if (faces & 4) addQuad(scene, lo, {0, d.y, 0}, {0, 0, d.z});
  if (faces & 8) addQuad(scene, {hi.x, lo.y, lo.z}, {0, 0, d.z}, {0, d.y, 0});
  if (faces & 16) addQuad(scene, lo, {d.x, 0, 0}, {0, d.y, 0});
  if (faces & 32) addQuad(scene, {lo.x, lo.y, hi.z}, {0, d.y, 0}, {d.x, 0, 0});
}

Light spotDown(glm::vec3 position, float coneDegrees) {
  Light light;
  light.type = LightType::Spot;
  light.position = position;
  light.direction = {0, -1, 0};
  light.intensity = 10.0f;
  light.innerConeAngle = light.outerConeAngle = glm::radians(coneDegrees);
  return light;
}

TEST(GatherEdges, EmptyConvexRoomWithPixelCentresOnItsEdgesOccludesNothing) {
  // A square corridor seen along its axis: its four long edges project onto the image's diagonals, where the
  // pixel centres of an even-sized image lie, so those pixels' shading points are on two walls at once.
  Scene scene;
  scene.materials.push_back(Material{});
  scene.materials[0].baseColorFactor = glm::vec4(0.7f, 0.7f, 0.7f, 1.0f);
  addRoom(scene, {-1, -1, -4}, {1, 1, 0.5f});
  const Light light = spotDown({0.0f, 0.95f, -1.5f}, 60.0f);
  RsmOptions ro;
  ro.size = 64;
  const Rsm rsm = renderRsm(scene, light, ro);
  Camera cam;
  cam.eye = {0, 0, 0};
  cam.target = {0, 0, -1};
  cam.yfov = glm::radians(90.0f);
  cam.width = cam.height = 64;
  const GBuffer g = renderGBuffer(scene, cam, rsm, GBufferOptions{});
  EmbreeScene embree(scene);
  const GatherResult r = gatherReference(embree, rsm, g, GatherOptions{});
  // A segment between two points on different faces of a convex room runs through its inside.
  EXPECT_EQ(r.counters.raysOccluded, 0u);
  int diagonal = 0;
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) {
      const size_t i = g.index(x, y);
      ASSERT_TRUE(g.valid[i]);
      EXPECT_EQ(r.eInd[i], r.eIndNoVis[i]) << "pixel " << x << ", " << y;
      if (x == y || x == g.width - 1 - y) {
        ++diagonal;
        EXPECT_GT(r.eInd[i].x, 0.0f) << "pixel " << x << ", " << y << " on an edge";
      }
    }
  EXPECT_EQ(diagonal, 2 * g.width);
}

TEST(GatherEdges, BoxOnAFloorLetsThroughOnlyWhatItDoesNotBlock) {
  // A floor, a cube standing on it (its base coplanar with the floor) and an emitter square on the cube's −x
  // side: points on the floor along the cube's base edge see all of the emitter and nothing of the cube.
  Scene scene;
  addQuad(scene, {-2, 0, 2}, {4, 0, 0}, {0, 0, -4});  // floor, normal +y
  const glm::vec3 lo(0.5f, 0.0f, 0.0f), hi(1.0f, 0.5f, 1.5f);
  const glm::vec3 d = hi - lo;
  // The cube's outward faces (the opposite winding of a room's).
  addQuad(scene, {lo.x, lo.y, lo.z}, {d.x, 0, 0}, {0, 0, d.z});   // bottom, normal −y (on the floor)
  addQuad(scene, {lo.x, hi.y, hi.z}, {d.x, 0, 0}, {0, 0, -d.z});  // top, +y
  addQuad(scene, lo, {0, 0, d.z}, {0, d.y, 0});                   // −x
  addQuad(scene, {hi.x, lo.y, lo.z}, {0, d.y, 0}, {0, 0, d.z});   // +x
  addQuad(scene, lo, {0, d.y, 0}, {d.x, 0, 0});                   // −z
  addQuad(scene, {lo.x, lo.y, hi.z}, {d.x, 0, 0}, {0, d.y, 0});   // +z
  const glm::vec3 c(-0.3f, 1.0f, 0.75f), m = glm::normalize(glm::vec3(0.6f, -1.0f, 0.0f));
  const glm::vec3 u(0, 0, 1), v = glm::normalize(glm::cross(m, u));
  const float side = 0.6f;
  const glm::vec3 corner = c - 0.5f * side * u - 0.5f * side * v;
  const Rsm rsm = test::makeRsm(test::squareEmitter(corner, u, v, side, 64, m, glm::vec3(1.0f)));
  const std::vector<glm::dvec3> emitter = {glm::dvec3(corner), glm::dvec3(corner + side * u),
                                           glm::dvec3(corner + side * u + side * v), glm::dvec3(corner + side * v)};
  const double radiance = 1.0 / (glm::pi<double>() * double(side) * side);
  std::vector<glm::vec3> p, n;
  for (float z : {0.2f, 0.75f, 1.3f})
    for (float off : {0.0f, -1e-6f, 1e-6f}) {
      p.push_back({lo.x + off, 0.0f, z});  // on the floor at the cube's −x face
      n.push_back({0, 1, 0});
    }
  GBuffer g = test::makeGBuffer(static_cast<int>(p.size()), 1, p, n);
  g.cameraFromWorld = glm::lookAt(glm::vec3(-1.5f, 1.2f, 0.75f), glm::vec3(0.5f, 0.0f, 0.75f), glm::vec3(0, 1, 0));
  g.clipFromCamera = glm::perspective(1.0f, 1.0f, 0.01f, 10.0f);
  EmbreeScene embree(scene);
  const GatherResult r = gatherReference(embree, rsm, g, GatherOptions{});
  EXPECT_EQ(r.counters.raysOccluded, 0u);
  for (size_t i = 0; i < p.size(); ++i) {
    const double exact = radiance * projectedSolidAngle(glm::dvec3(p[i]), glm::dvec3(n[i]), emitter);
    EXPECT_NEAR(r.eInd[i].x / exact, 1.0, 2e-3) << "floor point at x = " << p[i].x << ", z = " << p[i].z;
  }
}

TEST(GatherEdges, AWallTenTimesThinnerThanTheRayOffsetStillBlocks) {
  // leak-wall's layout with a wall of ε/10: room 1 (lit) and room 2 share it; room 2 must get nothing.
  Scene scene;
  scene.materials.push_back(Material{});
  const float diagonal = std::sqrt(4.0f * 4.0f + 2.0f * 2.0f + 2.0f * 2.0f);
  const float eps = kAutoRayEpsilonScale * diagonal, thickness = 0.1f * eps;
  addRoom(scene, {-2.0f, 0.0f, -1.0f}, {-0.5f * thickness, 2.0f, 1.0f});
  addRoom(scene, {0.5f * thickness, 0.0f, -1.0f}, {2.0f, 2.0f, 1.0f});
  const Light light = spotDown({-1.0f, 1.95f, 0.0f}, 20.0f);
  RsmOptions ro;
  ro.size = 64;
  const Rsm rsm = renderRsm(scene, light, ro);
  Camera cam;
  cam.eye = {1.9f, 1.0f, 0.0f};
  cam.target = {0.0f, 1.0f, 0.0f};
  cam.yfov = glm::radians(70.0f);
  cam.width = cam.height = 64;
  const GBuffer g = renderGBuffer(scene, cam, rsm, GBufferOptions{});
  EmbreeScene embree(scene);
  ASSERT_NEAR(embree.sceneScale(), diagonal, 1e-3f * diagonal);
  const GatherResult r = gatherReference(embree, rsm, g, GatherOptions{});
  int room2 = 0, lit = 0;
  for (size_t i = 0; i < g.pixelCount(); ++i) {
    if (!g.valid[i]) continue;
    ++room2;
    lit += r.eIndNoVis[i].x > 0.0f;
    EXPECT_EQ(r.eInd[i], glm::vec3(0.0f)) << "room-2 pixel " << i << " at x = " << g.pWorld[i].x;
  }
  std::printf("wall %.3g m thick (ε = %.3g m): %d room-2 pixels, %d lit without visibility, none with\n", thickness,
              eps, room2, lit);
  EXPECT_GT(lit, room2 / 4);
  // Closer to the wall than ε (where skipping hits within ε of a segment's ends would let rays through it):
  // room 2's ceiling, where it meets the wall and up to 2ε from it (room 1's lit floor is above its horizon).
  std::vector<glm::vec3> p, n;
  for (float dist : {0.0f, 1e-6f, 1e-5f, 1e-4f, 3e-4f, 1e-3f}) {
    p.push_back({0.5f * thickness + dist, 2.0f, 0.3f});
    n.push_back({0, -1, 0});
  }
  Gather gather(embree, rsm, g, GatherOptions{});
  std::vector<glm::dvec3> e, eNoVis;
  GatherCounters counters;
  gather.gatherPoints(p, n, e, eNoVis, counters);
  for (size_t i = 0; i < p.size(); ++i) {
    EXPECT_GT(eNoVis[i].x, 0.0) << "point " << i;
    EXPECT_EQ(e[i].x, 0.0) << "room-2 ceiling " << p[i].x - 0.5f * thickness << " m from the wall";
  }
}

// The near field (vpl_kernel.h, texelPatchGeometryTerm): a pixel light as the patch its texel covers.
TEST(GatherNearField, PatchTermIsThePolygonsIrradianceAndTendsToThePointForm) {
  const glm::dvec3 np(0, 1, 0);
  const double s = 0.05;
  const glm::dvec3 corners[4] = {{-s / 2, 0, -s / 2}, {s / 2, 0, -s / 2}, {s / 2, 0, s / 2}, {-s / 2, 0, s / 2}};
  const std::vector<glm::dvec3> polygon(corners, corners + 4);
  // Receivers above the patch facing it, beside it facing it obliquely, and on a wall through its edge.
  struct Case {
    glm::dvec3 x, n;
  } cases[] = {{{0.01, 0.002, 0.0}, {0, -1, 0}},
               {{0.0, 0.03, 0.0}, {0, -1, 0}},
               {{0.2, 0.1, 0.05}, glm::normalize(glm::dvec3(-1, -1, 0))},
               {{0.01, 1e-4, -s / 2}, {0, 0, 1}},
               {{0.0, 0.01, -s / 2}, {0, 0, 1}}};
  for (const Case& c : cases) {
    const double g = texelPatchGeometryTerm(c.x, c.n, np, corners, 4, s * s);
    EXPECT_NEAR(g * glm::pi<double>() * s * s / projectedSolidAngle(c.x, c.n, polygon), 1.0, 1e-6)  // kPi is a float
        << "receiver at (" << c.x.x << ", " << c.x.y << ", " << c.x.z << ")";
  }
  // Half of a wall receiver's view is clipped away when the patch straddles its horizon.
  const glm::dvec3 onWall(0.0, 0.01, 0.0), wallN(0, 0, 1);
  const std::vector<glm::dvec3> frontHalf = {{-s / 2, 0, 0}, {s / 2, 0, 0}, {s / 2, 0, s / 2}, {-s / 2, 0, s / 2}};
  EXPECT_NEAR(texelPatchGeometryTerm(onWall, wallN, np, corners, 4, s * s) * glm::pi<double>() * s * s /
                  projectedSolidAngle(onWall, wallN, frontHalf),
              1.0, 1e-6);
  // Far away it is the point form without the disc term (relative error O(A/d²)).
  const glm::vec3 far(0.3f, 2.0f, 0.1f), farN = glm::normalize(glm::vec3(-0.1f, -1.0f, 0.0f));
  const float point = vplGeometryTerm(VplKernel{KernelKind::Physical, false, 0.0f}, far, farN, glm::vec3(0.0f),
                                      glm::vec3(np), float(s * s));
  EXPECT_NEAR(texelPatchGeometryTerm(glm::dvec3(far), glm::dvec3(farN), np, corners, 4, s * s) / point, 1.0, 1e-3);
  // Behind the patch, or parallel to it and facing the same way: nothing.
  EXPECT_EQ(texelPatchGeometryTerm({0, -0.01, 0}, {0, 1, 0}, np, corners, 4, s * s), 0.0);
  EXPECT_EQ(texelPatchGeometryTerm({0.001, 1e-7, 0}, {0, 1, 0}, np, corners, 4, s * s), 0.0);
}

TEST(GatherNearField, TexelFootprintsHaveTheTexelsArea) {
  Scene scene;
  scene.materials.push_back(Material{});
  addQuad(scene, {-2, 0, 2}, {4, 0, 0}, {0, 0, -4});  // floor
  addQuad(scene, {-2, 0, -1}, {4, 0, 0}, {0, 2, 0});  // back wall
  for (const bool directional : {false, true}) {
    Light light = spotDown({0.3f, 1.5f, 0.2f}, 50.0f);
    light.direction = glm::normalize(glm::vec3(0.2f, -1.0f, -0.5f));  // off every axis
    if (directional) light.type = LightType::Directional;
    RsmOptions ro;
    ro.size = 32;
    const Rsm rsm = renderRsm(scene, light, ro);
    const glm::dmat4 worldFromClip =
        glm::inverse(glm::dmat4(rsm.view.clipFromLight) * glm::dmat4(rsm.view.lightFromWorld));
    int checked = 0;
    for (int y = 0; y < rsm.height; ++y)
      for (int x = 0; x < rsm.width; ++x) {
        const size_t i = rsm.index(x, y);
        if (!rsm.valid[i]) continue;
        TexelPatch patch;
        ASSERT_TRUE(texelFootprint(worldFromClip, x, y, rsm.width, rsm.height, glm::dvec3(rsm.pWorld[i]),
                                   glm::dvec3(rsm.nWorld[i]), patch));
        // Texels wholly on one surface: the footprint holds the texel's centre and has its area.
        const glm::dvec3 centre = 0.25 * (patch.corner[0] + patch.corner[1] + patch.corner[2] + patch.corner[3]);
        if (glm::length(centre - glm::dvec3(rsm.pWorld[i])) > 0.25 * std::sqrt(patch.area)) continue;
        // A_p takes the centre's distance and cosine for the whole texel: second order in the texel's angular
        // size (0.07 rad at 32² over 100°).
        EXPECT_NEAR(patch.area / rsm.area[i], 1.0, directional ? 1e-5 : 1e-2) << "texel " << x << ", " << y;
        ++checked;
      }
    EXPECT_GT(checked, 200) << (directional ? "directional" : "spot");
  }
}

// E at a point x (normal n) from a lit floor y = 0, |x|, |z| ≤ 1, radiance ρ/π · I/d_l³ under a spot at
// (0, 1, 0): polar quadrature about x's foot on the floor with geometric radial steps (the integrand's scale
// is the height h), independent of the gather.
double litFloorIrradiance(glm::dvec3 x, glm::dvec3 n, double intensity, double rho) {
  const glm::dvec3 foot(x.x, 0.0, x.z);
  const int nr = 600, nphi = 720;
  double sum = 0.0;
  for (int j = 0; j < nphi; ++j) {
    const double phi = (j + 0.5) * 2.0 * glm::pi<double>() / nphi;
    const glm::dvec3 dir(std::cos(phi), 0.0, std::sin(phi));
    // Distance to the floor's boundary along dir.
    double rMax = 1e9;
    for (int a : {0, 2})
      if (std::abs(dir[a]) > 1e-15) rMax = std::min(rMax, ((dir[a] > 0 ? 1.0 : -1.0) - foot[a]) / dir[a]);
    const double r0 = 1e-7, ratio = std::pow(rMax / r0, 1.0 / nr);
    for (int i = 0; i < nr; ++i) {
      const double ra = r0 * std::pow(ratio, i), rb = ra * ratio, r = std::sqrt(ra * rb), dr = rb - ra;
      const glm::dvec3 p = foot + r * dir, v = x - p;
      const double d2 = glm::dot(v, v), d = std::sqrt(d2);
      const double cosP = v.y / d, cosX = -glm::dot(n, v) / d;
      if (cosP <= 0.0 || cosX <= 0.0) continue;
      const double dl2 = glm::dot(p - glm::dvec3(0, 1, 0), p - glm::dvec3(0, 1, 0));
      const double radiance = rho / glm::pi<double>() * intensity / (dl2 * std::sqrt(dl2));
      sum += radiance * cosP * cosX / d2 * r * dr * (2.0 * glm::pi<double>() / nphi);
    }
  }
  return sum;
}

TEST(GatherNearField, WallPointsMillimetresAboveALitFloorGetTheIntegral) {
  // Receivers on a wall 0.5 mm to 10 cm above a lit floor. First the light sees the floor only (every floor
  // texel wholly on the floor: the patches alone), then the wall too (texels straddle the crease and are split
  // between floor and wall: texel_refinement.h). The wall adds nothing at its own points (coplanar).
  Scene floorOnly;
  floorOnly.materials.push_back(Material{});
  floorOnly.materials[0].baseColorFactor = glm::vec4(0.5f, 0.5f, 0.5f, 1.0f);
  addQuad(floorOnly, {-1, 0, 1}, {2, 0, 0}, {0, 0, -2});
  Scene withWall = floorOnly;
  addQuad(withWall, {-1, 0, -1}, {2, 0, 0}, {0, 2, 0});  // wall z = −1, normal +z
  const Light light = spotDown({0.0f, 1.0f, 0.0f}, 60.0f);
  std::vector<glm::vec3> p, n;
  for (float h : {5e-4f, 2e-3f, 1e-2f, 1e-1f})
    for (float x : {0.3f, -0.517f}) {
      p.push_back({x, h, -1.0f});
      n.push_back({0, 0, 1});
    }
  GBuffer g = test::makeGBuffer(static_cast<int>(p.size()), 1, p, n);
  g.cameraFromWorld = glm::lookAt(glm::vec3(0.0f, 1.0f, 1.0f), glm::vec3(0.3f, 0.0f, -1.0f), glm::vec3(0, 1, 0));
  g.clipFromCamera = glm::perspective(1.0f, 1.0f, 0.01f, 10.0f);
  EmbreeScene embree(withWall);
  for (const Scene* seen : {&floorOnly, &withWall})
    for (int size : {64, 100}) {
      RsmOptions ro;
      ro.size = size;
      const Rsm rsm = renderRsm(*seen, light, ro);
      GatherOptions pointsOnly;
      pointsOnly.nearFieldTexels = 0.0f;
      const GatherResult patches = gatherReference(embree, rsm, g, GatherOptions{});
      const GatherResult points = gatherReference(embree, rsm, g, pointsOnly);
      double worstPoint = 0.0;
      for (size_t i = 0; i < p.size(); ++i) {
        const double exact = litFloorIrradiance(glm::dvec3(p[i]), glm::dvec3(n[i]), light.intensity, 0.5);
        std::printf("%s, RSM %d², x = %.3f, h = %.4f m: exact %.5f, near field %.5f, points %.5f W/m²\n",
                    seen == &floorOnly ? "floor seen" : "floor and wall seen", size, p[i].x, p[i].y, exact,
                    patches.eInd[i].x, points.eInd[i].x);
        // 3 %: a texel's radiance is its centre's, and E_dir changes by about that over half a texel here.
        EXPECT_NEAR(patches.eInd[i].x / exact, 1.0, 0.03) << "RSM " << size << ", x = " << p[i].x << ", h = " << p[i].y;
        worstPoint = std::max(worstPoint, std::abs(points.eInd[i].x / exact - 1.0));
      }
      EXPECT_GT(worstPoint, 0.2);  // the point form misses most of the floor closer than a texel
    }
}

}  // namespace
}  // namespace rsmref
