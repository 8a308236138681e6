#include "common/contract/golden_seeds.h"

#include "common/core/channels.h"
#include "common/estimate/estimator.h"

namespace rsmref {

std::vector<uint32_t> goldenSeeds(uint32_t seed, int count) {
  std::vector<uint32_t> s;
  for (int k = 0; k < count; ++k) s.push_back(goldenSeed(seed, k));
  return s;
}

std::vector<std::array<float, 3>> albedoAtIndirectPixels(const Image& gbufferImage, int indirectWidth,
                                                         int indirectHeight) {
  const auto names = channels::rgb(channels::kAlbedo);
  const int c[3] = {gbufferImage.requireChannel(names[0]), gbufferImage.requireChannel(names[1]),
                    gbufferImage.requireChannel(names[2])};
  std::vector<std::array<float, 3>> out;
  out.reserve(static_cast<size_t>(indirectWidth) * indirectHeight);
  for (int j = 0; j < indirectHeight; ++j)
    for (int i = 0; i < indirectWidth; ++i) {
      const int x = gbufferCoordinate(i, gbufferImage.width, indirectWidth);
      const int y = gbufferCoordinate(j, gbufferImage.height, indirectHeight);
      out.push_back({gbufferImage.at(x, y, c[0]), gbufferImage.at(x, y, c[1]), gbufferImage.at(x, y, c[2])});
    }
  return out;
}

}  // namespace rsmref
