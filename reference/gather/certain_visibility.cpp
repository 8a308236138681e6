#include "reference/gather/certain_visibility.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <immintrin.h>

#include <glm/geometric.hpp>

#include "common/core/cpu.h"

namespace rsmref {

namespace {

constexpr uint32_t kLeafTriangles = 4;
// The hull's axes: the boxes' own six and the direction between them crossed with those six (the crosses of one
// box's axes with the other's, and of a triangle's edges with the boxes' axes, proved nothing more on the bundled
// and shared scenes and cost a third of the proofs' time). A triangle adds its plane and its edges crossed with the
// direction between the boxes.
constexpr int kHullAxes = 12;
// A node of the tree (an axis-aligned box) is also tried on the world axes crossed with the direction between the
// boxes: precomputed with the hull, after its own axes.
constexpr int kNodeAxes = kHullAxes + 3;

struct Interval {
  double lo = std::numeric_limits<double>::max(), hi = -std::numeric_limits<double>::max();
  void add(double x) {
    lo = std::min(lo, x);
    hi = std::max(hi, x);
  }
};

// The extent of a box along a (any length): its centre's ± its support radius.
Interval boxExtent(const OrientedBox& box, const glm::dvec3& a) {
  const double c = glm::dot(box.centre, a);
  const double r = box.half[0] * std::abs(glm::dot(box.axis[0], a)) + box.half[1] * std::abs(glm::dot(box.axis[1], a)) +
                   box.half[2] * std::abs(glm::dot(box.axis[2], a));
  return {c - r, c + r};
}

// The convex hull of two boxes: its extent along any axis is the union of theirs (the hull's support is the larger
// of the boxes' supports); the axes that tend to separate it from scene geometry come with their extents.
struct Hull {
  const OrientedBox* box[2];
  glm::dvec3 lower, upper;     // its axis-aligned bounds
  glm::dvec3 between{0.0};     // from one box's centre to the other's
  int axes = 0, nodeAxes = 0;  // axis[0, axes): the hull's; [axes, nodeAxes): the nodes' extra ones
  int next = 0;                // the next of the kHullAxes candidates (candidate) that more() tries
  std::array<glm::dvec3, kNodeAxes> axis;
  std::array<Interval, kNodeAxes> interval;

