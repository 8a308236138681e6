// Certain visibility (reference/gather/certain_visibility.h): the hull test is a proof (a triangle in or near the
// hull is never passed as clear), and a gather that skips the proven rays gives the bits of one that casts them
// all, with exactly the same rays occluded.
#include <algorithm>
#include <array>
#include <cstring>
#include <random>

#include <gtest/gtest.h>

#include <glm/gtc/constants.hpp>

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

// The hull's bounds take a box's extent along a world axis from its coordinates: the interval of the dot products
// with the unit axis, for tilted, flat and axis-aligned boxes.
TEST(CertainVisibility, AWorldAxisExtentIsTheDotProductsExtent) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-3.0f, 3.0f);
  for (int trial = 0; trial < 500; ++trial) {
    std::vector<glm::vec3> p;
    for (int k = 0; k < 1 + trial % 9; ++k) p.push_back({u(rng), u(rng), u(rng)});
    const glm::vec3 n = trial % 3 == 0 ? glm::vec3(0.0f, 1.0f, 0.0f) : glm::vec3(u(rng), u(rng), u(rng)) + 0.01f;
    const OrientedBox box = orientedBoxOf(p.data(), p.size(), n);
    for (int i = 0; i < 3; ++i) {
      glm::dvec3 e(0.0);
      e[i] = 1.0;
      const BoxExtent want = boxExtentAlong(box, e), got = boxExtentAlongWorldAxis(box, i);
      ASSERT_EQ(got.lo, want.lo) << "trial " << trial << ", axis " << i;
      ASSERT_EQ(got.hi, want.hi) << "trial " << trial << ", axis " << i;
      for (const glm::vec3& q : p) {
        EXPECT_LE(got.lo, double(q[i]) + 1e-9);
        EXPECT_GE(got.hi, double(q[i]) - 1e-9);
      }
    }
  }
}

TEST(CertainVisibility, ATiltedBoxHoldsItsPoints) {
  const glm::vec3 n = glm::normalize(glm::vec3(0.3f, 1.0f, -0.2f));
  const std::vector<glm::vec3> p = {{0, 0, 0}, {1, 0.2f, 0.3f}, {-0.5f, 2, 1}, {0.1f, -0.4f, 0.7f}};
  const OrientedBox box = orientedBoxOf(p.data(), p.size(), n);
  for (const glm::vec3& q : p)
    for (int k = 0; k < 3; ++k) EXPECT_LE(std::abs(glm::dot(glm::dvec3(q) - box.centre, box.axis[k])), box.half[k]);
  EXPECT_NEAR(glm::dot(box.axis[0], glm::normalize(glm::dvec3(n))), 1.0, 1e-12);
}

// A scene of the given triangles, its bounds fixed at [-2, 3]^3 (so the margin is the same in every trial).
Scene triangles(const std::vector<std::array<glm::vec3, 3>>& tris) {
  Scene s;
  for (const auto& t : tris)
    for (const glm::vec3& p : t) {
      s.indices.push_back(static_cast<uint32_t>(s.positions.size()));
      s.positions.push_back(p);
    }
  for (size_t t = 0; t < tris.size(); ++t) s.triangleMaterial.push_back(0);
  s.materials.push_back(Material{});
  s.bounds.extend(glm::vec3(-2.0f));
  s.bounds.extend(glm::vec3(3.0f));
  return s;
}

// Whether the closed segment p–q meets the closed triangle t, in double, boundaries counted as meeting (an
// independent check of a proof: a proven pair must not meet any triangle even at an edge).
bool segmentMeets(const glm::dvec3& p, const glm::dvec3& q, const std::array<glm::vec3, 3>& t) {
  const glm::dvec3 a(t[0]), b(t[1]), c(t[2]);
  const glm::dvec3 n = glm::cross(b - a, c - a);
  const double dp = glm::dot(p - a, n), dq = glm::dot(q - a, n);
  const double scale = 1e-12 * glm::length(n) * (1.0 + glm::length(p) + glm::length(q));
  if ((dp > scale && dq > scale) || (dp < -scale && dq < -scale)) return false;
  auto inside = [&](const glm::dvec3& x) {  // x on the plane within the triangle (edges included, a hair wide)
    const double e = -1e-9 * glm::dot(n, n);
    return glm::dot(glm::cross(b - a, x - a), n) >= e && glm::dot(glm::cross(c - b, x - b), n) >= e &&
           glm::dot(glm::cross(a - c, x - c), n) >= e;
  };
  if (std::abs(dp - dq) > scale) return inside(p + (q - p) * (dp / (dp - dq)));
  // In the plane (or nearly): meets if an end is inside or the segment crosses an edge; sample it densely.
  for (int k = 0; k <= 64; ++k)
    if (inside(p + (q - p) * (k / 64.0))) return true;
  return false;
}

// A direction uniform on the sphere (rejection from the unit ball, short vectors refused).
glm::vec3 randomUnit(std::mt19937& rng) {
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  glm::vec3 v;
  do v = glm::vec3(u(rng), u(rng), u(rng));
  while (glm::dot(v, v) < 0.01f || glm::dot(v, v) > 1.0f);
  return glm::normalize(v);
}

