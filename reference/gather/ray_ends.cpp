#include "reference/gather/ray_ends.h"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>
#include <glm/mat4x4.hpp>
#include <glm/matrix.hpp>

#include "common/core/parallel.h"

namespace rsmref {

namespace {

// A triangle this close to parallel with the point's own surface is that surface (or one coplanar with it):
// the lift along n clears it, and moving along its normal could only undo the lift.
constexpr double kParallelCos = 0.99985;  // cos 1°
constexpr size_t kMaxAdjacentTriangles = 256;

// Squared distance from p to the triangle (a, b, c): Ericson, Real-Time Collision Detection, 5.1.5.
double distanceSquaredToTriangle(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
  const glm::dvec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = glm::dot(ab, ap), d2 = glm::dot(ac, ap);
  auto dist2 = [&](const glm::dvec3& q) { return glm::dot(p - q, p - q); };
  if (d1 <= 0.0 && d2 <= 0.0) return dist2(a);
  const glm::dvec3 bp = p - b;
  const double d3 = glm::dot(ab, bp), d4 = glm::dot(ac, bp);
  if (d3 >= 0.0 && d4 <= d3) return dist2(b);
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return dist2(a + ab * (d1 / (d1 - d3)));
  const glm::dvec3 cp = p - c;
  const double d5 = glm::dot(ab, cp), d6 = glm::dot(ac, cp);
  if (d6 >= 0.0 && d5 <= d6) return dist2(c);
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return dist2(a + ac * (d2 / (d2 - d6)));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0)
    return dist2(b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6))));
  const double denom = 1.0 / (va + vb + vc);
  return dist2(a + ab * (vb * denom) + ac * (vc * denom));
}

struct NearbyQuery {
  const Scene* scene;
  glm::dvec3 p;
  double radius2;
  std::vector<uint32_t>* triangles;
};

glm::dvec3 vertexOf(const Scene& scene, uint32_t triangle, int corner) {
  return glm::dvec3(scene.positions[scene.indices[3 * static_cast<size_t>(triangle) + corner]]);
}

bool collectNearby(RTCPointQueryFunctionArguments* args) {
  auto* q = static_cast<NearbyQuery*>(args->userPtr);
  const uint32_t t = args->primID;
  const Scene& s = *q->scene;
  if (distanceSquaredToTriangle(q->p, vertexOf(s, t, 0), vertexOf(s, t, 1), vertexOf(s, t, 2)) <= q->radius2)
    q->triangles->push_back(t);
  return false;  // the radius stays: every triangle within it is wanted
}

// Whether the triangle (a, b, c) lies wholly behind x's tangent plane (normal n), to within clearance: the
// other face of a convex edge (a box's top seen from its front face). Every segment the gather casts from x
// runs in front of that plane (its end is lifted by ε along n, and a pixel light behind it has cos θ_x ≤ 0
// and is culled), so no segment can reach the triangle and nothing it emits reaches x: the viewer's side of
// it means nothing. Moving x to it carried x across the edge, next to the other face's near-field patches,
// whose footprints overhang the edge (issue 30: E_ind 6.6 W/m² where its neighbours had 1); x is moved to
// its own face's side instead (ownFaceSideOf).
bool behindTangentPlane(const glm::dvec3& x, const glm::dvec3& n, const glm::dvec3& a, const glm::dvec3& b,
                        const glm::dvec3& c, double clearance) {
  return std::max({glm::dot(n, a - x), glm::dot(n, b - x), glm::dot(n, c - x)}) <= clearance;
}

// The other face T (plane normal m through a) of a convex edge at x: +1 or −1, the side of T's plane that x's own
// face lies on (its triangles among nearby: parallel to x's surface, through x), 0 where that is not clear. x
// belongs there: a point rounded a few µm past the edge (a pixel centre on the edge) would otherwise see T's
// near-field patches, whose footprints overhang the edge, from a hair's breadth (issue 30). Each triangle of
// x's face gives the corner farthest from T's plane; they must agree.
double ownFaceSideOf(const Scene& scene, const std::vector<uint32_t>& nearby, const glm::dvec3& x, const glm::dvec3& n,
                     const glm::dvec3& m, const glm::dvec3& a, double clearance) {
  double lowest = 0.0, highest = 0.0;
  for (uint32_t t : nearby) {
    const glm::dvec3 ta = vertexOf(scene, t, 0), tb = vertexOf(scene, t, 1), tc = vertexOf(scene, t, 2);
    const glm::dvec3 cr = glm::cross(tb - ta, tc - ta);
    const double len = glm::length(cr);
    if (!(len > 0.0) || std::abs(glm::dot(cr / len, n)) < kParallelCos) continue;
    if (std::abs(glm::dot(cr / len, x - ta)) > clearance) continue;  // parallel, but not x's plane
    for (const glm::dvec3& v : {ta, tb, tc}) {
      const double h = glm::dot(m, v - a);
      lowest = std::min(lowest, h);
      highest = std::max(highest, h);
    }
  }
  if (lowest < -clearance && highest > clearance) return 0.0;  // x's face runs on across T's plane: no edge
  return lowest < -clearance ? -1.0 : highest > clearance ? 1.0 : 0.0;
}

