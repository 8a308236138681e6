#pragma once
// The one definition of how a pixel light (RSM texel, VPL) p lights a shading point x. The reference gather,
// every estimator, the tests and docs/port-contract.md use this function and nothing else.
//
//   E(x) += Φ_p · G(x, n; x_p, n_p, A_p)
//
// physical (default), a Lambertian emitter of flux Φ_p and area A_p (../shared/NOTES.md, "Radiometric
// conventions"): its intensity toward ω is Φ_p/π · cos θ_p, so
//   G = 1/π · max(0, n_p·(x − x_p)/d) · max(0, n·(x_p − x)/d) / (d² + A_p/π)
// The A_p/π term is the on-axis irradiance of a Lambertian disc of area A_p (E = Φ/π · 1/(d² + A/π) for a
// disc of radius r = sqrt(A/π)); it bounds the sum near the singularity d → 0 and vanishes as the RSM grows.
//
// thesis: Eq. 3.2 of the thesis exactly as printed, with I_p(ω) = Φ_p max(0, <n_p|ω>) from Eq. 3.1:
//   G = max(0, <n_p | x − x_p>) · max(0, <n | x_p − x>) / ||x − x_p||⁴
// (no 1/π, no disc term). Optionally ||x − x_p|| is clamped below by minDistance, a common guard.
#include <algorithm>
#include <cmath>
#include <type_traits>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>
#include <glm/gtc/constants.hpp>