// Points on a square patch of side size around centre, in the plane of normal n (corners, edge midpoints, centre
// and random points: the extremes of the set are among them).
std::vector<glm::vec3> patchPoints(const glm::vec3& centre, const glm::vec3& n, float size, std::mt19937& rng) {
  const glm::vec3 helper = std::abs(n.x) < 0.9f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0);
  const glm::vec3 t = glm::normalize(glm::cross(n, helper)), b = glm::cross(n, t);
  std::uniform_real_distribution<float> u(-0.5f, 0.5f);
  std::vector<glm::vec3> p;
  for (float s : {-0.5f, 0.0f, 0.5f})
    for (float r : {-0.5f, 0.0f, 0.5f}) p.push_back(centre + size * (s * t + r * b));
  for (int k = 0; k < 7; ++k) p.push_back(centre + size * (u(rng) * t + u(rng) * b));
  return p;
}

// Random sets on planes off every axis, with triangles put on, beside and grazing the segments between them: no
// hull declared clear (whole sets, or subsets against their parent's blockers) has a segment that meets a
// triangle; and enough are declared clear, and enough not, that the check means something.
TEST(CertainVisibility, NoProofHasAnOccluderOnASegment) {
  std::mt19937 rng(31);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f), unit(0.0f, 1.0f);
  int proven = 0, refused = 0, subProven = 0, subRefused = 0, occluded = 0, subProvenWithPoints = 0;
  for (int trial = 0; trial < 6000; ++trial) {
    const glm::vec3 ca(u(rng), u(rng), u(rng)), cb(u(rng), u(rng), u(rng));
    const std::vector<glm::vec3> a = patchPoints(ca, randomUnit(rng), 0.05f + 0.3f * unit(rng), rng);
    const std::vector<glm::vec3> b = patchPoints(cb, randomUnit(rng), 0.05f + 0.3f * unit(rng), rng);
    // Triangles: small ones centred near a point of a segment between the sets (within about a triangle's size of
    // it, so that some touch it, some graze the hull and some miss), and one with a vertex on a segment.
    std::vector<std::array<glm::vec3, 3>> tris;
    const int n = 1 + static_cast<int>(rng() % 3);
    for (int k = 0; k < n; ++k) {
      const glm::vec3 on = glm::mix(a[rng() % a.size()], b[rng() % b.size()], 0.1f + 0.8f * unit(rng));
      const float size = 0.02f + 0.1f * unit(rng);
      const glm::vec3 c = k % 2 == 0 ? on + randomUnit(rng) * (size * 3.0f * unit(rng))
                                     : glm::vec3(u(rng), u(rng), u(rng));  // anywhere
      tris.push_back({c + size * randomUnit(rng), c + size * randomUnit(rng), c + size * randomUnit(rng)});
    }
    if (trial % 5 == 0) {
      const glm::vec3 on = glm::mix(a[0], b[0], 0.5f), side = randomUnit(rng);
      tris.push_back({on, on + 0.1f * side, on + 0.1f * randomUnit(rng)});
    }
    if (trial % 3 == 0) {  // a large triangle across the middle, for the proofs of occlusion
      const glm::vec3 mid = glm::mix(ca, cb, 0.3f + 0.4f * unit(rng)), axis = randomUnit(rng);
      const float size = 0.3f + 1.2f * unit(rng);
      const glm::vec3 t = glm::normalize(glm::cross(axis, randomUnit(rng))), w = glm::cross(axis, t);
      tris.push_back({mid + size * t, mid + size * (-0.5f * t + 0.87f * w), mid + size * (-0.5f * t - 0.87f * w)});
    }
    const Scene scene = triangles(tris);
    const TriangleTree tree(scene);
    auto allMeet = [&](const std::vector<glm::vec3>& pa, const std::vector<glm::vec3>& pb) {
      for (const glm::vec3& p : pa)
        for (const glm::vec3& q : pb) {
          bool meets = false;
          for (const auto& t : tris) meets = meets || segmentMeets(glm::dvec3(p), glm::dvec3(q), t);
          if (!meets) return false;
        }
      return true;
    };
    auto anyMeets = [&](const std::vector<glm::vec3>& pa, const std::vector<glm::vec3>& pb) {
      for (const glm::vec3& p : pa)
        for (const glm::vec3& q : pb)
          for (const auto& t : tris)
            if (segmentMeets(glm::dvec3(p), glm::dvec3(q), t)) return true;
      return false;
    };
    const glm::vec3 na = randomUnit(rng), nb = randomUnit(rng);  // frames off every axis (any frame gives a valid box)
    const OrientedBox boxA = orientedBoxOf(a.data(), a.size(), na), boxB = orientedBoxOf(b.data(), b.size(), nb);
    std::vector<uint32_t> blockers;
    const int found = tree.hullBlockers(boxA, boxB, 24, blockers);
    EXPECT_EQ(found == 0, tree.hullClear(boxA, boxB));
    // A blocker proven to cover every segment: each one meets a triangle (it can only be that one, as a proof).
    for (size_t k = 0; found > 0 && k < blockers.size(); ++k)
      if (tree.segmentsCross(boxA, boxB, blockers[k])) {
        ++occluded;
        EXPECT_TRUE(allMeet(a, b)) << "trial " << trial;
      }
    if (found == 0) {
      ++proven;
      EXPECT_FALSE(anyMeets(a, b)) << "trial " << trial;
      continue;
    }
    ++refused;
    if (found < 0) continue;
    // Subsets (the first four and the last four points of each) in their parent's frames, against its blockers.
    for (size_t fa : {size_t(0), a.size() - 4})
      for (size_t fb : {size_t(0), b.size() - 4}) {
        const std::vector<glm::vec3> sa(a.begin() + fa, a.begin() + fa + 4), sb(b.begin() + fb, b.begin() + fb + 4);
        const OrientedBox subA = orientedBoxWithin(boxA, sa.data(), sa.size());
        const OrientedBox subB = orientedBoxWithin(boxB, sb.data(), sb.size());
        std::vector<uint32_t> list = blockers, among;
        // The parent's blockers filtered for the subsets' hull: none of them, no segment meets a triangle.
        const int left = tree.blockersAmong(subA, subB, blockers.data(), blockers.size(), 24, among);
        EXPECT_EQ(left == 0, tree.hullClearOf(subA, subB, list.data(), list.size()));
        if (left == 0) {
          EXPECT_FALSE(anyMeets(sa, sb)) << "trial " << trial << " subsets " << fa << ", " << fb;
        }
        // With the subsets' points: a proof wherever the boxes alone give one, and never one with a segment that
        // meets a triangle.
        std::vector<uint32_t> listWithPoints = blockers;
        const bool clearOfPoints = tree.hullClearOf(subA, subB, listWithPoints.data(), listWithPoints.size(),
                                                    PointSpan{sa.data(), sa.size()}, PointSpan{sb.data(), sb.size()});
        if (clearOfPoints) {
          ++subProvenWithPoints;
          EXPECT_FALSE(anyMeets(sa, sb)) << "trial " << trial << " subsets " << fa << ", " << fb << " (points)";
        }
        if (tree.hullClearOf(subA, subB, list.data(), list.size())) {
          EXPECT_TRUE(clearOfPoints) << "trial " << trial << " subsets " << fa << ", " << fb;
          ++subProven;
          EXPECT_FALSE(anyMeets(sa, sb)) << "trial " << trial << " subsets " << fa << ", " << fb;
        } else {
          ++subRefused;
          if (tree.segmentsCross(subA, subB, list[0])) {
            ++occluded;
            EXPECT_TRUE(allMeet(sa, sb)) << "trial " << trial << " subsets " << fa << ", " << fb;
          }
        }
      }
  }
  std::printf(
      "whole sets: %d proven, %d not; subsets: %d proven, %d not (%d proven with their points); %d proven "
      "occluded\n",
      proven, refused, subProven, subRefused, subProvenWithPoints, occluded);
  EXPECT_GT(proven, 200);  // 355, 5645, 2705, 19875 with this seed
  EXPECT_GT(refused, 2000);
  EXPECT_GT(subProven, 2000);
  EXPECT_GT(subRefused, 5000);
  EXPECT_GT(occluded, 2000);                        // 6231
  EXPECT_GT(subProvenWithPoints, subProven + 100);  // the boxes' random frames are not the points' planes
}

