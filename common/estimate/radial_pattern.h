#pragma once
// The thesis's base sampling pattern (Algorithm 1, Fig. 3.1): P straight paths from the shading point's
// projection on the RSM, S samples per path near to far, density falling and weight growing with distance,
// and per shading point a slight rotation, scale and jitter of angles and radii from the per-pixel hash.
//
// Recipe (docs/port-contract.md, "Radial pattern"), for indirect-buffer pixel (x, y), with R = r_max in texels:
//   ξ_rot   = unitFloat(hash4(x, y, seed, 0)),  ξ_scale = unitFloat(hash4(x, y, seed, 1))
//   per path j: ξ_θ = unitFloat(hash4(x, y, seed, 2 + 2j)), u_j = unitFloat(hash4(x, y, seed, 3 + 2j))
//   θ_j  = (2π/P) · (j + ξ_rot + a·(ξ_θ − 1/2))          a = angleJitter (default 0.5)
//   R_s  = R · (1 + σ·ξ_scale)                            σ = scaleJitter (default 0.2)
//   τ_k  = (k + u_j)·(1/S),  r_k = R_s · τ_k²,  k = 0..S−1 (near to far; a sample with r_k > R is dropped)
//   w_k  = (2 · 2π/P) · R_s² · τ_k³ · (1/S)  = (2π/P) · 2 R_s² (k + u_j)³ / S⁴   (texel² the sample stands for)
//   sample position (texel coordinates) = (s + r_k cos θ_j, t + r_k sin θ_j)
// Thesis Algorithm 1 jitters θ per sample (line 4); here θ is jittered per path so that every path stays a
// straight line, which the micro linear buffer's occluder argument (thesis 3.2) needs.
//
// Why w_k makes the sum unbiased for the all-texel sum within R (derivation in docs/port-contract.md): θ_j is
// uniform over a sector of width 2π/P (ξ_rot is uniform, so θ_j mod 2π/P is uniform whatever the jitter), and
// for fixed R_s, u_j is uniform in [0, 1) so r_k has density 1/(dr/du) = S²/(2 R_s t_k). In polar coordinates
// the area density of sample (j, k) is (P/2π) · S²/(2 R_s t_k) / r_k, and its inverse is w_k. The P·S samples
// tile the disc of radius R_s, so Σ w_k f(sample) has expectation ∫_{disc R_s} f dA; dropping r_k > R gives
// ∫_{disc R} f dA for every R_s ≥ R (that is why the scale jitter only enlarges). With f the per-texel
// contribution Φ_p·G (constant over a texel, texel area 1) that integral is the all-texel sum within R.
#include <cmath>
#include <cstdint>

#include <glm/gtc/constants.hpp>

#include "common/estimate/hash.h"

