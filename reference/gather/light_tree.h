#pragma once
// A light tree over one RSM's pixel lights (Lightcuts: Walter, Fernandez, Arbree, Bala, Donikian & Greenberg,
// "Lightcuts: A Scalable Approach to Illumination", SIGGRAPH 2005): a binary tree whose clusters carry the box
// of their lights' positions, a cone of their normals and their summed flux, so that one number bounds what a
// whole cluster can add to a shading point. The certified reference (certified_gather.h) refines a pixel's cut
// of this tree until the bounds of the clusters left unrefined are small against what is already summed.
//
// The bound is of the one kernel (common/core/vpl_kernel.h: the thesis' Eq. 3.1–3.2, or its physical form) with
// visibility ≤ 1: for every light p of a cluster C at the point x with normal n,
//   Φ_p · G(x, n; x_p, n_p, A_p) · V ≤ Φ_p · Ĝ_C(x, n),   Ĝ_C = cosθ̂_p · cosθ̂_x / (d̂² + Â/π) · 1/π  (physical)
// with d̂ the distance from x to C's box, cosθ̂_x = max over the box of n·(y − x) / d̂, cosθ̂_p the same for the
// cone's axis plus the cone's width, and Â the cluster's least area (thesis kernel: cosθ̂_p cosθ̂_x / max(d̂², m²)).
// Margins cover the float rounding of the kernel as the gather evaluates it. Where x is within some light's near
// field (the patch form, a refined texel's sub-texels) the point bound does not hold: the cluster is unbounded
// and must be refined down to those lights, which are then summed exactly.
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

#include "common/core/vpl_kernel.h"

namespace rsmref {

struct LightCluster {
  glm::vec3 lower{0.0f}, upper{0.0f};          // box of the lights' positions
  glm::vec3 nearLower{0.0f}, nearUpper{0.0f};  // box of the lights' near fields (empty: lower > upper)
  glm::dvec3 axis{0.0};                        // normal cone: unit axis
  double coneSlack = 0.0;                      // ≥ |n_p − axis| for every light p of the cluster
  double maxNormal = 0.0;                      // ≥ |n_p|
  float minArea = 0.0f;                        // the least A_p
  float maxArea = 0.0f;                        // the largest A_p
  glm::dvec3 flux{0.0};                        // ≥ Σ Φ_p
  int32_t left = -1, right = -1;               // children; -1: a leaf, one light
  uint32_t light = 0;                          // a leaf's light (its index in the input)
  bool leaf() const { return left < 0; }
};

// The lights a tree is built over (arrays of count). nearLower/nearUpper: per light the box outside which it is
// the point form of the kernel (lower > upper: everywhere).
struct LightTreeInput {
  const glm::vec3* position = nullptr;
  const glm::vec3* normal = nullptr;
  const glm::vec3* flux = nullptr;
  const float* area = nullptr;
  const glm::vec3* nearLower = nullptr;
  const glm::vec3* nearUpper = nullptr;
  size_t count = 0;
};

// Per channel k of a cluster, with weights Φ_p,k: its lights' mean position ȳ_k, mean normal m̄_k and mean area, and
// their spreads Σ Φ_p,k |y_p − ȳ_k|² and Σ Φ_p,k |n_p − m̄_k|² (for clusterEstimate).
struct ClusterMoments {
  glm::dvec3 centroid[3]{}, normal[3]{};
  glm::dvec3 spread{0.0}, normalSpread{0.0}, area{0.0};
};

struct LightTree {
  std::vector<LightCluster> clusters;  // clusters[0] is the root (none when there are no lights)
};

// Median splits along the widest of the positions' and the (scaled) normals' extents.
LightTree buildLightTree(const LightTreeInput& input);

// Each cluster's moments (indexed as tree.clusters), from the lights the tree was built over (positions, normals,
// areas; the near-field boxes are not read). Not kept in the tree: 216 bytes a cluster that only clusterEstimate reads.
std::vector<ClusterMoments> clusterMoments(const LightTree& tree, const LightTreeInput& input);

// Per channel an upper bound of Σ_{p ∈ C} Φ_p · G · V at (x, n); false when none holds (x is within a light's near
// field, or d̂ = 0 without a disc term): the cluster must be refined.
bool clusterBound(const VplKernel& kernel, const LightCluster& cluster, const glm::vec3& x, const glm::vec3& n,
                  glm::dvec3& bound);

// Per channel a lower bound of Σ_{p ∈ C} Φ_p · G at (x, n) with V = 1 (the lights' kernel, no visibility): each
// light's G is at least Ĝmin = cosθ̌_p · cosθ̌_x / (d̂max² + Âmax/π) · 1/π, d̂max the distance to the box's farthest
// corner, cosθ̌_x = min over the box of n·(y − x) / d̂max when positive (else 0), cosθ̌_p likewise for the cone's axis
// less its width. So a cluster proven visible from x adds between this and clusterBound's bound. False where
// clusterBound has none (the near field).
bool clusterLowerBound(const VplKernel& kernel, const LightCluster& cluster, const glm::vec3& x, const glm::vec3& n,
                       glm::dvec3& lower);

// A second-order estimate of Σ_{p ∈ C} Φ_p · G at (x, n) with V = 1, per channel k: Φ_k · G(x, n; ȳ_k, m̄_k, Ā_k),
// within halfWidth. With u = y − x and s = |u|², G = P(u, m) · Q(s), P = −(m·u)(n·u) and Q = 1/(π s (s + A/π))
// (thesis: 1/s²), smooth where every light's two cosines are positive (clusterLowerBound's conditions). About the
// weighted centroid the first-order terms cancel (Σ Φ_p (y_p − ȳ) = 0, Σ Φ_p (n_p − m̄) = 0) and what is left is
//   ½ Ĥ Σ Φ_p |y_p − ȳ|²  +  L̂ (Σ Φ_p |n_p − m̄|²)^½ (Σ Φ_p |y_p − ȳ|²)^½  +  B · (Â_max − Â_min) / (π d̂² + Â_min),
// Ĥ a bound of m̄·∇²F over the box (F = −u (n·u) Q: ‖∇²P‖ Q + 2 ‖∇P‖ ‖∇Q‖ + |P| ‖∇²Q‖, each factor at its
// worst over d ∈ [d̂, d̂max]), L̂ of ‖∇F‖ (the normals' term, by Cauchy–Schwarz), B clusterBound's bound (the areas'
// term), plus the gather's float rounding of the cosines and the rest of the kernel. It falls as (size / distance)².
// False where it does not hold (near field, a cosine that may reach 0, the thesis kernel's clamp within the box): the
// cluster is then only known within [clusterLowerBound, clusterBound].
bool clusterEstimate(const VplKernel& kernel, const LightCluster& cluster, const ClusterMoments& moments,
                     const glm::vec3& x, const glm::vec3& n, glm::dvec3& estimate, glm::dvec3& halfWidth);

}  // namespace rsmref
