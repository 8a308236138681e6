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