namespace rsmref {

struct RadialPatternParams {
  int paths = 15;             // P (thesis 4.4)
  int samplesPerPath = 10;    // S (thesis 4.4)
  float rmaxTexels = 128.0f;  // R
  float angleJitter = 0.5f;   // a: per-path angle jitter, in units of the sector 2π/P
  float scaleJitter = 0.2f;   // σ: per-pixel radius scale in [1, 1 + σ)
  uint32_t seed = 0;
};

struct RadialPath {
  float cosTheta = 1.0f, sinTheta = 0.0f;
  float u = 0.0f;        // radial offset u_j in [0, 1)
  float rScaled = 0.0f;  // R_s
};

constexpr float kTwoPi = glm::two_pi<float>();

// The pattern's formulas over float or a GCC vector of floats (the eight-lane sampler, radial_lanes.cpp): one
// definition, the same IEEE operations lane by lane. Always inlined: an out-of-line copy over eight-lane vectors in
// the sampler's SSE2 build would pass them in an ABI GCC warns about (-Wpsabi), and costs a call per sample.
//   R_s = R · (1 + σ · ξ_scale)
template <class F>
inline __attribute__((always_inline)) F radialPixelScaleOf(const RadialPatternParams& p, F xiScale) {
  return p.rmaxTexels * (1.0f + p.scaleJitter * xiScale);
}
//   θ_j = (2π/P) · ((j + ξ_rot) + a · (ξ_θ − 1/2))
template <class F>
inline __attribute__((always_inline)) F radialPathAngle(const RadialPatternParams& p, int j, F rotation, F xiTheta) {
  return (kTwoPi / static_cast<float>(p.paths)) *
         ((static_cast<float>(j) + rotation) + p.angleJitter * (xiTheta - 0.5f));
}
//   wScale = (2 · (2π/P)) · R_s²
template <class F>
inline __attribute__((always_inline)) F radialWeightScaleOf(const RadialPatternParams& p, F rScaled) {
  return (2.0f * (kTwoPi / static_cast<float>(p.paths))) * (rScaled * rScaled);
}
//   τ = (k + u_j) · invS,  r = R_s · τ²,  w = (wScale · (τ² · τ)) · invS
template <class F>
inline __attribute__((always_inline)) void radialSampleOf(F u, F rScaled, F weightScale, int k, float invS, F& r,
                                                          F& w) {
  const F tn = (static_cast<float>(k) + u) * invS;
  const F tn2 = tn * tn;
  r = rScaled * tn2;
  w = (weightScale * (tn2 * tn)) * invS;
}

inline float radialPixelScale(const RadialPatternParams& p, uint32_t x, uint32_t y) {
  return radialPixelScaleOf(p, unitFloat(hash4(x, y, p.seed, 1u)));
}

// cos θ and sin θ of a path by an exact float recipe instead of the C library's (docs/port-contract.md §5, "Path
// direction"), so that a port reproduces every sample position bit for bit: Cody–Waite reduction by π/2 in three
// parts (the first two have few enough bits that q·A and q·B are exact for |q| < 2^12), then the minimax
// polynomials of Cephes' sinf/cosf on [−π/4, π/4] (Moshier, "Methods and Programs for Mathematical Functions",
// 1989), about 1 ulp from the true values. Only IEEE multiplications, additions and floor, in the order written:
//   q = floor(θ · (2/π) + 0.5),  r = ((θ − q·A) − q·B) − q·C,  z = r·r
//   sin r = ((((S3·z + S2)·z + S1)·z)·r) + r,   cos r = (((C3·z + C2)·z + C1)·z)·z − 0.5·z + 1
//   quadrant int(q) & 3: 0 → (cos r, sin r), 1 → (−sin r, cos r), 2 → (−cos r, −sin r), 3 → (sin r, −cos r)
// Valid for |θ| < 2^12 (θ_j stays within [−π, 4π] for any angle jitter ≤ 1).
namespace path_direction {
constexpr float kTwoOverPi = glm::two_over_pi<float>();
constexpr float kA = 1.5703125f;  // π/2 = A + B + C, A and B with short mantissas
constexpr float kB = 4.837512969970703125e-4f;
constexpr float kC = 7.54978995489188216e-8f;
constexpr float kS1 = -1.6666654611e-1f, kS2 = 8.3321608736e-3f, kS3 = -1.9515295891e-4f;
constexpr float kC1 = 4.166664568298827e-2f, kC2 = -1.388731625493765e-3f, kC3 = 2.443315711809948e-5f;
}  // namespace path_direction

// The recipe after the quadrant q = floor(θ · K + 0.5): cos r and sin r, over float or a GCC vector of floats.
template <class F>
inline __attribute__((always_inline)) void pathCosSinReduced(F theta, F q, F& cosR, F& sinR) {
  using namespace path_direction;
  const F r = ((theta - q * kA) - q * kB) - q * kC;
  const F z = r * r;
  sinR = ((((kS3 * z + kS2) * z + kS1) * z) * r) + r;
  cosR = ((((kC3 * z + kC2) * z + kC1) * z) * z - 0.5f * z) + 1.0f;
}

inline void pathCosSin(float theta, float& cosTheta, float& sinTheta) {
  const float q = std::floor(theta * path_direction::kTwoOverPi + 0.5f);
  float cosR, sinR;
  pathCosSinReduced(theta, q, cosR, sinR);
  switch (static_cast<int>(q) & 3) {
    case 0:
      cosTheta = cosR;
      sinTheta = sinR;
      break;
    case 1:
      cosTheta = -sinR;
      sinTheta = cosR;
      break;
    case 2:
      cosTheta = -cosR;
      sinTheta = -sinR;
      break;
    default:
      cosTheta = sinR;
      sinTheta = -cosR;
      break;
  }
}

inline RadialPath radialPath(const RadialPatternParams& p, uint32_t x, uint32_t y, int j, float rotation,
                             float rScaled) {
  const float xiTheta = unitFloat(hash4(x, y, p.seed, 2u + 2u * static_cast<uint32_t>(j)));
  const float u = unitFloat(hash4(x, y, p.seed, 3u + 2u * static_cast<uint32_t>(j)));
  const float theta = radialPathAngle(p, j, rotation, xiTheta);
  RadialPath path;
  pathCosSin(theta, path.cosTheta, path.sinTheta);
  path.u = u;
  path.rScaled = rScaled;
  return path;
}

inline float radialRotation(const RadialPatternParams& p, uint32_t x, uint32_t y) {
  return unitFloat(hash4(x, y, p.seed, 0u));
}

// Radius r_k (texels) and weight w_k (texel²) of sample k on a path:
//   τ = (k + u_j) · invS,  r = R_s · τ²,  w = wScale · τ³ · invS
// with invS = float(1/S) and wScale = (2 · (2π/P)) · R_s² (both per path, in float). Multiplications instead of
// the divisions by S keep the sampler off the divider (the kernel already divides twice per sample).
struct RadialSample {
  float r, w;
};
inline float radialInvS(const RadialPatternParams& p) { return 1.0f / static_cast<float>(p.samplesPerPath); }
inline float radialWeightScale(const RadialPatternParams& p, const RadialPath& path) {
  return radialWeightScaleOf(p, path.rScaled);
}
inline RadialSample radialSample(const RadialPath& path, int k, float invS, float weightScale) {
  RadialSample s;
  radialSampleOf(path.u, path.rScaled, weightScale, k, invS, s.r, s.w);
  return s;
}
inline RadialSample radialSample(const RadialPatternParams& p, const RadialPath& path, int k) {
  return radialSample(path, k, radialInvS(p), radialWeightScale(p, path));
}

}  // namespace rsmref