  Interval project(const glm::dvec3& a) const {
    const Interval x = boxExtent(*box[0], a), y = boxExtent(*box[1], a);
    return {std::min(x.lo, y.lo), std::max(x.hi, y.hi)};
  }
  // Whether unit axis u tells nothing new: a world axis (the bounds test those) or, up to its sign, one of axis[0,
  // axes). Boxes of axis-aligned walls have the world axes for their own, and their crosses with the direction
  // between the boxes repeat the nodes' and the edges' (an axis and its negation separate the same sets).
  bool repeats(const glm::dvec3& u) const {
    if ((u.x == 0.0 ? 1 : 0) + (u.y == 0.0 ? 1 : 0) + (u.z == 0.0 ? 1 : 0) >= 2) return true;
    for (int k = 0; k < axes; ++k) {
      const glm::dvec3& e = axis[static_cast<size_t>(k)];
      // u = ±e needs |u.x| = |e.x| (one test rejects most axes; negation is exact, so the same answer).
      if (std::abs(u.x) != std::abs(e.x)) continue;
      if (u == e || u == -e) return true;
    }
    return false;
  }
  void addAxis(const glm::dvec3& a) {
    const double len = glm::length(a);
    if (!(len > 1e-9)) return;
    const glm::dvec3 u = a / len;
    if (repeats(u)) return;
    axis[static_cast<size_t>(axes)] = u;
    interval[static_cast<size_t>(axes)] = project(u);
    ++axes;
  }
  // The hull's candidate axes in order: the boxes' own six, then the direction between them crossed with those six.
  glm::dvec3 candidate(int c) const {
    const glm::dvec3& e = box[(c % 6) / 3]->axis[c % 3];
    return c < 6 ? e : glm::cross(between, e);
  }
  // Adds the next candidate that is not a repeat (one axis more); false when none is left. The hull's axes are made
  // as a separation needs them (hullClearOf: a triangle is mostly cleared by its first few): the same axes in the same
  // order as all at once (addHullAxes), so the same answers.
  bool more() {
    while (next < kHullAxes) {
      const int before = axes;
      addAxis(candidate(next++));
      if (axes > before) return true;
    }
    return false;
  }
};

// boxExtent along world axis i: its dot products with the unit axis are the coordinates themselves (x · 1 + y · 0 +
// z · 0 = x for finite x), so the same interval without the products.
Interval boxExtentOnWorldAxis(const OrientedBox& box, int i) {
  const double c = box.centre[i];
  const double r = box.half[0] * std::abs(box.axis[0][i]) + box.half[1] * std::abs(box.axis[1][i]) +
                   box.half[2] * std::abs(box.axis[2][i]);
  return {c - r, c + r};
}

// The hull's bounds and the direction between the boxes, no axes yet (addHullAxes).
Hull hullBoundsOf(const OrientedBox& a, const OrientedBox& b) {
  Hull h;
  h.box[0] = &a;
  h.box[1] = &b;
  for (int i = 0; i < 3; ++i) {
    const Interval p = boxExtentOnWorldAxis(a, i), q = boxExtentOnWorldAxis(b, i);
    const Interval x{std::min(p.lo, q.lo), std::max(p.hi, q.hi)};
    h.lower[i] = x.lo;
    h.upper[i] = x.hi;
  }
  h.between = b.centre - a.centre;
  return h;
}

// forNodes: with the nodes' extra axes (for a walk of the tree).
void addHullAxes(Hull& h, bool forNodes) {
  while (h.more()) {
  }
  const int hullAxes = h.axes;
  for (int i = 0; i < (forNodes ? 3 : 0); ++i) {
    glm::dvec3 e(0.0);
    e[i] = 1.0;
    h.addAxis(glm::cross(e, h.between));
  }
  h.nodeAxes = h.axes;
  h.axes = hullAxes;
}

Hull hullOf(const OrientedBox& a, const OrientedBox& b, bool forNodes) {
  Hull h = hullBoundsOf(a, b);
  addHullAxes(h, forNodes);
  return h;
}

bool apart(const Interval& x, const Interval& y, double margin) { return x.lo > y.hi + margin || x.hi < y.lo - margin; }

bool outsideBounds(const Hull& h, const glm::dvec3& lower, const glm::dvec3& upper, double margin) {
  for (int i = 0; i < 3; ++i)
    if (lower[i] > h.upper[i] + margin || upper[i] < h.lower[i] - margin) return true;
  return false;
}

bool boxClear(const Hull& h, const glm::dvec3& lower, const glm::dvec3& upper, double margin) {
  if (outsideBounds(h, lower, upper, margin)) return true;
  const glm::dvec3 centre = 0.5 * (lower + upper), half = 0.5 * (upper - lower);
  for (int k = 0; k < h.nodeAxes; ++k) {
    const glm::dvec3& a = h.axis[static_cast<size_t>(k)];
    const double c = glm::dot(centre, a), r = glm::dot(half, glm::abs(a));
    if (apart({c - r, c + r}, h.interval[static_cast<size_t>(k)], margin)) return true;
  }
  return false;
}

// An axis (any length) separating the hull from the triangle by more than margin; not tried where it repeats a
// world axis or one of the hull's (triangleClearOfAxes has tried those).
bool separatedOn(const Hull& h, const glm::dvec3& axis, const glm::dvec3* v, double margin) {
  const double len = glm::length(axis);
  if (!(len > 1e-9)) return false;
  const glm::dvec3 a = axis / len;
  if (h.repeats(a)) return false;
  Interval p;
  for (int k = 0; k < 3; ++k) p.add(glm::dot(v[k], a));
  return apart(p, h.project(a), margin);
}

// The triangle v with unit normal (0: degenerate) whose vertices span [planeLo, planeHi] along it, cleared by the
// hull's bounds or the triangle's plane.
bool triangleClearOfBounds(const Hull& h, const glm::dvec3* v, const glm::dvec3& normal, double planeLo, double planeHi,
                           double margin) {
  const glm::dvec3 lower = glm::min(v[0], glm::min(v[1], v[2])), upper = glm::max(v[0], glm::max(v[1], v[2]));
  if (outsideBounds(h, lower, upper, margin)) return true;
  return normal != glm::dvec3(0.0) && apart({planeLo, planeHi}, h.project(normal), margin);
}

// The rest of triangleClear: the hull's axes (addHullAxes, or made here as needed: Hull::more) and the triangle's
// edges crossed with the direction between the boxes (by then every hull axis is made, which separatedOn's repeats
// rely on).
bool triangleClearOfAxes(Hull& h, const glm::dvec3* v, double margin) {
  for (int k = 0; k < h.axes || h.more(); ++k) {
    const glm::dvec3& a = h.axis[static_cast<size_t>(k)];
    Interval p;
    for (int j = 0; j < 3; ++j) p.add(glm::dot(v[j], a));
    if (apart(p, h.interval[static_cast<size_t>(k)], margin)) return true;
  }
  const glm::dvec3 edge[3] = {v[1] - v[0], v[2] - v[1], v[0] - v[2]};
  for (const glm::dvec3& e : edge)
    if (separatedOn(h, glm::cross(e, h.between), v, margin)) return true;
  return false;
}

bool triangleClear(Hull& h, const glm::dvec3* v, const glm::dvec3& normal, double planeLo, double planeHi,
                   double margin) {
  return triangleClearOfBounds(h, v, normal, planeLo, planeHi, margin) || triangleClearOfAxes(h, v, margin);
}

// Whether the plane of a triangle (unit normal, 0 for a degenerate one, its vertices spanning [planeLo, planeHi]
// along it) has every point of both sets on one side, farther than margin: a separating axis of their hull (at least
// one point given).
bool pointsApartFromPlane(const PointSpan& a, const PointSpan& b, const glm::dvec3& normal, double planeLo,
                          double planeHi, double margin) {
  if (normal == glm::dvec3(0.0) || a.count + b.count == 0) return false;
  Interval p;
  for (const PointSpan* set : {&a, &b})
    for (size_t i = 0; i < set->count; ++i) p.add(glm::dot(glm::dvec3(set->points[i]), normal));
  return apart(p, {planeLo, planeHi}, margin);
}

// Bounds the points in box's frame, widened by a relative hair (the frame's dot products round by a few ulps of the
// coordinates: far below the margin, but the box must hold its points) and clamped to [lo, hi] in that frame.
void boundIn(OrientedBox& box, const glm::vec3* points, size_t count, const glm::dvec3& lo, const glm::dvec3& hi) {
  glm::dvec3 qlo(std::numeric_limits<double>::max()), qhi(-std::numeric_limits<double>::max());
  for (size_t i = 0; i < count; ++i) {
    const glm::dvec3 p(points[i]);
    const glm::dvec3 q(glm::dot(p, box.axis[0]), glm::dot(p, box.axis[1]), glm::dot(p, box.axis[2]));
    qlo = glm::min(qlo, q);
    qhi = glm::max(qhi, q);
  }
  const glm::dvec3 mid = 0.5 * (qlo + qhi);
  const double hair = 1e-12 * (glm::length(mid) + glm::length(qhi - qlo));
  qlo = glm::max(qlo - glm::dvec3(hair), lo);
  qhi = glm::min(qhi + glm::dvec3(hair), hi);
  const glm::dvec3 c = 0.5 * (qlo + qhi);
  box.centre = c.x * box.axis[0] + c.y * box.axis[1] + c.z * box.axis[2];
  box.half = glm::max(0.5 * (qhi - qlo), glm::dvec3(0.0));  // 0, not negative, for points outside [lo, hi]
}

// Whether the segment from p to q crosses the triangle v (Möller and Trumbore 1997; rounding may answer either way
// at its edges: it only decides which proofs are not tried).
bool segmentCrosses(const glm::dvec3& p, const glm::dvec3& q, const glm::dvec3* v) {
  const glm::dvec3 d = q - p, e1 = v[1] - v[0], e2 = v[2] - v[0];
  const glm::dvec3 s = glm::cross(d, e2);
  const double det = glm::dot(e1, s);
  if (!(std::abs(det) > 0.0)) return false;
  const double inv = 1.0 / det;
  const glm::dvec3 o = p - v[0];
  const double u = glm::dot(o, s) * inv;
  if (u < 0.0 || u > 1.0) return false;
  const glm::dvec3 r = glm::cross(o, e1);
  const double w = glm::dot(d, r) * inv;
  if (w < 0.0 || u + w > 1.0) return false;
  const double t = glm::dot(e2, r) * inv;
  return t > 0.0 && t < 1.0;
}

}  // namespace

namespace {

// cornerEdgesMissed pair by pair (the definition).
int cornerEdgesMissedScalar(const BoxCorners& a, const BoxCorners& b, double margin) {
  int missed = 0;
  for (int p = 0; p < 8; ++p)
    for (int q = 0; q < 8; ++q) {
      // The heights have opposite signs, each beyond the margin: the division is well conditioned.
      const double f = a.height[p] / (a.height[p] - b.height[q]);
      for (int k = 0; k < 3; ++k)
        if (!(a.along[k][p] + (b.along[k][q] - a.along[k][p]) * f > margin)) missed |= 1 << k;
      if ((missed & (missed - 1)) != 0) return 7;  // two edges missed: no proof (occlusion)
    }
  return missed;
}

// cornerEdgesMissedScalar four pairs at a time (a's corner against four of b's): the same operations lane by lane.
__attribute__((target("avx2"))) int cornerEdgesMissedAvx2(const BoxCorners& a, const BoxCorners& b, double margin) {
  const __m256d bound = _mm256_set1_pd(margin);
  int missed = 0;
  for (int p = 0; p < 8; ++p) {
    const __m256d hp = _mm256_set1_pd(a.height[p]);
    for (int q = 0; q < 8; q += 4) {
      const __m256d f = _mm256_div_pd(hp, _mm256_sub_pd(hp, _mm256_loadu_pd(b.height + q)));
      for (int k = 0; k < 3; ++k) {
        const __m256d ap = _mm256_set1_pd(a.along[k][p]);
        const __m256d x = _mm256_add_pd(ap, _mm256_mul_pd(_mm256_sub_pd(_mm256_loadu_pd(b.along[k] + q), ap), f));
        // Not (x > margin), NaN included: as the scalar test's negation.
        if (_mm256_movemask_pd(_mm256_cmp_pd(x, bound, _CMP_NGT_UQ)) != 0) missed |= 1 << k;
      }
    }
    if ((missed & (missed - 1)) != 0) return 7;
  }
  return missed;
}

}  // namespace

BoxExtent boxExtentAlong(const OrientedBox& box, const glm::dvec3& axis) {
  const Interval x = boxExtent(box, axis);
  return {x.lo, x.hi};
}

BoxExtent boxExtentAlongWorldAxis(const OrientedBox& box, int i) {
  const Interval x = boxExtentOnWorldAxis(box, i);
  return {x.lo, x.hi};
}

int cornerEdgesMissed(const BoxCorners& a, const BoxCorners& b, double margin, bool allowAvx2) {
  return allowAvx2 && cpuHasAvx2() ? cornerEdgesMissedAvx2(a, b, margin) : cornerEdgesMissedScalar(a, b, margin);
}

OrientedBox orientedBoxOf(const glm::vec3* points, size_t count, const glm::vec3& normal) {
  OrientedBox box;
  if (count == 0) return box;
  const glm::dvec3 n = glm::normalize(glm::dvec3(normal));
  // The tangent from the world axis least aligned with n, so that a wall's or floor's box is axis-aligned.
  const glm::dvec3 an = glm::abs(n);
  glm::dvec3 helper(0.0);
  helper[an.x <= an.y && an.x <= an.z ? 0 : an.y <= an.z ? 1 : 2] = 1.0;
  const glm::dvec3 t = glm::normalize(glm::cross(n, helper)), b = glm::cross(n, t);
  box.axis[0] = n;
  box.axis[1] = t;
  box.axis[2] = b;
  box.empty = false;
  const glm::dvec3 none(std::numeric_limits<double>::max());
  boundIn(box, points, count, -none, none);
  return box;
}

OrientedBox orientedBoxWithin(const OrientedBox& parent, const glm::vec3* points, size_t count) {
  OrientedBox box;
  if (count == 0 || parent.empty) return box;
  for (int k = 0; k < 3; ++k) box.axis[k] = parent.axis[k];
  box.empty = false;
  glm::dvec3 lo, hi;
  for (int k = 0; k < 3; ++k) {
    const double c = glm::dot(parent.centre, parent.axis[k]);
    lo[k] = c - parent.half[k];
    hi[k] = c + parent.half[k];
  }
  boundIn(box, points, count, lo, hi);
  return box;
}

TriangleTree::TriangleTree(const Scene& scene) {
  const size_t n = scene.triangleCount();
  triangles_.resize(n);
  double largest = 0.0;
  for (size_t t = 0; t < n; ++t)
    for (int k = 0; k < 3; ++k) {
      const glm::dvec3 p(scene.positions[scene.indices[3 * t + static_cast<size_t>(k)]]);
      triangles_[t].v[k] = p;
      largest = std::max(largest, std::max(std::abs(p.x), std::max(std::abs(p.y), std::abs(p.z))));
    }
  for (Triangle& t : triangles_) {
    const glm::dvec3 n = glm::cross(t.v[1] - t.v[0], t.v[2] - t.v[0]);
    const double len = glm::length(n);
    if (!(len > 0.0) || !std::isfinite(len)) continue;
    t.normal = n / len;
    Interval plane;
    for (const glm::dvec3& v : t.v) plane.add(glm::dot(v, t.normal));
    t.planeLo = plane.lo;
    t.planeHi = plane.hi;
  }
  for (size_t t = 0; t < n; ++t) {
    const uint32_t m = t < scene.triangleMaterial.size() ? scene.triangleMaterial[t] : 0;
    triangles_[t].opaque = m < scene.materials.size() && scene.materials[m].alphaMode != AlphaMode::Mask;
  }
  margin_ = kCertainMarginScale * (double(glm::length(scene.bounds.diagonal())) + largest);
  if (!std::isfinite(margin_)) margin_ = std::numeric_limits<double>::max();
  if (n == 0) return;
  nodes_.reserve(2 * (n / kLeafTriangles + 1));
  nodes_.push_back({});
  build();
  findEdges();
}

// After build (which reorders the triangles): each edge's inward normal, and the triangle across it; where several
// share an edge (not a manifold), the one whose plane is closest to this one's.
void TriangleTree::findEdges() {
  edges_.assign(triangles_.size(), Edges{});
  struct EdgeKey {
    glm::dvec3 lo, hi;  // the edge's two vertices, lexicographically ordered
    uint32_t triangle;
    uint8_t edge;
  };
  auto less = [](const glm::dvec3& x, const glm::dvec3& y) {
    return x.x != y.x ? x.x < y.x : x.y != y.y ? x.y < y.y : x.z < y.z;
  };
  std::vector<EdgeKey> keys;
  keys.reserve(3 * triangles_.size());
  for (uint32_t t = 0; t < triangles_.size(); ++t) {
    const Triangle& tri = triangles_[t];
    Edges& e = edges_[t];
    if (tri.normal == glm::dvec3(0.0)) continue;
    e.valid = true;
    for (int k = 0; k < 3; ++k) {
      const glm::dvec3 &p = tri.v[k], &q = tri.v[(k + 1) % 3];
      // normal = (v1 − v0) × (v2 − v0), so normal × edge points inside.
      const glm::dvec3 m = glm::cross(tri.normal, q - p);
      const double len = glm::length(m);
      e.valid = e.valid && len > 0.0;
      e.inward[k] = len > 0.0 ? m / len : glm::dvec3(0.0);
      e.offset[k] = glm::dot(e.inward[k], p);
      keys.push_back({less(p, q) ? p : q, less(p, q) ? q : p, t, static_cast<uint8_t>(k)});
    }
  }
  auto keyLess = [&](const EdgeKey& x, const EdgeKey& y) {
    return less(x.lo, y.lo) || (x.lo == y.lo && less(x.hi, y.hi));
  };
  std::sort(keys.begin(), keys.end(), keyLess);
  // The neighbour's far vertex outside this triangle's edge: the two lie on either side of it (folded over, as a
  // dart's halves are, they would prove nothing together).
  auto across = [&](const EdgeKey& x, const EdgeKey& y) {
    const glm::dvec3& far = triangles_[y.triangle].v[(y.edge + 2) % 3];
    const Edges& e = edges_[x.triangle];
    return glm::dot(e.inward[x.edge], far) - e.offset[x.edge] < 0.0;
  };
  for (size_t first = 0; first < keys.size();) {
    size_t end = first + 1;
    while (end < keys.size() && keys[end].lo == keys[first].lo && keys[end].hi == keys[first].hi) ++end;
    for (size_t i = first; i < end; ++i) {
      double best = -1.0;
      for (size_t j = first; j < end; ++j) {
        if (keys[j].triangle == keys[i].triangle || !across(keys[i], keys[j])) continue;
        const double along =
            std::abs(glm::dot(triangles_[keys[i].triangle].normal, triangles_[keys[j].triangle].normal));
        if (along <= best) continue;
        best = along;
        edges_[keys[i].triangle].neighbour[keys[i].edge] = keys[j].triangle;
        edges_[keys[i].triangle].neighbourEdge[keys[i].edge] = keys[j].edge;
      }
    }
    first = end;
  }
}

// Median splits on the widest axis of the centroids, depth first; each inner node's two children are adjacent.
void TriangleTree::build() {
  struct Job {
    uint32_t slot, first, count;
  };
  std::vector<Job> stack = {{0, 0, static_cast<uint32_t>(triangles_.size())}};
  while (!stack.empty()) {
    const Job job = stack.back();
    stack.pop_back();
    glm::dvec3 lo(std::numeric_limits<double>::max()), hi(-std::numeric_limits<double>::max());
    glm::dvec3 clo = lo, chi = hi;
    for (uint32_t t = job.first; t < job.first + job.count; ++t) {
      glm::dvec3 c(0.0);
      for (const glm::dvec3& v : triangles_[t].v) {
        lo = glm::min(lo, v);
        hi = glm::max(hi, v);
        c += v / 3.0;
      }
      clo = glm::min(clo, c);
      chi = glm::max(chi, c);
    }
    Node& node = nodes_[job.slot];
    node.lower = lo;
    node.upper = hi;
    if (job.count <= kLeafTriangles) {
      node.first = job.first;
      node.count = job.count;
      continue;
    }
    const glm::dvec3 extent = chi - clo;
    const int axis = extent.x >= extent.y && extent.x >= extent.z ? 0 : extent.y >= extent.z ? 1 : 2;
    const uint32_t half = job.count / 2;
    auto centroid = [axis](const Triangle& t) { return t.v[0][axis] + t.v[1][axis] + t.v[2][axis]; };
    std::nth_element(triangles_.begin() + job.first, triangles_.begin() + job.first + half,
                     triangles_.begin() + job.first + job.count,
                     [&](const Triangle& x, const Triangle& y) { return centroid(x) < centroid(y); });
    const uint32_t children = static_cast<uint32_t>(nodes_.size());
    nodes_.resize(nodes_.size() + 2);
    nodes_[job.slot].first = children;
    nodes_[job.slot].count = 0;
    stack.push_back({children, job.first, half});
    stack.push_back({children + 1, job.first + half, job.count - half});
  }
}

bool TriangleTree::hullClear(const OrientedBox& a, const OrientedBox& b) const {
  std::vector<uint32_t> none;
  return hullBlockers(a, b, 0, none) == 0;
}

int TriangleTree::hullBlockers(const OrientedBox& a, const OrientedBox& b, int cap,
                               std::vector<uint32_t>& blockers) const {
  if (a.empty || b.empty) return -1;
  if (nodes_.empty()) return 0;
  Hull h = hullOf(a, b, true);
  uint32_t stack[128];
  int top = 0, found = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    if (boxClear(h, node.lower, node.upper, margin_)) continue;
    if (node.count > 0) {
      for (uint32_t t = node.first; t < node.first + node.count; ++t) {
        const Triangle& tri = triangles_[t];
        if (triangleClear(h, tri.v, tri.normal, tri.planeLo, tri.planeHi, margin_)) continue;
        blockers.push_back(t);
        if (++found > cap) return -1;
      }
      continue;
    }
    if (top + 2 > 128) return -1;  // deeper than any median-split tree of < 2^60 triangles: give up, cast rays
    stack[top++] = node.first + 1;
    stack[top++] = node.first;
  }
  return found;
}

