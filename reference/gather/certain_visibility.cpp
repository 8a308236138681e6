#include "reference/gather/certain_visibility.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <glm/geometric.hpp>

namespace rsmref {

namespace {

constexpr uint32_t kLeafTriangles = 4;

struct Interval {
  double lo = std::numeric_limits<double>::max(), hi = -std::numeric_limits<double>::max();
  void add(double x) {
    lo = std::min(lo, x);
    hi = std::max(hi, x);
  }
};

// The hull of two boxes: its 16 corners and the axes that tend to separate it from scene geometry (the boxes' own
// axes, those crossed with the direction between them and with each other), each with the hull's interval.
struct Hull {
  std::array<glm::dvec3, 16> corner;
  glm::dvec3 lower{std::numeric_limits<double>::max()}, upper{-std::numeric_limits<double>::max()};
  glm::dvec3 between{0.0};  // from one box's centre to the other's
  std::vector<glm::dvec3> axis;
  std::vector<Interval> interval;
  std::array<glm::dvec3, 6> boxAxis;

  Interval project(const glm::dvec3& a) const {
    Interval r;
    for (const glm::dvec3& c : corner) r.add(glm::dot(c, a));
    return r;
  }
  void addAxis(const glm::dvec3& a) {
    const double len = glm::length(a);
    if (!(len > 1e-9)) return;
    axis.push_back(a / len);
    interval.push_back(project(axis.back()));
  }
};

Hull hullOf(const OrientedBox& a, const OrientedBox& b) {
  Hull h;
  int k = 0;
  for (const OrientedBox* box : {&a, &b})
    for (int c = 0; c < 8; ++c) {
      glm::dvec3 p = box->centre;
      for (int i = 0; i < 3; ++i) p += box->axis[i] * (((c >> i) & 1) ? box->half[i] : -box->half[i]);
      h.corner[static_cast<size_t>(k++)] = p;
      h.lower = glm::min(h.lower, p);
      h.upper = glm::max(h.upper, p);
    }
  h.between = b.centre - a.centre;
  for (int i = 0; i < 3; ++i) {
    h.boxAxis[static_cast<size_t>(i)] = a.axis[i];
    h.boxAxis[static_cast<size_t>(3 + i)] = b.axis[i];
  }
  for (const glm::dvec3& e : h.boxAxis) h.addAxis(e);
  for (const glm::dvec3& e : h.boxAxis) h.addAxis(glm::cross(h.between, e));
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) h.addAxis(glm::cross(a.axis[i], b.axis[j]));
  return h;
}

bool apart(const Interval& x, const Interval& y, double margin) { return x.lo > y.hi + margin || x.hi < y.lo - margin; }

// An axis (any length) separating the hull from the points by more than margin.
template <size_t N>
bool separatedOn(const Hull& h, const glm::dvec3& axis, const std::array<glm::dvec3, N>& points, double margin) {
  const double len = glm::length(axis);
  if (!(len > 1e-9)) return false;
  const glm::dvec3 a = axis / len;
  Interval p;
  for (const glm::dvec3& q : points) p.add(glm::dot(q, a));
  return apart(p, h.project(a), margin);
}

bool boxClear(const Hull& h, const glm::dvec3& lower, const glm::dvec3& upper, double margin) {
  for (int i = 0; i < 3; ++i)
    if (lower[i] > h.upper[i] + margin || upper[i] < h.lower[i] - margin) return true;
  const glm::dvec3 centre = 0.5 * (lower + upper), half = 0.5 * (upper - lower);
  for (size_t k = 0; k < h.axis.size(); ++k) {
    const double c = glm::dot(centre, h.axis[k]), r = glm::dot(half, glm::abs(h.axis[k]));
    if (apart({c - r, c + r}, h.interval[k], margin)) return true;
  }
  const std::array<glm::dvec3, 8> corners = {
      glm::dvec3(lower.x, lower.y, lower.z), glm::dvec3(upper.x, lower.y, lower.z),
      glm::dvec3(lower.x, upper.y, lower.z), glm::dvec3(upper.x, upper.y, lower.z),
      glm::dvec3(lower.x, lower.y, upper.z), glm::dvec3(upper.x, lower.y, upper.z),
      glm::dvec3(lower.x, upper.y, upper.z), glm::dvec3(upper.x, upper.y, upper.z)};
  for (int i = 0; i < 3; ++i) {
    glm::dvec3 e(0.0);
    e[i] = 1.0;
    if (separatedOn(h, glm::cross(e, h.between), corners, margin)) return true;
  }
  return false;
}

bool triangleClear(const Hull& h, const std::array<glm::dvec3, 3>& v, double margin) {
  const glm::dvec3 lower = glm::min(v[0], glm::min(v[1], v[2])), upper = glm::max(v[0], glm::max(v[1], v[2]));
  for (int i = 0; i < 3; ++i)
    if (lower[i] > h.upper[i] + margin || upper[i] < h.lower[i] - margin) return true;
  for (size_t k = 0; k < h.axis.size(); ++k) {
    Interval t;
    for (const glm::dvec3& q : v) t.add(glm::dot(q, h.axis[k]));
    if (apart(t, h.interval[k], margin)) return true;
  }
  const glm::dvec3 edge[3] = {v[1] - v[0], v[2] - v[1], v[0] - v[2]};
  if (separatedOn(h, glm::cross(edge[0], edge[1]), v, margin)) return true;
  for (const glm::dvec3& e : edge) {
    if (separatedOn(h, glm::cross(e, h.between), v, margin)) return true;
    for (const glm::dvec3& b : h.boxAxis)
      if (separatedOn(h, glm::cross(e, b), v, margin)) return true;
  }
  return false;
}

}  // namespace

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
  glm::dvec3 lo(std::numeric_limits<double>::max()), hi(-std::numeric_limits<double>::max());
  for (size_t i = 0; i < count; ++i) {
    const glm::dvec3 p(points[i]);
    const glm::dvec3 q(glm::dot(p, n), glm::dot(p, t), glm::dot(p, b));
    lo = glm::min(lo, q);
    hi = glm::max(hi, q);
  }
  const glm::dvec3 mid = 0.5 * (lo + hi);
  box.centre = mid.x * n + mid.y * t + mid.z * b;
  // Rounding of the frame's dot products (a few ulps of the coordinates) is far below the margin, but the box must
  // hold its points: widen it by a relative hair.
  box.half = 0.5 * (hi - lo) + glm::dvec3(1e-12 * (glm::length(box.centre) + glm::length(hi - lo)));
  box.empty = false;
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
  margin_ = kCertainMarginScale * (double(glm::length(scene.bounds.diagonal())) + largest);
  if (!std::isfinite(margin_)) margin_ = std::numeric_limits<double>::max();
  if (n == 0) return;
  nodes_.reserve(2 * (n / kLeafTriangles + 1));
  nodes_.push_back({});
  build();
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
  if (a.empty || b.empty) return false;
  if (nodes_.empty()) return true;
  const Hull h = hullOf(a, b);
  uint32_t stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    if (boxClear(h, node.lower, node.upper, margin_)) continue;
    if (node.count > 0) {
      for (uint32_t t = node.first; t < node.first + node.count; ++t)
        if (!triangleClear(h, {triangles_[t].v[0], triangles_[t].v[1], triangles_[t].v[2]}, margin_)) return false;
      continue;
    }
    if (top + 2 > 128) return false;  // deeper than any median-split tree of < 2^60 triangles: give up, cast rays
    stack[top++] = node.first + 1;
    stack[top++] = node.first;
  }
  return true;
}

}  // namespace rsmref