// +1 or −1: the side of the plane (unit normal m through p) that the viewer is on; 0 when the viewer is
// (nearly) in the plane, which then gives no side.
double viewerSideOf(const ViewerSide& viewer, const glm::dvec3& m, const glm::dvec3& p) {
  if (viewer.kind == ViewerSide::Kind::Winding) return 1.0;
  const glm::dvec3 toward = viewer.kind == ViewerSide::Kind::Point ? glm::dvec3(viewer.v) - p : glm::dvec3(viewer.v);
  const double along = glm::dot(m, toward);
  if (std::abs(along) <= 1e-6 * glm::length(toward)) return 0.0;
  return along > 0.0 ? 1.0 : -1.0;
}

}  // namespace

ViewerSide ViewerSide::ofView(const glm::mat4& viewFromWorld, const glm::mat4& clipFromView) {
  const glm::mat4 worldFromView = glm::inverse(viewFromWorld);
  // An OpenGL perspective projection has w_clip = −z_view (last row 0, 0, −1, 0); an orthographic one w = 1.
  if (clipFromView[3][3] == 0.0f) return atPoint(glm::vec3(worldFromView[3]));
  return fromDirection(glm::normalize(glm::vec3(worldFromView[2])));  // the view looks down −z
}

glm::vec3 liftedRayEnd(const EmbreeScene& embree, const glm::vec3& p, const glm::vec3& n, float epsilon,
                       const ViewerSide& viewer) {
  return liftedRayEndAndShadingPoint(embree, p, n, epsilon, viewer).end;
}

RayEnd liftedRayEndAndShadingPoint(const EmbreeScene& embree, const glm::vec3& p, const glm::vec3& n, float epsilon,
                                   const ViewerSide& viewer) {
  const glm::vec3 lifted = p + epsilon * n;
  const Scene& scene = embree.scene();
  if (scene.triangleCount() == 0) return {lifted, p};
  const float largest = std::max(
      {std::abs(p.x), std::abs(p.y), std::abs(p.z), std::abs(lifted.x), std::abs(lifted.y), std::abs(lifted.z)});
  const double clearance = double(kRayEndClearance) * std::max(largest, 1e-3f * embree.sceneScale());
  const double radius = double(epsilon) + 2.0 * clearance;

  std::vector<uint32_t> nearby;
  NearbyQuery q{&scene, glm::dvec3(p), radius * radius, &nearby};
  RTCPointQuery query;
  query.x = p.x;
  query.y = p.y;
  query.z = p.z;
  query.time = 0.0f;
  query.radius = static_cast<float>(radius);
  RTCPointQueryContext context;
  rtcInitPointQueryContext(&context);
  rtcPointQuery(embree.handle(), &query, &context, collectNearby, &q);
  if (nearby.empty()) return {lifted, p};
  std::sort(nearby.begin(), nearby.end());  // the order of the BVH's leaves must not reach the bits
  // A point among more triangles than this within ε (a degenerate fan, a mesh far finer than ε) keeps the lowest
  // indices: the work per point stays bounded.
  if (nearby.size() > kMaxAdjacentTriangles) nearby.resize(kMaxAdjacentTriangles);

  const glm::dvec3 pd(p), nd(n);
  glm::dvec3 end(lifted);
  bool moved = false;
  // A few passes: moving off one plane may put the end behind another (a corner of three surfaces).
  for (int pass = 0; pass < 4; ++pass) {
    bool movedThisPass = false;
    for (uint32_t t : nearby) {
      const glm::dvec3 a = vertexOf(scene, t, 0), b = vertexOf(scene, t, 1), c = vertexOf(scene, t, 2);
      const glm::dvec3 cr = glm::cross(b - a, c - a);
      const double len = glm::length(cr);
      if (!(len > 0.0)) continue;  // degenerate: no plane
      const glm::dvec3 m = cr / len;
      if (std::abs(glm::dot(m, nd)) >= kParallelCos) continue;
      const bool convex = behindTangentPlane(pd, nd, a, b, c, clearance);
      const double side = convex ? ownFaceSideOf(scene, nearby, pd, nd, m, a, clearance) : viewerSideOf(viewer, m, pd);
      if (side == 0.0) continue;
      const double height = side * glm::dot(m, end - a);  // signed distance toward the chosen side
      if (height < clearance) {
        end += (2.0 * clearance - height) * side * m;  // to 2η: rounding to float keeps it past η
        movedThisPass = true;
      }
    }
    moved = moved || movedThisPass;
    if (!movedThisPass) break;
  }
  if (!moved) return {lifted, p};
  return {glm::vec3(end), glm::vec3(pd + (end - glm::dvec3(lifted)))};
}

void liftRayEnds(const EmbreeScene& scene, const glm::vec3* p, const glm::vec3* n, size_t count, float epsilon,
                 const ViewerSide& viewer, glm::vec3* ends) {
  const int64_t grain = 256;
  const int64_t chunks = (static_cast<int64_t>(count) + grain - 1) / grain;
  parallelForChunks(chunks, 1, [&](int64_t begin, int64_t end) {
    for (int64_t c = begin; c < end; ++c) {
      const size_t i0 = static_cast<size_t>(c * grain), i1 = std::min(count, i0 + static_cast<size_t>(grain));
      for (size_t i = i0; i < i1; ++i) ends[i] = liftedRayEnd(scene, p[i], n[i], epsilon, viewer);
    }
  });
}

}  // namespace rsmref
