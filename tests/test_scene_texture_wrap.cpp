// The texture lookups' integer-division-free wrapping (texture_lookup.h: floorModulo, the Repeat pair step) and
// the resolves' texel prefetch give the plain definitions' values exactly: i mod n by C's % with the sign
// fixed, mirrored repeat by its period, and a bilinear lookup written out texel by texel with those.
#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "common/scene/texture_lookup.h"

namespace rsmref {
namespace {

int plainRepeat(int i, int n) {
  const int m = i % n;
  return m < 0 ? m + n : m;
}

int plainMirrored(int i, int n) {
  const int m = plainRepeat(i, 2 * n);
  return m < n ? m : 2 * n - 1 - m;
}

// Every i near the multiples of n (where a quotient rounded the wrong way would show), the ends of the int range
// and random ones.
std::vector<int> probes(int n, std::mt19937& rng) {
  std::vector<int> is = {INT_MIN, INT_MIN + 1, INT_MAX, INT_MAX - 1, 0, 1, -1, n, -n, n - 1, 1 - n};
  const int reach = static_cast<int>(std::min<int64_t>(int64_t(64) * n, INT_MAX));
  std::uniform_int_distribution<int> any(INT_MIN, INT_MAX), small(-reach, reach);
  for (int k = 0; k < 200; ++k) {
    is.push_back(any(rng));
    is.push_back(small(rng));
  }
  for (int64_t q :
       {int64_t(1), int64_t(2), int64_t(3), int64_t(INT_MAX) / n, int64_t(INT_MIN) / n, int64_t(-1), int64_t(-7)})
    for (int d = -2; d <= 2; ++d) {
      const int64_t i = q * n + d;
      if (i >= INT_MIN && i <= INT_MAX) is.push_back(static_cast<int>(i));
    }
  return is;
}

TEST(SceneTextureWrap, FloorModuloIsTheRemainderOfThePlainDivision) {
  std::mt19937 rng(7);
  std::vector<int> sizes = {1,    2,    3,    5,    7,     186,     300,           894,
                            1280, 1920, 4096, 8191, 65535, 1 << 20, (1 << 30) + 1, INT_MAX};
  for (int k = 0; k < 40; ++k) sizes.push_back(std::uniform_int_distribution<int>(1, 1 << 16)(rng));
  int checked = 0;
  for (int n : sizes) {
    for (int i : probes(n, rng)) {
      ASSERT_EQ(texture::floorModulo(i, n), plainRepeat(i, n)) << "i = " << i << ", n = " << n;
      ASSERT_EQ(texture::wrapCoordinate(i, n, WrapMode::Repeat), plainRepeat(i, n)) << i << " " << n;
      if (n <= INT_MAX / 2) {
        ASSERT_EQ(texture::wrapCoordinate(i, n, WrapMode::MirroredRepeat), plainMirrored(i, n)) << i << " " << n;
      }
      ++checked;
    }
  }
  EXPECT_GT(checked, 20000);
}

// The bilinear lookup of glTF's definition, texel by texel with the plain wrap rules.
glm::vec4 plainBilinear(const Texture& t, glm::vec2 uv) {
  auto wrap = [](int i, int n, WrapMode mode) {
    if (mode == WrapMode::ClampToEdge) return i < 0 ? 0 : (i >= n ? n - 1 : i);
    return mode == WrapMode::MirroredRepeat ? plainMirrored(i, n) : plainRepeat(i, n);
  };
  const float x = uv.x * t.width - 0.5f, y = uv.y * t.height - 0.5f;
  const float fx = std::floor(x), fy = std::floor(y);
  const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
  const float tx = x - fx, ty = y - fy;
  auto at = [&](int dx, int dy) {
    return t.texels[static_cast<size_t>(wrap(y0 + dy, t.height, t.wrapT)) * t.width + wrap(x0 + dx, t.width, t.wrapS)];
  };
  const glm::vec4 top = at(0, 0) * (1.0f - tx) + at(1, 0) * tx;
  const glm::vec4 bottom = at(0, 1) * (1.0f - tx) + at(1, 1) * tx;
  return top * (1.0f - ty) + bottom * ty;
}

TEST(SceneTextureWrap, BilinearLookupsOutsideTheUnitSquareMatchThePlainDefinitionBitForBit) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> value(0.0f, 1.0f), coordinate(-40.0f, 40.0f);
  int checked = 0;
  for (WrapMode mode : {WrapMode::Repeat, WrapMode::MirroredRepeat, WrapMode::ClampToEdge})
    for (int size : {1, 2, 7, 64}) {
      Texture t;
      t.width = size;
      t.height = size + 3;
      for (int i = 0; i < t.width * t.height; ++i) t.texels.push_back({value(rng), value(rng), value(rng), value(rng)});
      t.wrapS = t.wrapT = mode;
      for (int k = 0; k < 2000; ++k) {
        const glm::vec2 uv(coordinate(rng), coordinate(rng));
        const glm::vec4 got = sampleBilinear(t, uv), want = plainBilinear(t, uv);
        for (int c = 0; c < 4; ++c) ASSERT_EQ(got[c], want[c]) << "uv " << uv.x << ", " << uv.y << " size " << size;
        ++checked;
      }
    }
  EXPECT_EQ(checked, 3 * 4 * 2000);
}

}  // namespace
}  // namespace rsmref