// A wall a little off the axes, its points lifted off it by 0.01, boxed in the world's frame (the frame of a parent
// on another plane): the box pokes through the wall, the points do not. The points' own hull is proven clear of the
// wall where the boxes' is not; a triangle that a segment between the points meets is still no proof.
TEST(CertainVisibility, APointsPlaneClearsTheWallTheirTiltedBoxMeets) {
  const double tilt = 0.02;  // the wall x = 1 + tilt·y, its normal toward −x
  const Scene wall = oneTriangle({1.0f - float(tilt), -1.0f, -1.0f}, {1.0f + float(3 * tilt), 3.0f, -1.0f},
                                 {1.0f - float(tilt), -1.0f, 7.0f});
  const TriangleTree tree(wall);
  std::vector<glm::vec3> onWall;
  for (float y : {0.0f, 0.5f})
    for (float z : {0.0f, 0.5f}) onWall.push_back({1.0f + float(tilt) * y - 0.01f, y, z});
  const std::vector<glm::vec3> floor = {{0.2f, 0.01f, 0.1f}, {0.4f, 0.01f, 0.1f}, {0.2f, 0.01f, 0.3f}};
  const OrientedBox a = orientedBoxOf(onWall.data(), onWall.size(), {0, 1, 0});  // x ∈ [0.99, 1.0]: into the wall
  const OrientedBox b = orientedBoxOf(floor.data(), floor.size(), {0, 1, 0});
  uint32_t list[1] = {0};
  EXPECT_FALSE(tree.hullClearOf(a, b, list, 1));
  EXPECT_TRUE(tree.hullClearOf(a, b, list, 1, {onWall.data(), onWall.size()}, {floor.data(), floor.size()}));
  // A floor point behind the wall's plane: its segments cross the wall, no proof.
  std::vector<glm::vec3> across = floor;
  across.push_back({1.2f, 0.01f, 0.2f});
  const OrientedBox c = orientedBoxOf(across.data(), across.size(), {0, 1, 0});
  EXPECT_FALSE(tree.hullClearOf(a, c, list, 1, {onWall.data(), onWall.size()}, {across.data(), across.size()}));
}

