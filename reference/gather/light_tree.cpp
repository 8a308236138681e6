#include "reference/gather/light_tree.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <glm/common.hpp>
#include <glm/gtc/constants.hpp>
#include <glm/geometric.hpp>

namespace rsmref {
namespace {

// Relative slack for the float rounding of the kernel as gatherSet evaluates it (a few ulps, 1e-6 at most) and
// of the cosines' tests (a pair whose cosine is a rounding above 0 adds a term the size of that rounding).
constexpr double kRelativeSlack = 1e-4;
constexpr double kCosineSlack = 1e-5;

struct Builder {
  const LightTreeInput& in;
  std::vector<uint32_t> order;
  LightTree tree;
  double normalScale = 1.0;  // world units per unit of normal difference, for choosing splits

  int32_t build(size_t begin, size_t end) {
    const int32_t index = static_cast<int32_t>(tree.clusters.size());
    tree.clusters.emplace_back();
    LightCluster c = summarize(begin, end);
    if (end - begin > 1) {
      const size_t mid = begin + (end - begin) / 2;
      const int key = widestKey(begin, end);
      std::nth_element(order.begin() + begin, order.begin() + mid, order.begin() + end,
                       [&](uint32_t a, uint32_t b) { return keyOf(a, key) < keyOf(b, key); });
      c.left = build(begin, mid);
      c.right = build(mid, end);
    }
    tree.clusters[static_cast<size_t>(index)] = c;
    return index;
  }

  float keyOf(uint32_t light, int key) const {
    return key < 3 ? in.position[light][key] : in.normal[light][key - 3] * static_cast<float>(normalScale);
  }

  int widestKey(size_t begin, size_t end) const {
    int best = 0;
    float widest = -1.0f;
    for (int k = 0; k < 6; ++k) {
      float lo = std::numeric_limits<float>::max(), hi = -lo;
      for (size_t i = begin; i < end; ++i) {
        lo = std::min(lo, keyOf(order[i], k));
        hi = std::max(hi, keyOf(order[i], k));
      }
      if (hi - lo > widest) {
        widest = hi - lo;
        best = k;
      }
    }
    return best;
  }

