#pragma once
// Certain visibility: a proof, before any ray is cast, that every segment between two point sets is unoccluded.
//
// The gather's segments run from a pixel light's ray origin to a shading point's ray end (ray_ends.h). A segment
// lies in the convex hull of its two ends, so when the convex hull of a set A of ray ends and a set B of ray
// origins touches no triangle of the scene, every segment from B to A is unoccluded: V = 1 exactly, what the
// rays would have returned. The gather then adds those terms without casting (gather.cpp), in the same order,
// so that the sums keep their bits.
//
// The test is conservative: each set is bounded by an oriented box (its points' extents in a frame of its
// normal; flat for points on one plane), the hull of the two boxes stands for the hull of the sets, and a
// triangle (or a node of a bounding-volume tree over the triangles) counts as clear only when some axis
// separates it from that hull by more than a margin (separating axis theorem: any separating axis found is a
// proof; one not found only costs the rays). The hull's extent along an axis is the larger of the two boxes'
// supports (centre · a ± Σ half_k |axis_k · a|), exactly the extent of its 16 corners; the triangle's own plane
// is tried first (it separates most walls from a hull inside the room). The margin, kCertainMarginScale ×
// (scene diagonal + largest coordinate), keeps a triangle whose distance to the hull is within Embree's float
// rounding of the segment from passing for clear; it is below the default ray offset ε, so the surfaces the ends
// were lifted from stay clear.
//
// Proofs refine: a hull that fails names the triangles it may touch (its blockers), and a box within each of its
// boxes (orientedBoxWithin: the parent's frame, clamped to its extents) spans a hull within it, which only those
// blockers can touch; so smaller sets are proven against a handful of triangles, not the whole tree. A blocker
// may also be proven to cross every segment (segmentsCross): V = 0 exactly, what the rays would have returned.
// Most blockers are quads split on a diagonal, and a shadow's section straddles it: then the two triangles of the
// quad cross every segment together (TriangleTree::occlusion, SplitOccluder), and each segment is proven against
// the side of the diagonal it crosses, or cast where it crosses within the margin of the diagonal.
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

#include "common/scene/scene.h"

