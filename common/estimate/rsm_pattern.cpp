#include <glm/gtc/constants.hpp>

#include "common/estimate/rsm_pattern.h"

#include <cmath>

#include "common/core/error.h"

namespace rsmref {

float radicalInverse2(uint32_t i) {
  i = (i << 16u) | (i >> 16u);
  i = ((i & 0x55555555u) << 1u) | ((i & 0xAAAAAAAAu) >> 1u);
  i = ((i & 0x33333333u) << 2u) | ((i & 0xCCCCCCCCu) >> 2u);
  i = ((i & 0x0F0F0F0Fu) << 4u) | ((i & 0xF0F0F0F0u) >> 4u);
  i = ((i & 0x00FF00FFu) << 8u) | ((i & 0xFF00FF00u) >> 8u);
  return static_cast<float>(i >> 8u) * (1.0f / 16777216.0f);  // top 24 bits: exact
}

RsmPattern makeRsmPattern(int sampleCount, float rmaxTexels, RsmWeights weights) {
  if (sampleCount < 1 || sampleCount > kMaxRsmSamples)
    throw Error("rsmSamples must be in [1, " + std::to_string(kMaxRsmSamples) + "], got " +
                std::to_string(sampleCount));
  RsmPattern p;
  const int n = sampleCount;
  p.du.resize(n);
  p.dv.resize(n);
  p.weight.resize(n);
  p.xi1.resize(n);
  p.xi2.resize(n);
  double sumSq = 0.0;
  for (int i = 0; i < n; ++i) {
    const float xi1 = (static_cast<float>(i) + 0.5f) / static_cast<float>(n);
    const float xi2 = radicalInverse2(static_cast<uint32_t>(i));
    p.xi1[i] = xi1;
    p.xi2[i] = xi2;
    const float phi = 6.28318530717958647692f * xi2;
    p.du[i] = rmaxTexels * xi1 * std::sin(phi);
    p.dv[i] = rmaxTexels * xi1 * std::cos(phi);
    sumSq += static_cast<double>(xi1) * xi1;
  }
  const double discArea = glm::pi<double>() * static_cast<double>(rmaxTexels) * rmaxTexels;
  for (int i = 0; i < n; ++i) {
    const double xi1 = p.xi1[i];
    const double w = (weights == RsmWeights::Paper) ? xi1 * xi1 * discArea / sumSq : 2.0 * discArea * xi1 / n;
    p.weight[i] = static_cast<float>(w);
  }
  return p;
}

}  // namespace rsmref