// A box within a parent holds its points, lies within the parent and keeps the parent's frame; points outside the
// parent are clamped to it (a box of zero extent there, never a negative one).
TEST(CertainVisibility, ABoxWithinItsParentHoldsItsPointsInsideTheParent) {
  const glm::vec3 n = glm::normalize(glm::vec3(0.4f, -1.0f, 0.7f));
  std::mt19937 rng(7);
  const std::vector<glm::vec3> p = patchPoints({0.3f, 0.2f, -0.1f}, n, 0.5f, rng);
  const OrientedBox parent = orientedBoxOf(p.data(), p.size(), n);
  const std::vector<glm::vec3> sub(p.begin() + 9, p.end());  // the random points
  const OrientedBox child = orientedBoxWithin(parent, sub.data(), sub.size());
  ASSERT_FALSE(child.empty);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(child.axis[k], parent.axis[k]);
    const double c = glm::dot(child.centre, parent.axis[k]), pc = glm::dot(parent.centre, parent.axis[k]);
    EXPECT_GE(c - child.half[k], pc - parent.half[k] - 1e-12);
    EXPECT_LE(c + child.half[k], pc + parent.half[k] + 1e-12);
    EXPECT_LE(child.half[k], parent.half[k]);
    for (const glm::vec3& q : sub)
      EXPECT_LE(std::abs(glm::dot(glm::dvec3(q) - child.centre, child.axis[k])), child.half[k]);
  }
  const std::vector<glm::vec3> outside = {glm::vec3(5.0f)};
  const OrientedBox clamped = orientedBoxWithin(parent, outside.data(), outside.size());
  for (int k = 0; k < 3; ++k) EXPECT_GE(clamped.half[k], 0.0);
  EXPECT_TRUE(orientedBoxWithin(parent, nullptr, 0).empty);
  EXPECT_TRUE(orientedBoxWithin(OrientedBox{}, p.data(), p.size()).empty);
}

// The blockers of a hull are the triangles in or near it (not those beside it), at most cap of them; a sub-hull
// beside the one blocker is proven against the list, one behind it is not.
TEST(CertainVisibility, BlockersAreTheTrianglesInTheHull) {
  const OrientedBox floor = flatBox(0.1f, 0.01f, 0.1f, {0, 1, 0}), ceiling = flatBox(0.1f, 0.99f, 0.1f, {0, -1, 0});
  // The hull is the prism x, z in [0.1, 0.3], y in [0.01, 0.99].
  const std::array<glm::vec3, 3> inside = {glm::vec3(0.12f, 0.5f, 0.12f), glm::vec3(0.16f, 0.5f, 0.12f),
                                           glm::vec3(0.12f, 0.5f, 0.16f)};
  const std::array<glm::vec3, 3> beside = {glm::vec3(0.5f, 0.5f, 0.1f), glm::vec3(0.6f, 0.5f, 0.1f),
                                           glm::vec3(0.5f, 0.6f, 0.1f)};
  // Its edge on the hull's face x = 0.3 (touching, not crossing): within the margin, so a blocker.
  const std::array<glm::vec3, 3> grazing = {glm::vec3(0.3f, 0.4f, 0.15f), glm::vec3(0.3f, 0.6f, 0.15f),
                                            glm::vec3(0.4f, 0.5f, 0.15f)};
  const Scene s = triangles({beside, inside, grazing});
  const TriangleTree tree(s);
  std::vector<uint32_t> blockers;
  EXPECT_EQ(tree.hullBlockers(floor, ceiling, 24, blockers), 2);
  ASSERT_EQ(blockers.size(), 2u);
  std::vector<uint32_t> none;
  EXPECT_EQ(tree.hullBlockers(floor, ceiling, 1, none), -1);
  EXPECT_FALSE(tree.hullClear(floor, ceiling));
  // Sub-hulls: the corner x, z in [0.25, 0.3] is beside the small blocker at x, z ≤ 0.16 but touches the grazing
  // one; the corner x, z in [0.1, 0.12] is under the small blocker.
  auto corner = [](float x0, float x1, float y) {
    return std::vector<glm::vec3>{{x0, y, x0}, {x1, y, x0}, {x0, y, x1}, {x1, y, x1}};
  };
  const std::vector<glm::vec3> far0 = corner(0.22f, 0.26f, 0.01f), far1 = corner(0.22f, 0.26f, 0.99f);
  const std::vector<glm::vec3> under0 = corner(0.1f, 0.13f, 0.01f), under1 = corner(0.1f, 0.13f, 0.99f);
  std::vector<uint32_t> list = blockers;
  EXPECT_TRUE(tree.hullClearOf(orientedBoxWithin(floor, far0.data(), 4), orientedBoxWithin(ceiling, far1.data(), 4),
                               list.data(), list.size()));
  EXPECT_FALSE(tree.hullClearOf(orientedBoxWithin(floor, under0.data(), 4),
                                orientedBoxWithin(ceiling, under1.data(), 4), list.data(), list.size()));
  // The same list in another order gives the same answers (the failing blocker is moved to the front).
  std::swap(list[0], list[1]);
  EXPECT_FALSE(tree.hullClearOf(orientedBoxWithin(floor, under0.data(), 4),
                                orientedBoxWithin(ceiling, under1.data(), 4), list.data(), list.size()));
  EXPECT_TRUE(tree.hullClearOf(orientedBoxWithin(floor, far0.data(), 4), orientedBoxWithin(ceiling, far1.data(), 4),
                               list.data(), list.size()));
}