int TriangleTree::blockersAmong(const OrientedBox& a, const OrientedBox& b, const uint32_t* listed, size_t count,
                                int cap, std::vector<uint32_t>& blockers) const {
  if (a.empty || b.empty) return -1;
  Hull h = hullOf(a, b, false);
  int found = 0;
  for (size_t k = 0; k < count; ++k) {
    const Triangle& tri = triangles_[listed[k]];
    if (triangleClear(h, tri.v, tri.normal, tri.planeLo, tri.planeHi, margin_)) continue;
    blockers.push_back(listed[k]);
    if (++found > cap) return -1;
  }
  return found;
}

bool TriangleTree::hullClearOf(const OrientedBox& a, const OrientedBox& b, uint32_t* triangles, size_t count) const {
  return hullClearOf(a, b, triangles, count, PointSpan{}, PointSpan{});
}

bool TriangleTree::hullClearOf(const OrientedBox& a, const OrientedBox& b, uint32_t* triangles, size_t count,
                               const PointSpan& pointsA, const PointSpan& pointsB) const {
  if (a.empty || b.empty) return false;
  if (count == 0) return true;
  // A blocker that the segment between the boxes' centres crosses is in the hull: no proof (found without the
  // hull's axes, the common case in a shadow).
  for (size_t k = 0; k < count; ++k) {
    const Triangle& tri = triangles_[triangles[k]];
    if (segmentCrosses(a.centre, b.centre, tri.v)) {
      std::swap(triangles[0], triangles[k]);
      return false;
    }
  }
  // The hull's axes only as a triangle needs them (most are cleared by the bounds or a plane, most others by the
  // first few axes).
  Hull h = hullBoundsOf(a, b);
  for (size_t k = 0; k < count; ++k) {
    const Triangle& tri = triangles_[triangles[k]];
    if (triangleClearOfBounds(h, tri.v, tri.normal, tri.planeLo, tri.planeHi, margin_) ||
        pointsApartFromPlane(pointsA, pointsB, tri.normal, tri.planeLo, tri.planeHi, margin_))
      continue;
    if (!triangleClearOfAxes(h, tri.v, margin_)) {
      std::swap(triangles[0], triangles[k]);  // a neighbouring hull likely meets it too: it is tried first there
      return false;
    }
  }
  return true;
}

