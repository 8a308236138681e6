#pragma once
// For each mask of eight lanes, the positions of its set bits in order (then zeros): the permutation (vpermps,
// vpermd) that packs an AVX2 loop's kept lanes to the front of a vector, in their order.
#include <cstdint>

namespace rsmref {

struct LaneCompaction {
  alignas(32) uint32_t lane[256][8] = {};
  constexpr LaneCompaction() {
    for (int m = 0; m < 256; ++m) {
      int n = 0;
      for (int b = 0; b < 8; ++b)
        if (m & (1 << b)) lane[m][n++] = static_cast<uint32_t>(b);
    }
  }
};

inline constexpr LaneCompaction kLaneCompaction{};

}  // namespace rsmref
