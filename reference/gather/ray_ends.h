#pragma once
// Where the gather's visibility segments start and end: a surface point lifted off every surface it lies on.
//
// A point x (unit normal n) on a surface is lifted by ε along n, which clears its own surface. That alone fails
// where x also lies on another surface (docs/reference.md, "Ray ends"): on the edge of a floor and a wall, x
// lifted along the floor's normal still lies on the wall's plane, or — after the float rounding of a
// rasterized position — just behind it, so every ray from it starts inside the wall (issue: black lines along
// every concave edge). The quantity wanted there is the limit from the part of the surface that is seen: the
// side of each adjacent surface that the viewer (camera for G-buffer pixels, light for RSM texels) is on.
//
// So, for every triangle T within ε of x (Embree point query) that is not parallel to x's own surface, the lifted
// end is moved along T's plane normal until it lies at least η in front of T's plane on the viewer's side — or,
// where T lies wholly behind x's tangent plane (the other face of a convex edge, which no segment from x can
// reach), on the side of T's plane that x's own face lies on, so that a point rounded past a convex edge is
// taken back onto its face and never onto the other face's side (issue 30): η = kRayEndClearance × the point's
// largest coordinate (a few dozen ulps: past Embree's rounding, far below any real occluder's thickness). Nothing is
// moved through an occluder that the viewer does not see through, so no leak opens: the thinnest occluder still
// guaranteed to block is about η thick (7.6 µm at 1 m from the origin), where plain ε offsets along the segment would
// leak through anything thinner than ε.
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "reference/gather/embree_scene.h"

namespace rsmref {

// η relative to a point's largest absolute coordinate (2^-18 ≈ 3.8e-6: 32 ulps of float).
constexpr float kRayEndClearance = 0x1p-18f;

// Which side of a surface a point is seen from.
struct ViewerSide {
  enum class Kind { Point, Direction, Winding };
  Kind kind = Kind::Winding;
  glm::vec3 v{0.0f};  // Point: the viewer's position; Direction: unit vector toward the viewer

  static ViewerSide atPoint(const glm::vec3& eye) { return {Kind::Point, eye}; }
  static ViewerSide fromDirection(const glm::vec3& towardViewer) { return {Kind::Direction, towardViewer}; }
  // No viewer (the irradiance meter): the front side (counter-clockwise winding) of each triangle.
  static ViewerSide winding() { return {}; }
  // The viewer of a camera or light given by its view and OpenGL projection matrices: the eye of a perspective
  // projection, the view direction's opposite for an orthographic one.
  static ViewerSide ofView(const glm::mat4& viewFromWorld, const glm::mat4& clipFromView);
};

// The segment end for the surface point p with unit normal n: p + ε·n, moved off every adjacent surface to
// the viewer's side (above). Deterministic: the triangles found are visited in index order.
glm::vec3 liftedRayEnd(const EmbreeScene& scene, const glm::vec3& p, const glm::vec3& n, float epsilon,
                       const ViewerSide& viewer);

// Both ends of that move: the segment end, and the shading point p moved off the adjacent surfaces the same
// way (without the lift along n). A point exactly on a crease lies in the plane of the adjacent surface, which
// it then sees edge-on; the kernel evaluated η off it gives the limit from the seen side. Both are p + ε·n and
// p, bit for bit, where nothing was moved.
struct RayEnd {
  glm::vec3 end, shading;
};
RayEnd liftedRayEndAndShadingPoint(const EmbreeScene& scene, const glm::vec3& p, const glm::vec3& n, float epsilon,
                                   const ViewerSide& viewer);

// liftedRayEnd for count points, in parallel chunks (the same bits for any thread count).
void liftRayEnds(const EmbreeScene& scene, const glm::vec3* p, const glm::vec3* n, size_t count, float epsilon,
                 const ViewerSide& viewer, glm::vec3* ends);

}  // namespace rsmref