bool TriangleTree::segmentsCross(const OrientedBox& a, const OrientedBox& b, uint32_t triangle) const {
  return edgesMissed(a, b, triangle) == 0;
}

int TriangleTree::edgesMissed(const OrientedBox& a, const OrientedBox& b, uint32_t triangle) const {
  if (a.empty || b.empty || triangle >= triangles_.size()) return -1;
  const Triangle& t = triangles_[triangle];
  const Edges& e = edges_[triangle];
  if (!t.opaque || !e.valid) return -1;
  const Interval ea = boxExtent(a, t.normal), eb = boxExtent(b, t.normal);
  const bool aAbove = ea.lo > t.planeHi + margin_ && eb.hi < t.planeLo - margin_;
  const bool bAbove = eb.lo > t.planeHi + margin_ && ea.hi < t.planeLo - margin_;
  if (!aAbove && !bAbove) return -1;
  // Per corner: its height over the plane and its offsets along the edges' inward normals; a segment's crossing is
  // then the interpolation of its ends' (linear along the segment).
  const double plane = 0.5 * (t.planeLo + t.planeHi);
  auto cornersOf = [&](const OrientedBox& box, BoxCorners& c) {
    for (int i = 0; i < 8; ++i) {
      glm::dvec3 p = box.centre;
      for (int k = 0; k < 3; ++k) p += box.axis[k] * (((i >> k) & 1) ? box.half[k] : -box.half[k]);
      c.height[i] = glm::dot(p, t.normal) - plane;
      for (int k = 0; k < 3; ++k) c.along[k][i] = glm::dot(e.inward[k], p) - e.offset[k];
    }
  };
  BoxCorners ca, cb;
  cornersOf(a, ca);
  cornersOf(b, cb);
  return cornerEdgesMissed(ca, cb, margin_);
}

