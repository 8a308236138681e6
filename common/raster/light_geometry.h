#pragma once
// The one definition of the spot cone falloff and of an RSM texel's solid angle. The RSM flux (rsm_render),
// the direct light (direct), the tests and docs/conventions.md use these and nothing else.
#include <algorithm>
#include <cmath>

#include "common/scene/scene.h"

namespace rsmref {

// glTF KHR_lights_punctual spot falloff f(θ) for cosAxis = cos of the angle between the spot axis and the
// direction from the light to the point. Between the cones the spec's smooth ramp, squared:
//   t = clamp((cosAxis − cos θ_outer) / (cos θ_inner − cos θ_outer), 0, 1),  f = t².
// A hard cone (inner ≥ outer) is an exact step: f = 1 for cosAxis ≥ cos θ_outer, else 0 (the spec's sample
// code would instead ramp over cos-differences of 0.001, which breaks the power law Φ = I·2π(1 − cos θ_outer)).
// A point light is the cone of every direction: f = 1 (cosOuter below any cosine).
struct SpotCone {
  float cosInner = 1.0f, cosOuter = 0.0f;
  bool hard = true;
  explicit SpotCone(const Light& light)
      : cosInner(std::cos(light.innerConeAngle)),
        cosOuter(light.type == LightType::Point ? -2.0f : std::cos(light.outerConeAngle)),
        hard(light.type == LightType::Point || light.innerConeAngle >= light.outerConeAngle) {}
  float falloff(float cosAxis) const {
    if (hard) return cosAxis >= cosOuter ? 1.0f : 0.0f;
    const float t = std::clamp((cosAxis - cosOuter) / (cosInner - cosOuter), 0.0f, 1.0f);
    return t * t;
  }
};
inline float spotFalloff(const Light& light, float cosAxis) { return SpotCone(light).falloff(cosAxis); }

// Solid angle of the rectangle [0, x] × [0, y] on the plane z = 1 seen from the origin (signed: odd in x and
// in y): F(x, y) = atan(x·y / sqrt(1 + x² + y²)). Then the rectangle [x0, x1] × [y0, y1] subtends
//   Ω = F(x1, y1) − F(x0, y1) − F(x1, y0) + F(x0, y0).
// Double precision: a 512² texel subtends ~1e-5 sr, a difference of O(1) terms.
// Written with |x|, |y| and the sign applied last so that F is exactly odd in each argument and symmetric,
// F(−x, y) = −F(x, y) and F(x, y) = F(y, x) bit for bit: tables may then use the frustum's symmetry.
inline double rectangleSolidAngleCorner(double x, double y) {
  const double ax = std::abs(x), ay = std::abs(y);
  const double f = std::atan(ax * ay / std::sqrt(1.0 + (ax * ax + ay * ay)));
  return (x < 0.0) != (y < 0.0) ? -f : f;
}

// Image-plane coordinate (at unit distance) of texel corner i of n, for a frustum with tan(half fov) =
// tanHalfFov; (2i − n)/n is computed from an exact integer so that corner n − i is exactly −(corner i).
inline double texelCornerCoordinate(int i, int n, double tanHalfFov) {
  return static_cast<double>(2 * i - n) / n * tanHalfFov;
}

// Δω_p: the exact solid angle of texel (x, y) of a width × height perspective RSM with tan(half fov)
// tanHalfFov. Rows are mirrored (row 0 is the top) but the frustum is symmetric, so the corners are taken
// bottom-up; the value is the same by symmetry, and this is the definition.
inline double texelSolidAngle(int x, int y, int width, int height, double tanHalfFov) {
  const double x0 = texelCornerCoordinate(x, width, tanHalfFov), x1 = texelCornerCoordinate(x + 1, width, tanHalfFov);
  const double y0 = texelCornerCoordinate(y, height, tanHalfFov), y1 = texelCornerCoordinate(y + 1, height, tanHalfFov);
  return rectangleSolidAngleCorner(x1, y1) - rectangleSolidAngleCorner(x0, y1) - rectangleSolidAngleCorner(x1, y0) +
         rectangleSolidAngleCorner(x0, y0);
}

// Solid angle of a square pyramid of half-angle α (tan α = tanHalfFov): 4·F(t, t) = 4·asin(t² / (1 + t²)).
inline double squareFrustumSolidAngle(double tanHalfFov) {
  const double t2 = tanHalfFov * tanHalfFov;
  return 4.0 * std::asin(t2 / (1.0 + t2));
}

// Cosine of the angle between the light's axis and the centre of texel (x, y), from its image-plane
// coordinates (u, v) at unit distance: 1 / sqrt(1 + u² + v²).
inline float texelCentreCosAxis(int x, int y, int width, int height, double tanHalfFov) {
  const double u = (2.0 * x + 1.0) / width - 1.0, v = 1.0 - (2.0 * y + 1.0) / height;
  const double uu = u * tanHalfFov, vv = v * tanHalfFov;
  return static_cast<float>(1.0 / std::sqrt(1.0 + uu * uu + vv * vv));
}

// Texel world areas A_p = Δω·d² / cos θ_p (spot) or A_texel / cos θ_p (directional) are unbounded at grazing
// incidence; the cosine is clamped below by this (A_p ≤ 20× the footprint facing the light, θ_p ≈ 87.1°).
constexpr float kMinTexelCosine = 0.05f;

// A_p of a spot-light texel of solid angle dOmega whose surface point is d2 away (squared) at cosine cosP.
inline float spotTexelArea(double dOmega, float d2, float cosP) {
  return static_cast<float>(dOmega) * d2 / std::max(cosP, kMinTexelCosine);
}
// A_p of a directional-light texel of the given cross-section at cosine cosP.
inline float directionalTexelArea(float crossSection, float cosP) {
  return crossSection / std::max(cosP, kMinTexelCosine);
}

}  // namespace rsmref
