// Shared by every pass of the GL port. Each function is the GLSL form of the definition named beside it; the
// port contract (docs/port-contract.md) and docs/conventions.md give the formulas.

const float kInvPi = 0.318309886183790671538;
const float kTwoPi = 6.2831855;  // float(2π), port contract §5

// docs/port-contract.md §1 (common/estimate/hash.h): pcg_hash of Jarzynski & Olano (JCGT 2020).
uint pcgHash(uint v) {
  uint state = v * 747796405u + 2891336453u;
  uint word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
  return (word >> 22u) ^ word;
}
uint hash4(uint x, uint y, uint seed, uint index) {
  return pcgHash(index + pcgHash(seed + pcgHash(y + pcgHash(x))));
}
// Top 24 bits as a float in [0, 1): exact.
float unitFloat(uint h) { return float(h >> 8u) * (1.0 / 16777216.0); }

// conventions.md §4 (common/raster/light_geometry.h, SpotCone): the glTF falloff, a hard cone when inner = outer.
float spotFalloff(float cosAxis, float cosInner, float cosOuter, bool hardCone) {
  if (hardCone) return cosAxis >= cosOuter ? 1.0 : 0.0;
  float t = clamp((cosAxis - cosOuter) / (cosInner - cosOuter), 0.0, 1.0);
  return t * t;
}

// conventions.md §9 (common/core/vpl_kernel.h, vplGeometryTerm): E(x) += Φ_p · G.
// kernelKind 0 = physical (1/π · cosθ_p cosθ_x / (d² + A_p/π) / d² ·d²…, with the disc term when discTerm),
// 1 = thesis Eq. 3.2 as printed (optionally with d clamped below by minDistance).
float vplGeometryTerm(int kernelKind, bool discTerm, float minDistance, vec3 pShade, vec3 nShade, vec3 pVpl,
                      vec3 nVpl, float areaVpl) {
  vec3 toShade = pShade - pVpl;
  float d2 = dot(toShade, toShade);
  float cosVplTimesD = dot(nVpl, toShade);
  float cosShadeTimesD = -dot(nShade, toShade);
  float g;
  if (kernelKind == 1) {
    float dd = max(d2, minDistance * minDistance);
    g = cosVplTimesD * cosShadeTimesD / (dd * dd);
  } else {
    float denom = d2 + (discTerm ? areaVpl * kInvPi : 0.0);
#ifdef RSMREF_FAULT_MISSING_INV_PI
    g = (cosVplTimesD * cosShadeTimesD / d2) / denom;  // planted fault: no 1/π
#else
    g = kInvPi * (cosVplTimesD * cosShadeTimesD / d2) / denom;
#endif
  }
  return (d2 > 0.0 && cosVplTimesD > 0.0 && cosShadeTimesD > 0.0) ? g : 0.0;
}

// The render targets hold row 0 = the top row (the contract's order): the geometry passes flip clip-space y
// and declare clockwise faces front-facing, which is the same triangle orientation as CCW in unflipped NDC.

// --precision fp16 (docs/port-contract.md §12): the value an RGBA16F target stores, rounded to nearest even as
// Imath's half does (common/core/image.cpp quantizeHalf). The GL spec lets an implementation round or truncate
// when it converts to 16-bit float, and Mesa's llvmpipe truncates (measured: 73 % of the G-buffer positions of
// data/cornell-box one half-ulp toward zero), so the shaders round explicitly; the store is then exact.
float roundToHalf(float v) {
  uint u = floatBitsToUint(v);
  uint sign = u & 0x80000000u;
  uint magnitude = u & 0x7fffffffu;
  if (magnitude >= 0x7f800000u) return v;                                  // inf, NaN
  if (magnitude >= 0x477ff000u) return uintBitsToFloat(sign | 0x7f800000u);  // rounds above 65504: inf
  if (magnitude < 0x38800000u) {                                           // half subnormal: multiples of 2⁻²⁴
    float scaled = abs(v) * 16777216.0;                                    // exact (power of two)
#ifdef RSMREF_FAULT_FP16_TRUNCATION
    float r = trunc(scaled) / 16777216.0;
#else
    float r = roundEven(scaled) / 16777216.0;
#endif
    return sign != 0u ? -r : r;
  }
  // Normal: keep 10 of the 23 mantissa bits, round to nearest even.
#ifndef RSMREF_FAULT_FP16_TRUNCATION
  magnitude += 0x00000fffu + ((magnitude >> 13u) & 1u);
#endif  // planted fault: without the increment the store truncates toward zero
  magnitude &= 0xffffe000u;
  return uintBitsToFloat(sign | magnitude);
}
vec4 storeTarget(vec4 v) {
#ifdef RSMREF_FP16
  return vec4(roundToHalf(v.x), roundToHalf(v.y), roundToHalf(v.z), roundToHalf(v.w));
#else
  return v;
#endif
}
