#include "common/contract/checksum.h"

#include <algorithm>
#include <cstring>
#include <vector>

namespace rsmref {

std::string fnv1a64Hex(const void* data, size_t size, uint64_t seed) { return hex64(fnv1a64Update(seed, data, size)); }

std::string pixelChecksum(const Image& image) {
  std::vector<std::string> names = image.channels;
  std::sort(names.begin(), names.end());
  uint64_t h = kFnv1a64Offset;
  const int32_t dims[2] = {image.width, image.height};
  h = fnv1a64Update(h, dims, sizeof dims);
  for (const std::string& name : names) {
    h = fnv1a64Update(h, name.data(), name.size() + 1);
    const int c = image.channelIndex(name);
    for (int y = 0; y < image.height; ++y)
      for (int x = 0; x < image.width; ++x) {
        const float v = image.at(x, y, c);
        uint32_t bits;
        std::memcpy(&bits, &v, 4);
        const unsigned char le[4] = {static_cast<unsigned char>(bits), static_cast<unsigned char>(bits >> 8),
                                     static_cast<unsigned char>(bits >> 16), static_cast<unsigned char>(bits >> 24)};
        h = fnv1a64Update(h, le, 4);
      }
  }
  return "fnv1a64:" + hex64(h);
}

}  // namespace rsmref