// hullClearOf makes the hull's axes as its triangles need them: over random boxes and triangles it proves exactly
// what the whole hull does (blockersAmong's, every axis made first), whatever the order of the list.
TEST(CertainVisibility, HullAxesMadeAsNeededProveWhatAllOfThemDo) {
  std::mt19937 rng(31);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<std::array<glm::vec3, 3>> tris;
  for (int t = 0; t < 60; ++t) {
    const glm::vec3 c(u(rng), u(rng), u(rng));
    const float r = 0.1f + 0.3f * u(rng);
    tris.push_back({c + r * glm::vec3(u(rng) - 0.5f, u(rng) - 0.5f, u(rng) - 0.5f),
                    c + r * glm::vec3(u(rng) - 0.5f, u(rng) - 0.5f, u(rng) - 0.5f),
                    c + r * glm::vec3(u(rng) - 0.5f, u(rng) - 0.5f, u(rng) - 0.5f)});
  }
  const Scene s = triangles(tris);
  const TriangleTree tree(s);
  std::vector<uint32_t> all(tree.triangleCount());
  for (uint32_t t = 0; t < all.size(); ++t) all[t] = t;
  int clear = 0, blocked = 0;
  for (int trial = 0; trial < 1000; ++trial) {
    auto box = [&]() {
      const glm::vec3 n = glm::normalize(glm::vec3(u(rng) - 0.5f, u(rng) - 0.5f, u(rng) - 0.5f));
      const glm::vec3 c(u(rng), u(rng), u(rng));
      std::vector<glm::vec3> p;
      for (int k = 0; k < 4; ++k) p.push_back(c + 0.05f * glm::vec3(u(rng), u(rng), u(rng)));
      return orientedBoxOf(p.data(), p.size(), n);
    };
    const OrientedBox a = box(), b = box();
    // A few triangles near the pair, as a failed parent hull lists them.
    std::vector<uint32_t> list;
    for (int k = 0; k < 8; ++k) list.push_back(all[rng() % all.size()]);
    std::vector<uint32_t> found;
    const bool expected = tree.blockersAmong(a, b, list.data(), list.size(), 64, found) == 0;
    std::vector<uint32_t> shuffled = list;
    std::shuffle(shuffled.begin(), shuffled.end(), rng);
    ASSERT_EQ(tree.hullClearOf(a, b, list.data(), list.size()), expected) << "trial " << trial;
    ASSERT_EQ(tree.hullClearOf(a, b, shuffled.data(), shuffled.size()), expected) << "trial " << trial;
    (expected ? clear : blocked) += 1;
  }
  // Both answers are exercised.
  EXPECT_GT(clear, 100);
  EXPECT_GT(blocked, 40);
}

// Certain occlusion: a large opaque triangle between the boxes covers every segment; not one that is alpha-masked,
// covers part of the section, has both boxes on one side or ends on the section's edge.
TEST(CertainVisibility, ALargeTriangleBetweenTheBoxesCoversEverySegment) {
  const OrientedBox floor = flatBox(0.1f, 0.01f, 0.1f, {0, 1, 0}), ceiling = flatBox(0.1f, 0.99f, 0.1f, {0, -1, 0});
  auto at = [](float y, float x1) {  // the triangle x, z >= -1, x + z <= x1 - 1 at height y
    return std::array<glm::vec3, 3>{glm::vec3(-1, y, -1), glm::vec3(x1, y, -1), glm::vec3(-1, y, x1)};
  };
  auto covers = [&](const Scene& s) {
    const TriangleTree tree(s);
    std::vector<uint32_t> blockers;
    if (tree.hullBlockers(floor, ceiling, 24, blockers) != 1) return false;
    return tree.segmentsCross(floor, ceiling, blockers[0]) && tree.segmentsCross(ceiling, floor, blockers[0]);
  };
  EXPECT_TRUE(covers(triangles({at(0.5f, 3.0f)})));
  Scene masked = triangles({at(0.5f, 3.0f)});
  masked.materials[0].alphaMode = AlphaMode::Mask;
  EXPECT_FALSE(covers(masked));
  // The section is x, z in [0.1, 0.3]: the hypotenuse x + z = x1 − 1 must pass beyond 0.6 by more than the margin.
  EXPECT_FALSE(covers(triangles({at(0.5f, 1.5f)})));  // x + z <= 0.5: covers part of the section
  EXPECT_FALSE(covers(triangles({at(0.5f, 1.6f)})));  // its edge through the section's corner (0.3, 0.3)
  EXPECT_TRUE(covers(triangles({at(0.5f, 1.61f)})));
  EXPECT_FALSE(covers(triangles({at(0.005f, 3.0f)})));  // below both boxes: no segment crosses it
  EXPECT_FALSE(TriangleTree(triangles({at(0.5f, 3.0f)})).segmentsCross(floor, OrientedBox{}, 0));
}

