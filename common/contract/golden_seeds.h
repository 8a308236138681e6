#pragma once
// Several seeds of rsmref's own indirect_raw (`rsmref golden --seeds K`, docs/port-contract.md §18): the golden
// side's estimate of the estimator's per-pixel noise, which the statistical tests of `rsmref validate
// --statistical` need (common/contract/statistical.h reduces the images to a per-pixel mean and variance; the
// golden set stores only that reduction, as indirect_raw_seeds.exr).
#include <array>
#include <cstdint>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/contract/golden.h"
#include "common/core/image.h"

namespace rsmref {

// The seeds of the golden side: seed_k = (seed XOR 0x9E3779B9) + k, k = 0 … K − 1. The XOR keeps them apart from
// the small seeds ports are run with (0, 1, 2, …) and from the golden's own stage files (seed), so the port's
// noise is independent of every golden seed; validate with SCENE regenerates its golden with seed_0.
inline constexpr uint32_t kGoldenSeedXor = 0x9E3779B9u;
inline uint32_t goldenSeed(uint32_t seed, int k) { return (seed ^ kGoldenSeedXor) + static_cast<uint32_t>(k); }
std::vector<uint32_t> goldenSeeds(uint32_t seed, int count);

// The albedo (albedo.R/G/B of a gbuffer.exr image) at the G-buffer pixel each indirect pixel of a
// indirectWidth × indirectHeight buffer shades (§2, gbufferCoordinate), row-major over the indirect pixels.
std::vector<std::array<float, 3>> albedoAtIndirectPixels(const Image& gbufferImage, int indirectWidth,
                                                         int indirectHeight);

}  // namespace rsmref