namespace rsmref {

constexpr double kCertainMarginScale = 1e-5;

// The oriented bounding box of a point set: centre + Σ_k axis[k] · [−half[k], half[k]], axes orthonormal.
struct OrientedBox {
  glm::dvec3 centre{0.0}, axis[3]{glm::dvec3(1, 0, 0), glm::dvec3(0, 1, 0), glm::dvec3(0, 0, 1)};
  glm::dvec3 half{0.0};
  bool empty = true;
};

// The box of points in a frame whose first axis is normal (unit; any unit vector gives a valid, looser box).
OrientedBox orientedBoxOf(const glm::vec3* points, size_t count, const glm::vec3& normal);
// The box of points (a subset of parent's points) in parent's frame, clamped to parent: it lies within parent.
OrientedBox orientedBoxWithin(const OrientedBox& parent, const glm::vec3* points, size_t count);

// A box's extent along an axis (any length): the centre's projection ± the support radius, as the proofs compute it;
// along world axis i (0, 1, 2) without the products by 0 and 1, the same interval for a finite box.
struct BoxExtent {
  double lo = 0.0, hi = 0.0;
};
BoxExtent boxExtentAlong(const OrientedBox& box, const glm::dvec3& axis);
BoxExtent boxExtentAlongWorldAxis(const OrientedBox& box, int i);

// Two triangles sharing an edge (a quad split on its diagonal) whose other edges hold every segment between two boxes
// more than the margin inside, each triangle's plane separating the boxes: a segment that crosses a triangle's plane
// more than the margin inside the shared edge crosses that triangle as segmentsCross's do, so its ray is answered.
struct SplitOccluder {
  glm::dvec3 normal[2]{};  // the triangles' unit normals and planes (normal · x = plane)
  double plane[2]{};
  glm::dvec3 inward[2]{};  // the shared edge's inward normal in each triangle's plane, at offset (inward · x = offset)
  double offset[2]{};
  double margin = 0.0;
  // A segment's end: its heights over the two planes and offsets inside the shared edge in each.
  struct End {
    double height[2], along[2];
  };
  End endOf(const glm::vec3& p) const;
  // Whether the segment from `from` to `to` (points of the two boxes) is proven to cross one of the triangles.
  bool coversEnds(const End& from, const End& to) const;
  bool covers(const glm::vec3& from, const glm::vec3& to) const { return coversEnds(endOf(from), endOf(to)); }
};

// The eight corners of a box against a triangle: their heights over its plane and their offsets inside its three
// edges (along the edges' inward normals).
struct BoxCorners {
  double height[8], along[3][8];
};
// The edges (bit k) that some segment between a corner of a and one of b crosses the plane not more than margin
// inside of, the crossing interpolated from the ends' offsets (the heights of opposite signs); 7 where two or more
// are. allowAvx2 = false: the scalar build even where the CPU has AVX2 (for the tests: both give the same answer).
int cornerEdgesMissed(const BoxCorners& a, const BoxCorners& b, double margin, bool allowAvx2 = true);

enum class Occlusion {
  None,   // not shown
  Whole,  // every segment crosses one triangle
  Split,  // every segment crosses one of two triangles sharing an edge (SplitOccluder)
};

// Points given as an array (count of them).
struct PointSpan {
  const glm::vec3* points = nullptr;
  size_t count = 0;
};

// A bounding-volume tree over the scene's triangles (median splits, axis-aligned boxes, in double precision).
class TriangleTree {
 public:
  explicit TriangleTree(const Scene& scene);
  // True when the convex hull of the two boxes is farther than margin() from every triangle (a proof of V = 1
  // for every segment between points of the two boxes); false when that cannot be shown.
  bool hullClear(const OrientedBox& a, const OrientedBox& b) const;
  // The triangles not shown clear of the hull of a and b (its blockers), appended to blockers: their number, or
  // −1 when there are more than cap (then blockers holds cap + 1 of them, a partial list).
  int hullBlockers(const OrientedBox& a, const OrientedBox& b, int cap, std::vector<uint32_t>& blockers) const;
  // hullBlockers for a hull within one whose blockers are listed (both boxes within those of that hull, as
  // orientedBoxWithin makes them): only the listed triangles can touch it.
  int blockersAmong(const OrientedBox& a, const OrientedBox& b, const uint32_t* listed, size_t count, int cap,
                    std::vector<uint32_t>& blockers) const;
  // True when the hull of a and b is clear of the count triangles listed: a proof of V = 1 where the hull lies
  // within one whose blockers they are (orientedBoxWithin of both boxes). On failure the triangle that failed it is
  // moved to the front of the list (the answer does not depend on the list's order).
  bool hullClearOf(const OrientedBox& a, const OrientedBox& b, uint32_t* triangles, size_t count) const;
  // hullClearOf where the boxes' points are given too (a's within a, b's within b): a triangle the boxes' hull
  // meets is still clear when its plane separates the points themselves by more than margin() (the segments lie
  // in the points' hull, within the boxes'). A box in its parent's frame is not flat where its points' plane is
  // tilted against that frame (a block across a crease, a wall a little off the axes), and then pokes through the
  // very surface its points were lifted off.
  bool hullClearOf(const OrientedBox& a, const OrientedBox& b, uint32_t* triangles, size_t count,
                   const PointSpan& pointsA, const PointSpan& pointsB) const;
  // Certain occlusion: true when every segment from a point of box a to a point of box b crosses the triangle
  // (a number from hullBlockers' lists): the triangle is opaque (not alpha-masked), its plane separates the boxes
  // by more than margin(), and the segments between the boxes' corners cross it more than margin() inside its
  // edges. The crossings of all segments between the boxes fill the hull's section by the plane, which is the convex
  // hull of those corner segments' crossings (the hull's edges that cross the plane join a corner of a to one of
  // b), so inside the triangle when they are. Embree then reports a hit for every such ray (back faces included:
  // EmbreeScene::hitsBackFaces), at a parameter strictly inside (0, 1).
  bool segmentsCross(const OrientedBox& a, const OrientedBox& b, uint32_t triangle) const;
  // segmentsCross for the triangle or, across the one edge its crossings fail, its neighbour there (the other half
  // of a split quad); else the two together (split filled in): every segment crosses one of them, and
  // SplitOccluder::covers tells which segments that proves.
  Occlusion occlusion(const OrientedBox& a, const OrientedBox& b, uint32_t triangle, SplitOccluder* split) const;
  double margin() const { return margin_; }
  size_t triangleCount() const { return triangles_.size(); }

 private:
  struct Node {
    glm::dvec3 lower, upper;
    uint32_t first = 0, count = 0;  // leaf: triangles [first, first + count); inner: count = 0, children first, first+1
  };
  struct Triangle {
    glm::dvec3 v[3];
    glm::dvec3 normal{0.0};               // unit (0 for a degenerate triangle)
    double planeLo = 0.0, planeHi = 0.0;  // the extent of normal · v over the three vertices (a few ulps wide)
    bool opaque = true;                   // not alpha-masked: every crossing is a hit
  };
  // A triangle's edges (k: from v[k] to v[k + 1]) as inward normals in its plane (inward · x = offset inside), and the
  // triangle across each edge (the same two vertices, its third vertex outside the edge; kNone: none), with that
  // edge's number there.
  struct Edges {
    static constexpr uint32_t kNone = ~0u;
    glm::dvec3 inward[3]{};
    double offset[3]{};
    uint32_t neighbour[3] = {kNone, kNone, kNone};
    uint8_t neighbourEdge[3] = {0, 0, 0};
    bool valid = false;  // a triangle of positive area
  };
  void build();
  void findEdges();
  // The edges (bit k) some segment between the boxes crosses the triangle's plane within margin() inside of, or
  // outside (it stops at two: then two of them); −1 when the triangle is not opaque or its plane does not separate
  // the boxes by more than margin().
  int edgesMissed(const OrientedBox& a, const OrientedBox& b, uint32_t triangle) const;
  std::vector<Node> nodes_;
  std::vector<Triangle> triangles_;
  std::vector<Edges> edges_;
  double margin_ = 0.0;
};

}  // namespace rsmref