// Split quads: two triangles sharing a diagonal, between two random point sets. Whatever TriangleTree::occlusion
// proves is checked against an independent double-precision test of each segment between the sets' points: a Whole
// proof has every segment meeting a triangle, and every segment a Split proof's covers() accepts meets one. Quads
// are convex, folded along the diagonal (halves off one plane), or darts (not convex: the section may leave them),
// with random windings; the sections straddle the diagonal often enough that most proofs are splits.
TEST(CertainVisibility, ASplitQuadCoversEverySegmentItProves) {
  std::mt19937 rng(3131);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f), unit(0.0f, 1.0f);
  int whole = 0, split = 0, none = 0, dartProofs = 0;
  uint64_t covered = 0, uncovered = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    const glm::vec3 n = randomUnit(rng), centre(0.3f * u(rng), 0.3f * u(rng), 0.3f * u(rng));
    const glm::vec3 t = glm::normalize(glm::cross(n, randomUnit(rng))), b = glm::cross(n, t);
    const float sx = 0.2f + 0.6f * unit(rng), sy = 0.2f + 0.6f * unit(rng);
    glm::vec3 q[4] = {centre - sx * t - sy * b, centre + sx * t - sy * b, centre + sx * t + sy * b,
                      centre - sx * t + sy * b};
    for (glm::vec3& c : q) c += 0.1f * glm::min(sx, sy) * (u(rng) * t + u(rng) * b);  // still convex
    const int kind = trial % 4;  // 0, 1: convex; 2: folded along the diagonal q0–q2; 3: a dart
    if (kind == 2) q[3] += (0.3f * u(rng)) * n;
    if (kind == 3) q[3] = glm::mix(q[3], q[1], 0.55f + 0.3f * unit(rng));  // past the diagonal: not convex
    std::vector<std::array<glm::vec3, 3>> tris = {{q[0], q[1], q[2]}, {q[0], q[2], q[3]}};
    if (rng() % 2) std::swap(tris[1][0], tris[1][1]);  // the other winding
    // Sets on either side, within about the quad's extent of its centre, on planes off every axis.
    const float reach = 0.8f * std::max(sx, sy);
    const glm::vec3 ca = centre + (0.1f + 0.8f * unit(rng)) * n + reach * (u(rng) * t + u(rng) * b);
    const glm::vec3 cb = centre - (0.1f + 0.8f * unit(rng)) * n + reach * (u(rng) * t + u(rng) * b);
    const std::vector<glm::vec3> a = patchPoints(ca, randomUnit(rng), 0.05f + 0.4f * unit(rng), rng);
    const std::vector<glm::vec3> pb = patchPoints(cb, randomUnit(rng), 0.05f + 0.4f * unit(rng), rng);
    const Scene scene = triangles(tris);
    const TriangleTree tree(scene);
    const OrientedBox boxA = orientedBoxOf(a.data(), a.size(), randomUnit(rng));
    const OrientedBox boxB = orientedBoxOf(pb.data(), pb.size(), randomUnit(rng));
    auto meets = [&](const glm::vec3& p, const glm::vec3& x) {
      return segmentMeets(glm::dvec3(p), glm::dvec3(x), tris[0]) || segmentMeets(glm::dvec3(p), glm::dvec3(x), tris[1]);
    };
    for (uint32_t first : {0u, 1u}) {
      SplitOccluder occluder;
      const Occlusion o = tree.occlusion(boxA, boxB, first, &occluder);
      if (tree.segmentsCross(boxA, boxB, first)) {
        EXPECT_EQ(o, Occlusion::Whole);
      }
      dartProofs += kind == 3 && o != Occlusion::None ? 1 : 0;
      if (o == Occlusion::None) {
        ++none;
        continue;
      }
      (o == Occlusion::Whole ? whole : split)++;
      for (const glm::vec3& p : a)
        for (const glm::vec3& x : pb) {
          const bool proven = o == Occlusion::Whole || occluder.covers(p, x);
          if (o == Occlusion::Split) (proven ? covered : uncovered)++;
          if (proven) {
            EXPECT_TRUE(meets(p, x)) << "trial " << trial << ", first " << first;
          }
          if (o == Occlusion::Split) {
            EXPECT_EQ(occluder.covers(p, x), occluder.covers(x, p));
          }
        }
    }
  }
  std::printf("%d whole, %d split, %d none (%d on darts); split segments: %llu covered, %llu cast\n", whole, split,
              none, dartProofs, static_cast<unsigned long long>(covered), static_cast<unsigned long long>(uncovered));
  EXPECT_GT(whole, 100);
  EXPECT_GT(split, 300);
  EXPECT_GT(none, 1000);
  EXPECT_GT(dartProofs, 20);  // a section inside one of a dart's halves
  // A segment is left to its ray only where it crosses within the margin of the diagonal: almost never.
  EXPECT_LT(uncovered * 1000, covered);
}