Occlusion TriangleTree::occlusion(const OrientedBox& a, const OrientedBox& b, uint32_t triangle,
                                  SplitOccluder* split) const {
  const int missed = edgesMissed(a, b, triangle);
  if (missed == 0) return Occlusion::Whole;
  // Beyond two edges the section leaves any convex quad the triangle is half of.
  if (missed < 0 || (missed & (missed - 1)) != 0) return Occlusion::None;
  const int k = __builtin_ctz(static_cast<unsigned>(missed));
  const Edges& e = edges_[triangle];
  const uint32_t other = e.neighbour[k];
  if (other == Edges::kNone) return Occlusion::None;
  const int kOther = e.neighbourEdge[k];
  const int missedThere = edgesMissed(a, b, other);
  if (missedThere == 0) return Occlusion::Whole;
  if (missedThere != (1 << kOther) || split == nullptr) return Occlusion::None;
  const uint32_t tri[2] = {triangle, other};
  const int edge[2] = {k, kOther};
  for (int s = 0; s < 2; ++s) {
    const Triangle& t = triangles_[tri[s]];
    split->normal[s] = t.normal;
    split->plane[s] = 0.5 * (t.planeLo + t.planeHi);
    split->inward[s] = edges_[tri[s]].inward[edge[s]];
    split->offset[s] = edges_[tri[s]].offset[edge[s]];
  }
  split->margin = margin_;
  return Occlusion::Split;
}

SplitOccluder::End SplitOccluder::endOf(const glm::vec3& p) const {
  const glm::dvec3 x(p);
  End e;
  for (int s = 0; s < 2; ++s) {
    e.height[s] = glm::dot(x, normal[s]) - plane[s];
    e.along[s] = glm::dot(x, inward[s]) - offset[s];
  }
  return e;
}

bool SplitOccluder::coversEnds(const End& from, const End& to) const {
  for (int s = 0; s < 2; ++s) {
    // The crossing's offset is (along_to · h_from − along_from · h_to) / (h_from − h_to), the heights of opposite
    // signs beyond the margin (the boxes holding the ends are, edgesMissed): compared without the division.
    const double hp = from.height[s], hq = to.height[s], d = hp - hq;
    const double crossing = to.along[s] * hp - from.along[s] * hq, bound = margin * d;
    if (d > 0.0 ? crossing > bound : crossing < bound) return true;
  }
  return false;
}

}  // namespace rsmref