namespace rsmref {

enum class KernelKind { Physical, Thesis };

struct VplKernel {
  KernelKind kind = KernelKind::Physical;
  bool discTerm = true;      // physical only: the + A_p/π term
  float minDistance = 0.0f;  // thesis only: d is clamped to at least this (world units); 0 = no clamp
};

constexpr float kInvPi = glm::one_over_pi<float>();
constexpr float kPi = glm::pi<float>();

// Geometry factor G (units 1/(sr·m²) · sr, i.e. E = Φ·G is in W/m²). Zero when either cosine is not positive.
inline float vplGeometryTerm(const VplKernel& kernel, const glm::vec3& pShade, const glm::vec3& nShade,
                             const glm::vec3& pVpl, const glm::vec3& nVpl, float areaVpl) {
  const glm::vec3 toShade = pShade - pVpl;
  const float d2 = glm::dot(toShade, toShade);
  const float cosVplTimesD = glm::dot(nVpl, toShade);       // = d · cos θ_p
  const float cosShadeTimesD = -glm::dot(nShade, toShade);  // = d · cos θ_x
  float g;
  if (kernel.kind == KernelKind::Thesis) {
    const float dd = std::max(d2, kernel.minDistance * kernel.minDistance);
    g = cosVplTimesD * cosShadeTimesD / (dd * dd);
  } else {
    const float denom = d2 + (kernel.discTerm ? areaVpl * kInvPi : 0.0f);
    g = kInvPi * (cosVplTimesD * cosShadeTimesD / d2) / denom;
  }
  // A select rather than early returns, so that a loop over many pairs (the reference gather) vectorizes;
  // the value is the same either way (a 0/0 of a rejected pair is discarded here, never returned).
  return (d2 > 0.0f) & (cosVplTimesD > 0.0f) & (cosShadeTimesD > 0.0f) ? g : 0.0f;
}

// The polynomial's coefficients in t², highest power first (shared with the eight-lane term, patch_terms.h).
constexpr int kContourAngleTerms = 8;
constexpr float kContourAngleCoefficients[kContourAngleTerms] = {-0.0040540580f, 0.0218612288f,  -0.0559098861f,
                                                                 0.0964200441f,  -0.1390853351f, 0.1994653599f,
                                                                 -0.3332985605f, 0.9999993329f};
// The contour's angle γ = atan2(y, x) for y > 0, in [0, π]: std::atan2 in double; in float a polynomial
// (Abramowitz & Stegun 4.4.49, |error| ≤ 2e-8 rad on [0, 1], ≈ 1e-7 in float arithmetic) after folding the angle
// into [0, π/4], several times cheaper than atan2f and accurate to float's precision.
inline double contourAngle(double y, double x) { return std::atan2(y, x); }
// atan(t) / t for t² = t2 in [0, 1], the polynomial above.
inline float atanOverT(float t2) {
  float poly = kContourAngleCoefficients[0];
  for (int c = 1; c < kContourAngleTerms; ++c) poly = poly * t2 + kContourAngleCoefficients[c];
  return poly;
}
inline float contourAngle(float y, float x) {
  const float ax = std::abs(x);
  const bool steep = y > ax;  // fold: atan2(y, |x|) = π/2 − atan(|x|/y) when y > |x|
  const float t = steep ? ax / y : y / ax;
  float a = atanOverT(t * t) * t;
  if (steep) a = 0.5f * kPi - a;
  return x < 0.0f ? kPi - a : a;
}

// Above this n·n_p a patch is taken as parallel to x's surface (texelPatchGeometryTermOf).
constexpr double kPatchParallelCos = 0.9999;

// The near field of the physical kernel (the reference gather only; estimators use the point form above): a
// pixel light p is the surface patch its texel covers (common/raster/texel_footprint.h), a uniform Lambertian
// emitter of radiance Φ_p / (π A). Its irradiance at x is L · Ω⊥, Ω⊥ the patch's projected solid angle after
// clipping it to x's upper hemisphere, by Lambert's contour formula (Lambert 1760; Baum, Rushmeier & Winget,
// "Improving Radiosity Solutions Through the Use of Analytically Determined Form-Factors", SIGGRAPH 1989):
//   Ω⊥ = ½ Σ_i γ_i · n·(u_i × u_{i+1}) / |u_i × u_{i+1}|,  u_i = v_i − x,  γ_i = angle(u_i, u_{i+1}),
// so G = Ω⊥ / (π A), in the same units as vplGeometryTerm, to which it tends as d²/A → ∞ (the point form's
// relative error is O(A/d²): it misses most of a patch that is closer than its own size, which is what
// happens along every edge where two lit surfaces meet). Zero when x is not in front of the patch.
// corners: a convex polygon of 3 to 8 vertices (either orientation) in the plane with normal nVpl.
// Real = double is the reference's default; Real = float (`reference --near-field-precision float`) is the same
// formula in float with the polynomial contourAngle (tests/test_core_patch_term.cpp states and asserts its error).
template <typename Real>
Real texelPatchGeometryTermOf(const glm::vec<3, Real>& pShade, const glm::vec<3, Real>& nShade,
                              const glm::vec<3, Real>& nVpl, const glm::vec<3, Real>* corners, int count, Real area) {
  using Vec = glm::vec<3, Real>;
  // In float the polygon is taken about x first: v − x of two nearby floats is exact, and the clipping below then
  // rounds at the patch's scale, not the scene's (at 3 m from the origin a 1 mm patch lost 1 % otherwise). In double
  // the origin is 0, and subtracting it changes no bit.
  const Vec origin = std::is_same<Real, float>::value ? pShade : Vec(Real(0));
  const Vec x = pShade - origin;
  Vec local[8];
  for (int i = 0; i < count && i < 8; ++i) local[i] = corners[i] - origin;
  if (!(glm::dot(nVpl, x - local[0]) > Real(0)) || !(area > Real(0))) return Real(0);
  // A patch parallel to x's surface and facing the same way lies below x's horizon: its term is 0 but for
  // the sliver a rounding tilt lifts above it, where the contour (x then in the patch's plane) is
  // ill-conditioned; 0 is exact to within that sliver (cos θ < 0.014).
  if (glm::dot(nShade, nVpl) > Real(kPatchParallelCos)) return Real(0);
  // Sutherland–Hodgman against the plane n·(v − x) ≥ 0: a convex polygon gains at most one vertex.
  if (count < 3 || count > 8) return Real(0);
  Vec clipped[9];
  int kept = 0;
  for (int i = 0; i < count; ++i) {
    const Vec &a = local[i], &b = local[(i + 1) % count];
    const Real ha = glm::dot(nShade, a - x), hb = glm::dot(nShade, b - x);
    if (ha >= Real(0)) clipped[kept++] = a;
    if ((ha >= Real(0)) != (hb >= Real(0))) clipped[kept++] = a + (ha / (ha - hb)) * (b - a);
  }
  if (kept < 3) return Real(0);
  Real sum = Real(0);
  if (std::is_same<Real, float>::value) {
    // γ_i and n·(u_i × u_{i+1}) / |u_i × u_{i+1}| do not change when u_i, u_{i+1} are scaled: in float the edges'
    // vectors are used as they are (the cost of the term was its roots and divisions). An edge that subtends less
    // than π/4 (a·b > 0 and |c|² ≤ (a·b)², c = a × b: most edges of a patch a texel or more away) has
    // γ = atan(t) = t·P(t²), t = |c| / (a·b), so its γ · n·c / |c| is P(t²) · n·c / (a·b): one division, no root.
    Vec rel[9];
    for (int i = 0; i < kept; ++i) rel[i] = clipped[i] - x;
    for (int i = 0; i < kept; ++i) {
      const Vec &a = rel[i], &b = rel[(i + 1) % kept];
      const Vec c = glm::cross(a, b);
      const Real cc = glm::dot(c, c);
      if (!(cc > Real(0))) continue;  // an edge through x's direction adds nothing
      const Real along = glm::dot(a, b), across = glm::dot(nShade, c);
      if (along > Real(0) && cc <= along * along) {
        const Real r = Real(1) / along;
        sum += atanOverT(cc * (r * r)) * (across * r);
      } else {
        const Real len = std::sqrt(cc);
        sum += contourAngle(len, along) * (across / len);
      }
    }
  } else {
    // Each vertex's direction once (an edge's two ends are its neighbours' too): the same values, half the roots.
    Vec dir[9];
    for (int i = 0; i < kept; ++i) dir[i] = glm::normalize(clipped[i] - x);
    for (int i = 0; i < kept; ++i) {
      const Vec &ua = dir[i], &ub = dir[(i + 1) % kept];
      const Vec c = glm::cross(ua, ub);
      const Real len = glm::length(c);
      if (!(len > Real(0))) continue;  // an edge through x's direction adds nothing
      sum += contourAngle(len, glm::dot(ua, ub)) * glm::dot(nShade, c) / len;
    }
  }
  // x is in front of the (convex) patch, so every term has the sign of the contour's orientation.
  return std::abs(Real(0.5) * sum) / (Real(kPi) * area);
}

inline double texelPatchGeometryTerm(const glm::dvec3& pShade, const glm::dvec3& nShade, const glm::dvec3& nVpl,
                                     const glm::dvec3* corners, int count, double area) {
  return texelPatchGeometryTermOf<double>(pShade, nShade, nVpl, corners, count, area);
}

// True when the pair can contribute at all (both cosines positive): the gather culls on this before casting.
inline bool vplFacesPoint(const glm::vec3& pShade, const glm::vec3& nShade, const glm::vec3& pVpl,
                          const glm::vec3& nVpl) {
  const glm::vec3 toShade = pShade - pVpl;
  return glm::dot(nVpl, toShade) > 0.0f && -glm::dot(nShade, toShade) > 0.0f;
}

}  // namespace rsmref