// A quad's two halves, and what each is proven for: the boxes' section straddles the diagonal, so neither triangle
// covers it alone, the two do; not when the quad is alpha-masked, not when the section leaves the quad, not for a
// neighbour across a different edge.
TEST(CertainVisibility, TheTwoHalvesOfAQuadCoverASectionAcrossItsDiagonal) {
  const OrientedBox floor = flatBox(0.4f, 0.01f, 0.4f, {0, 1, 0}), ceiling = flatBox(0.4f, 0.99f, 0.4f, {0, -1, 0});
  // The section: x, z in [0.4, 0.6], across the diagonal x = z of the square [0, side]^2 at height 0.5.
  auto quad = [](float side) {
    const glm::vec3 p0(0, 0.5f, 0), p1(side, 0.5f, 0), p2(side, 0.5f, side), p3(0, 0.5f, side);
    return std::vector<std::array<glm::vec3, 3>>{{p0, p1, p2}, {p0, p2, p3}};
  };
  auto proof = [&](const Scene& s, uint32_t first, SplitOccluder* occluder = nullptr) {
    SplitOccluder local;
    return TriangleTree(s).occlusion(floor, ceiling, first, occluder ? occluder : &local);
  };
  const Scene square = triangles(quad(1.0f));
  EXPECT_FALSE(TriangleTree(square).segmentsCross(floor, ceiling, 0));
  EXPECT_FALSE(TriangleTree(square).segmentsCross(floor, ceiling, 1));
  SplitOccluder occluder;
  ASSERT_EQ(proof(square, 0, &occluder), Occlusion::Split);
  EXPECT_EQ(proof(square, 1), Occlusion::Split);
  // Every segment off the diagonal by more than the margin is covered; one crossing on it is left to its ray.
  EXPECT_TRUE(occluder.covers({0.41f, 0.01f, 0.59f}, {0.41f, 0.99f, 0.59f}));
  EXPECT_TRUE(occluder.covers({0.5f, 0.01f, 0.49f}, {0.5f, 0.99f, 0.49f}));
  EXPECT_FALSE(occluder.covers({0.5f, 0.01f, 0.5f}, {0.5f, 0.99f, 0.5f}));
  EXPECT_FALSE(occluder.covers({0.45f, 0.01f, 0.55f}, {0.55f, 0.99f, 0.45f}));  // crosses at (0.5, 0.5)
  Scene masked = square;
  masked.materials[0].alphaMode = AlphaMode::Mask;
  EXPECT_EQ(proof(masked, 0), Occlusion::None);
  EXPECT_EQ(proof(triangles(quad(0.55f)), 0), Occlusion::None);  // the section passes beyond x, z = 0.55
  // A neighbour across an outer edge only (the square's half and a triangle beside it): no proof.
  std::vector<std::array<glm::vec3, 3>> beside = {
      quad(1.0f)[0], {glm::vec3(0, 0.5f, 0), glm::vec3(1, 0.5f, 0), glm::vec3(0.5f, 0.5f, -1)}};
  EXPECT_EQ(proof(triangles(beside), 0), Occlusion::None);
  // A section inside one half is a Whole proof, whichever half is asked first.
  const OrientedBox low = flatBox(0.6f, 0.01f, 0.1f, {0, 1, 0}), high = flatBox(0.6f, 0.99f, 0.1f, {0, -1, 0});
  EXPECT_EQ(TriangleTree(square).occlusion(low, high, 0, &occluder), Occlusion::Whole);
  EXPECT_EQ(TriangleTree(square).occlusion(low, high, 1, &occluder), Occlusion::Whole);
}

void expectSameAnswerWithFewerRays(const GatherResult& proven, const GatherResult& cast) {
  ASSERT_TRUE(proven.complete && cast.complete);
  EXPECT_TRUE(sameBits(proven.eInd, cast.eInd));
  EXPECT_TRUE(sameBits(proven.eIndNoVis, cast.eIndNoVis));
  EXPECT_EQ(cast.counters.raysCertain, 0u);
  EXPECT_EQ(proven.counters.raysCast + proven.counters.raysCertain, cast.counters.raysCast);
  // Every proven ray was unoccluded: the occluded ones are all still cast, and found.
  EXPECT_EQ(proven.counters.raysOccluded, cast.counters.raysOccluded);
  EXPECT_EQ(cast.counters.raysCertainOccluded, 0u);
  EXPECT_LE(proven.counters.raysCertainOccluded, proven.counters.raysCertain);
  EXPECT_LE(proven.counters.raysCertainSplit, proven.counters.raysCertainOccluded);
  EXPECT_EQ(cast.counters.raysCertainSplit, 0u);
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
  // The blocker is a quad split on its diagonal: much of its shadow is proven by its two halves together (45 k of
  // 102 k proven occlusions).
  EXPECT_GT(proven.counters.raysCertainSplit, proven.counters.raysCertainOccluded / 3);
}