  LightCluster summarize(size_t begin, size_t end) const {
    LightCluster c;
    c.lower = c.nearLower = glm::vec3(std::numeric_limits<float>::max());
    c.upper = c.nearUpper = glm::vec3(-std::numeric_limits<float>::max());
    c.minArea = std::numeric_limits<float>::max();
    c.maxArea = 0.0f;
    glm::dvec3 axis(0.0);
    for (size_t i = begin; i < end; ++i) {
      const uint32_t l = order[i];
      c.lower = glm::min(c.lower, in.position[l]);
      c.upper = glm::max(c.upper, in.position[l]);
      if (in.nearLower[l].x <= in.nearUpper[l].x) {
        c.nearLower = glm::min(c.nearLower, in.nearLower[l]);
        c.nearUpper = glm::max(c.nearUpper, in.nearUpper[l]);
      }
      c.flux += glm::dvec3(in.flux[l]);
      c.minArea = std::min(c.minArea, in.area[l]);
      c.maxArea = std::max(c.maxArea, in.area[l]);
      const glm::dvec3 n(in.normal[l]);
      const double len = glm::length(n);
      c.maxNormal = std::max(c.maxNormal, len);
      if (len > 0.0) axis += n / len;
    }
    const double axisLength = glm::length(axis);
    c.axis = axisLength > 0.0 ? axis / axisLength : glm::dvec3(0.0, 0.0, 1.0);
    for (size_t i = begin; i < end; ++i)
      c.coneSlack = std::max(c.coneSlack, glm::length(glm::dvec3(in.normal[order[i]]) - c.axis));
    // Doubles of float sums: rounded up by far more than their own rounding.
    c.flux *= 1.0 + 1e-12;
    c.coneSlack = c.coneSlack * (1.0 + 1e-9) + 1e-9;
    c.maxNormal *= 1.0 + 1e-9;
    if (end - begin == 1) c.light = order[begin];
    return c;
  }
};

}  // namespace

LightTree buildLightTree(const LightTreeInput& input) {
  Builder b{input, std::vector<uint32_t>(input.count), {}};
  std::iota(b.order.begin(), b.order.end(), 0u);
  if (input.count == 0) return {};
  glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
  for (size_t i = 0; i < input.count; ++i) {
    lo = glm::min(lo, input.position[i]);
    hi = glm::max(hi, input.position[i]);
  }
  // A normal's difference of 1 weighs as a quarter of the lights' extent: walls of a room split from one another
  // before a wall splits in halves.
  b.normalScale = std::max(1e-6, 0.25 * double(glm::length(hi - lo)));
  b.tree.clusters.reserve(2 * input.count);
  b.build(0, input.count);
  return std::move(b.tree);
}

namespace {

// The parallel-axis rule: a spread about the merged centroid is each child's plus its weight × its offset².
ClusterMoments mergedMoments(const ClusterMoments& a, const glm::dvec3& wa, const ClusterMoments& b,
                             const glm::dvec3& wb) {
  ClusterMoments m;
  auto offset2 = [](const glm::dvec3& p, const glm::dvec3& q) { return glm::dot(p - q, p - q); };
  for (int k = 0; k < 3; ++k) {
    const double w = wa[k] + wb[k];
    const double fa = w > 0.0 ? wa[k] / w : 0.5, fb = 1.0 - fa;
    m.centroid[k] = fa * a.centroid[k] + fb * b.centroid[k];
    m.normal[k] = fa * a.normal[k] + fb * b.normal[k];
    m.area[k] = fa * a.area[k] + fb * b.area[k];
    m.spread[k] = a.spread[k] + b.spread[k] + wa[k] * offset2(a.centroid[k], m.centroid[k]) +
                  wb[k] * offset2(b.centroid[k], m.centroid[k]);
    m.normalSpread[k] = a.normalSpread[k] + b.normalSpread[k] + wa[k] * offset2(a.normal[k], m.normal[k]) +
                        wb[k] * offset2(b.normal[k], m.normal[k]);
    // Rounded up well beyond the doubles' rounding of these sums.
    m.spread[k] = m.spread[k] * (1.0 + 1e-9) + 1e-300;
    m.normalSpread[k] = m.normalSpread[k] * (1.0 + 1e-9) + 1e-300;
  }
  return m;
}

}  // namespace

std::vector<ClusterMoments> clusterMoments(const LightTree& tree, const LightTreeInput& in) {
  std::vector<ClusterMoments> moments(tree.clusters.size());
  // Children follow their parent (build's order): from the last cluster back, each one's children are done.
  for (size_t c = tree.clusters.size(); c-- > 0;) {
    const LightCluster& cl = tree.clusters[c];
    ClusterMoments& m = moments[c];
    if (cl.leaf()) {
      for (int k = 0; k < 3; ++k) {
        m.centroid[k] = glm::dvec3(in.position[cl.light]);
        m.normal[k] = glm::dvec3(in.normal[cl.light]);
      }
      m.area = glm::dvec3(double(in.area[cl.light]));
    } else {
      const size_t l = static_cast<size_t>(cl.left), r = static_cast<size_t>(cl.right);
      m = mergedMoments(moments[l], tree.clusters[l].flux, moments[r], tree.clusters[r].flux);
    }
  }
  return moments;
}

bool clusterBound(const VplKernel& kernel, const LightCluster& c, const glm::vec3& xf, const glm::vec3& nf,
                  glm::dvec3& bound) {
  const glm::dvec3 x(xf), n(nf);
  if (glm::all(glm::lessThanEqual(c.nearLower, xf)) && glm::all(glm::lessThanEqual(xf, c.nearUpper))) return false;
  const glm::dvec3 centre = 0.5 * (glm::dvec3(c.lower) + glm::dvec3(c.upper));
  const glm::dvec3 half = 0.5 * (glm::dvec3(c.upper) - glm::dvec3(c.lower));
  const glm::dvec3 offset = glm::abs(x - centre);
  const glm::dvec3 gap = glm::max(offset - half, glm::dvec3(0.0));
  const double dMin2 = glm::dot(gap, gap), dMin = std::sqrt(dMin2);
  const double dMax = glm::length(offset + half);
  bound = glm::dvec3(0.0);
  if (!(dMax > 0.0)) return false;
  // cos θ_x = n·(y − x)/|y − x| ≤ max_y n·(y − x) / d̂ (when that is positive).
  const double nLength = glm::length(n);
  const double numX = glm::dot(n, centre - x) + glm::dot(glm::abs(n), half);
  if (numX < -kCosineSlack * nLength * dMax) return true;  // the whole cluster is below x's horizon
  const double cosX = (numX > 0.0 ? std::min(nLength, numX / dMin) : 0.0) + kCosineSlack * nLength;
  // cos θ_p = n_p·(x − y)/d = axis·(x − y)/d + (n_p − axis)·(x − y)/d ≤ axis·(x − y)/d + coneSlack.
  const double numP = glm::dot(c.axis, x - centre) + glm::dot(glm::abs(c.axis), half);
  const double axisTerm = numP > 0.0 ? numP / dMin : numP / dMax;
  const double cosPRaw = axisTerm + c.coneSlack;
  if (cosPRaw < -kCosineSlack * c.maxNormal) return true;  // x is behind every light of the cluster
  const double cosP = std::min(c.maxNormal, std::max(cosPRaw, 0.0)) + kCosineSlack * c.maxNormal;
  double g;
  if (kernel.kind == KernelKind::Thesis) {
    // d²/max(d², m²)² ≤ 1/max(d̂², m²) for d ≥ d̂.
    const double m2 = double(kernel.minDistance) * double(kernel.minDistance);
    const double denom = std::max(dMin2, m2);
    if (!(denom > 0.0)) return false;
    g = cosP * cosX / denom;
  } else {
    const double denom = dMin2 + (kernel.discTerm ? double(c.minArea) / glm::pi<double>() : 0.0);
    if (!(denom > 0.0)) return false;
    g = cosP * cosX / (glm::pi<double>() * denom);
  }
  if (!std::isfinite(g)) return false;
  bound = c.flux * (g * (1.0 + kRelativeSlack));
  return true;
}

namespace {

// |Q|, |Q'|, |Q''| of Q(s) = c / (s (s + a)) at their worst for s ≥ s0 and a in [aMin, aMax] (each falls with s):
// with h = s (s + a), Q' = −c h'/h², Q'' = c (2h'² − h h'')/h³, h' = 2s + a, h'' = 2 > 0.
struct RadialBounds {
  double q, dq, ddq;
};
RadialBounds radialBounds(double c, double s0, double aMin, double aMax) {
  const double h = s0 * (s0 + aMin), dh = 2.0 * s0 + aMax;
  return {c / h, c * dh / (h * h), 2.0 * c * dh * dh / (h * h * h)};
}

}  // namespace

bool clusterEstimate(const VplKernel& kernel, const LightCluster& cl, const ClusterMoments& mo, const glm::vec3& xf,
                     const glm::vec3& nf, glm::dvec3& estimate, glm::dvec3& halfWidth) {
  estimate = halfWidth = glm::dvec3(0.0);
  glm::dvec3 upper, lower;
  if (!clusterBound(kernel, cl, xf, nf, upper) || !clusterLowerBound(kernel, cl, xf, nf, lower)) return false;
  if (!(lower.x + lower.y + lower.z > 0.0)) return false;  // a cosine may reach 0: G is not smooth over the cluster
  const glm::dvec3 x(xf), n(nf);
  const glm::dvec3 centre = 0.5 * (glm::dvec3(cl.lower) + glm::dvec3(cl.upper));
  const glm::dvec3 half = 0.5 * (glm::dvec3(cl.upper) - glm::dvec3(cl.lower));
  const glm::dvec3 offset = glm::abs(x - centre);
  const glm::dvec3 gap = glm::max(offset - half, glm::dvec3(0.0));
  const double s0 = glm::dot(gap, gap), uMax2 = glm::dot(offset + half, offset + half), uMax = std::sqrt(uMax2);
  double c, aMin, aMax;
  if (kernel.kind == KernelKind::Thesis) {
    if (!(s0 >= double(kernel.minDistance) * double(kernel.minDistance))) return false;  // the clamp is within reach
    c = 1.0;
    aMin = aMax = 0.0;
  } else {
    c = 1.0 / glm::pi<double>();
    aMin = kernel.discTerm ? double(cl.minArea) / glm::pi<double>() : 0.0;
    aMax = kernel.discTerm ? double(cl.maxArea) / glm::pi<double>() : 0.0;
  }
  if (!(s0 > 0.0)) return false;
  const RadialBounds q = radialBounds(c, s0, aMin, aMax);
  const double nLength = glm::length(n);
  // ‖∇F‖ ≤ 2|n||u| Q + 2|n||u|³|Q'|, and per unit |m̄| the Hessian bound of m̄·F.
  const double lipschitz = 2.0 * nLength * uMax * (q.q + uMax2 * q.dq);
  const double hessianPerNormal =
      nLength * (2.0 * q.q + 8.0 * uMax2 * q.dq + uMax2 * (2.0 * q.dq + 4.0 * q.ddq * uMax2));
  const double areaShare = (aMax - aMin) / (s0 + aMin);
  for (int k = 0; k < 3; ++k) {
    const double w = cl.flux[k] / (1.0 + 1e-12);
    if (!(w > 0.0)) continue;
    const glm::dvec3 u = mo.centroid[k] - x, m = mo.normal[k];
    const double s = glm::dot(u, u);
    const double a = kernel.kind == KernelKind::Thesis ? 0.0 : (kernel.discTerm ? mo.area[k] / glm::pi<double>() : 0.0);
    estimate[k] = w * (-glm::dot(m, u) * glm::dot(n, u)) * c / (s * (s + a));
    const double remainder = 0.5 * hessianPerNormal * glm::length(m) * mo.spread[k] +
                             lipschitz * std::sqrt(mo.normalSpread[k] * mo.spread[k]) + upper[k] * areaShare;
    // The gather's float kernel: its cosines (d·cos as float dot products) within kCosineSlack · |n| · d each, the
    // rest within kRelativeSlack of the value, which is within the upper bound.
    const double cosines = w * uMax2 * q.q * kCosineSlack * (nLength + cl.maxNormal + kCosineSlack);
    halfWidth[k] = (remainder + cosines) * (1.0 + 1e-9) + kRelativeSlack * upper[k];
  }
  if (!std::isfinite(estimate.x + estimate.y + estimate.z + halfWidth.x + halfWidth.y + halfWidth.z)) return false;
  return true;
}

bool clusterLowerBound(const VplKernel& kernel, const LightCluster& c, const glm::vec3& xf, const glm::vec3& nf,
                       glm::dvec3& lower) {
  const glm::dvec3 x(xf), n(nf);
  lower = glm::dvec3(0.0);
  if (glm::all(glm::lessThanEqual(c.nearLower, xf)) && glm::all(glm::lessThanEqual(xf, c.nearUpper))) return false;
  const glm::dvec3 centre = 0.5 * (glm::dvec3(c.lower) + glm::dvec3(c.upper));
  const glm::dvec3 half = 0.5 * (glm::dvec3(c.upper) - glm::dvec3(c.lower));
  const glm::dvec3 offset = glm::abs(x - centre);
  const glm::dvec3 gap = glm::max(offset - half, glm::dvec3(0.0));
  const double dMin2 = glm::dot(gap, gap);
  const double dMax2 = glm::dot(offset + half, offset + half), dMax = std::sqrt(dMax2);
  if (!(dMin2 > 0.0)) return true;  // x may be on a light: 0 is the bound
  // d·cos θ_x = n·(y − x) ≥ its least value over the box; d·cos θ_p ≥ axis·(x − y) − coneSlack · d.
  const double nLength = glm::length(n);
  const double numX = glm::dot(n, centre - x) - glm::dot(glm::abs(n), half);
  const double numP = glm::dot(c.axis, x - centre) - glm::dot(glm::abs(c.axis), half);
  const double cosX = numX / dMax - kCosineSlack * nLength;
  const double cosP = numP / dMax - c.coneSlack - kCosineSlack * c.maxNormal;
  if (!(cosX > 0.0) || !(cosP > 0.0)) return true;
  double g;
  if (kernel.kind == KernelKind::Thesis) {
    // d²/max(d², m²)² rises to d = m and falls after: its least value on [d̂, d̂max] is at an end.
    const double m2 = double(kernel.minDistance) * double(kernel.minDistance);
    auto f = [&](double d2) { return d2 / (std::max(d2, m2) * std::max(d2, m2)); };
    g = cosP * cosX * std::min(f(dMin2), f(dMax2));
  } else {
    const double denom = dMax2 + (kernel.discTerm ? double(c.maxArea) / glm::pi<double>() : 0.0);
    g = cosP * cosX / (glm::pi<double>() * denom);
  }
  if (!std::isfinite(g)) return true;
  // The flux was rounded up by 1e-12 (summarize): the sum of the lights' own fluxes is above this.
  lower = c.flux * (g * (1.0 - kRelativeSlack) * (1.0 - 1e-11));
  return true;
}

}  // namespace rsmref
