#pragma once
// The per-pixel randomness of the estimators: an integer hash of (pixel x, pixel y, seed, index), so that a GPU
// port reproduces every sample position bit for bit (docs/port-contract.md, "Per-pixel hash").
//
// pcgHash is the PCG-RXS-M-XS 32-bit permutation used as a hash by Jarzynski & Olano, "Hash Functions for GPU
// Rendering" (JCGT 2020), `pcg_hash` there:
//   state = v * 747796405 + 2891336453            (mod 2^32)
//   word  = ((state >> ((state >> 28) + 4)) ^ state) * 277803737
//   hash  = (word >> 22) ^ word
// Four inputs are chained (each step adds the next input to the previous hash, mod 2^32):
//   hash4(x, y, seed, i) = pcg(i + pcg(seed + pcg(y + pcg(x))))
// and a 32-bit hash becomes a float in [0, 1) by its top 24 bits: (h >> 8) · 2^-24. Every 24-bit integer is an
// exact float, and so is its product with 2^-24, so the float is exact on any IEEE-754 machine.
#include <cstdint>

namespace rsmref {

// pcgHash over uint32_t or a GCC vector of uint32_t (the eight-lane sampler, radial_lanes.cpp), lane by lane the
// same wrapping arithmetic.
template <class U>
constexpr U pcgHashOf(U v) {
  const U state = v * 747796405u + 2891336453u;
  const U word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
  return (word >> 22u) ^ word;
}
constexpr uint32_t pcgHash(uint32_t v) { return pcgHashOf(v); }

constexpr uint32_t hash4(uint32_t x, uint32_t y, uint32_t seed, uint32_t index) {
  return pcgHash(index + pcgHash(seed + pcgHash(y + pcgHash(x))));
}

// Uniform float in [0, 1) from the top 24 bits of h (exact: no rounding happens).
constexpr float unitFloat(uint32_t h) { return static_cast<float>(h >> 8u) * (1.0f / 16777216.0f); }

}  // namespace rsmref