// Tilted squares (no normal along an axis) with two small blockers between them, one of them grazing the segment
// from the emitter's corner to the receiver's: the refined proofs (sub-blocks, runs of 8) change no bit and miss no
// occluded ray.
TEST(CertainVisibility, TiltedSquaresWithSmallBlockersKeepTheirBits) {
  const glm::vec3 u = glm::normalize(glm::vec3(1.0f, 0.2f, 0.1f));
  const glm::vec3 v = glm::normalize(glm::cross(glm::vec3(0.3f, 1.0f, -0.2f), u));
  const glm::vec3 n = glm::normalize(glm::cross(u, v));  // the receiver's normal, off every axis
  const glm::vec3 lift = 1.0f * n + glm::vec3(0.1f, 0.0f, 0.15f);
  Scene scene;
  test::addQuad(scene, {0, 0, 0}, u, v);                                          // receiver, facing n
  test::addQuad(scene, lift, v, u);                                               // emitter above it, facing back
  test::addQuad(scene, 0.5f * lift + 0.3f * u + 0.3f * v, 0.08f * u, 0.08f * v);  // small blocker
  const glm::vec3 corner = lift, target = u + v;                                  // a segment the other one grazes
  const glm::vec3 graze = glm::mix(corner, target, 0.4f);
  test::addQuad(scene, graze, 0.1f * glm::normalize(glm::cross(target - corner, n)), 0.05f * n);
  const Rsm rsm = test::makeRsm(test::squareEmitter(lift, u, v, 1.0f, 16, -n, {1.0f, 0.5f, 0.25f}));
  const GBuffer gbuffer = test::squareReceiver({0, 0, 0}, u, v, 1.0f, 32, n);
  EmbreeScene embree(scene);
  GatherOptions options;
  options.tileSize = 16;
  const GatherResult proven = gatherReference(embree, rsm, gbuffer, options);
  options.certainVisibility = false;
  const GatherResult cast = gatherReference(embree, rsm, gbuffer, options);
  expectSameAnswerWithFewerRays(proven, cast);
  EXPECT_GT(proven.counters.raysCertain, cast.counters.raysCast / 4);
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
  EXPECT_GT(proven.counters.raysCertainOccluded, cast.counters.raysOccluded / 10);  // some occlusions proven
  EXPECT_GT(proven.counters.raysCertainSplit, 0u);  // the panel's quads, split on their diagonals
}

// The corners' missed edges four pairs at a time (AVX2) are the pair-by-pair definition's, and the definition is
// each segment's crossing tested on its own: random corners above and below a plane, offsets around the margin.
TEST(CertainVisibility, CornerPairsInFoursMissTheEdgesThatPairByPairDo) {
  std::mt19937 rng(31);
  std::uniform_real_distribution<double> u(-1.0, 1.0), height(0.01, 2.0);
  const double margin = 1e-3;
  int seen[3] = {0, 0, 0};  // none missed, one, two or more
  for (int trial = 0; trial < 4000; ++trial) {
    BoxCorners a, b;
    // Offsets well inside (0.5) but on the edges near the margin: all three edges (trial % 3 == 0), one of them
    // (1) or none (2, but one in four of those spread widely), so that every answer occurs.
    const int kind = trial % 3, nearEdge = (trial / 3) % 3;
    const double spread = kind == 2 && trial % 4 == 0 ? 1.0 : 0.02;
    for (int i = 0; i < 8; ++i) {
      a.height[i] = height(rng);
      b.height[i] = -height(rng);
      for (int k = 0; k < 3; ++k) {
        const bool near = kind == 0 || (kind == 1 && k == nearEdge) || spread == 1.0;
        a.along[k][i] = near ? 0.01 + spread * u(rng) : 0.5;
        b.along[k][i] = near ? 0.01 + spread * u(rng) : 0.5;
      }
    }
    int expect = 0;
    for (int p = 0; p < 8; ++p)
      for (int q = 0; q < 8; ++q) {
        const double f = a.height[p] / (a.height[p] - b.height[q]);
        for (int k = 0; k < 3; ++k)
          if (!(a.along[k][p] + (b.along[k][q] - a.along[k][p]) * f > margin)) expect |= 1 << k;
      }
    if ((expect & (expect - 1)) != 0) expect = 7;
    ++seen[expect == 0 ? 0 : expect == 7 ? 2 : 1];
    ASSERT_EQ(cornerEdgesMissed(a, b, margin, false), expect) << "trial " << trial;
    ASSERT_EQ(cornerEdgesMissed(a, b, margin, true), expect) << "trial " << trial;
  }
  for (int c = 0; c < 3; ++c) EXPECT_GT(seen[c], 0) << "answer class " << c << " never occurred";
}

}  // namespace
}  // namespace rsmref
