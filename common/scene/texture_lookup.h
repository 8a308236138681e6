#pragma once
// The one definition of the texture lookups (sampleBilinear, sampleNearest, sampleTexture, Scene::baseColor in
// scene.h call these with all four channels), as inline templates over the channel count: the rasterizer's RSM
// and G-buffer resolves look up the base colour once per pixel and need only its red, green and blue, which are
// the same floats per channel whether or not alpha is computed beside them.
#include <algorithm>
#include <cmath>
#include <cstdint>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include "common/scene/scene.h"

namespace rsmref::texture {

// i modulo n in [0, n) (n > 0) for every int i, without an integer division: the quotient from the double
// product i · (1/n) is within one of ⌊i/n⌋ (its error, below 2^-21/n, is less than the gap 1/n between i/n and
// any integer it is not), so one step either way gives the exact remainder. A lookup whose footprint leaves the
// texture (a tiled floor's repeats) took two or four idivs in a row before its texel loads.
inline int floorModulo(int i, int n) {
  const int64_t q = static_cast<int64_t>(static_cast<double>(i) * (1.0 / static_cast<double>(n)));
  int64_t m = int64_t(i) - q * n;
  if (m < 0) m += n;
  if (m >= n) m -= n;
  return static_cast<int>(m);
}

inline int wrapCoordinate(int i, int n, WrapMode mode) {
  switch (mode) {
    case WrapMode::ClampToEdge:
      return std::clamp(i, 0, n - 1);
    case WrapMode::MirroredRepeat: {
      const int period = 2 * n;
      const int m = floorModulo(i, period);
      return m < n ? m : period - 1 - m;
    }
    case WrapMode::Repeat:
    default:
      return floorModulo(i, n);
  }
}

// Texel i's first N channels.
template <int N>
inline glm::vec<N, float> texel(const Texture& texture, size_t i) {
  if (!texture.codes.empty()) {
    const auto& f = texture.fromCode;
    const uint32_t c = texture.codes[i];
    if constexpr (N == 4)
      return glm::vec4(f[0][c & 255u], f[1][(c >> 8) & 255u], f[2][(c >> 16) & 255u], f[3][c >> 24]);
    else
      return glm::vec3(f[0][c & 255u], f[1][(c >> 8) & 255u], f[2][(c >> 16) & 255u]);
  }
  return glm::vec<N, float>(texture.texels[i]);
}

// The texels a bilinear lookup at uv reads: columns xs, rows ys (wrapped), and its weights tx, ty.
struct BilinearFootprint {
  int xs[2], ys[2];
  float tx, ty;
};
inline BilinearFootprint bilinearFootprint(const Texture& texture, glm::vec2 uv) {
  // Texel centres sit at (i + 0.5) / size, as in OpenGL's GL_LINEAR.
  const float x = uv.x * texture.width - 0.5f, y = uv.y * texture.height - 0.5f;
  const float fx = std::floor(x), fy = std::floor(y);
  BilinearFootprint f;
  f.tx = x - fx;
  f.ty = y - fy;
  const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
  // Wrapped coordinates of the two columns and rows; every wrap mode maps 0 ≤ i < n to i, so the common case
  // of a footprint inside the texture needs no wrapping.
  auto wrapPair = [](int i0, int n, WrapMode mode, int(&out)[2]) {
    const bool inside = i0 >= 0 && i0 + 1 < n;
    if (inside) {
      out[0] = i0;
      out[1] = i0 + 1;
    } else if (mode == WrapMode::Repeat) {  // (i0 + 1) mod n from i0 mod n
      out[0] = floorModulo(i0, n);
      out[1] = out[0] + 1 == n ? 0 : out[0] + 1;
    } else {
      out[0] = wrapCoordinate(i0, n, mode);
      out[1] = wrapCoordinate(i0 + 1, n, mode);
    }
  };
  wrapPair(x0, texture.width, texture.wrapS, f.xs);
  wrapPair(y0, texture.height, texture.wrapT, f.ys);
  return f;
}

template <int N>
inline glm::vec<N, float> bilinear(const Texture& texture, glm::vec2 uv) {
  if (texture.width <= 0 || texture.height <= 0) return glm::vec<N, float>(1.0f);
  const BilinearFootprint f = bilinearFootprint(texture, uv);
  auto at = [&](int i, int j) { return texel<N>(texture, static_cast<size_t>(f.ys[j]) * texture.width + f.xs[i]); };
  const glm::vec<N, float> top = at(0, 0) * (1.0f - f.tx) + at(1, 0) * f.tx;
  const glm::vec<N, float> bottom = at(0, 1) * (1.0f - f.tx) + at(1, 1) * f.tx;
  return top * (1.0f - f.ty) + bottom * f.ty;
}

// The texel a nearest lookup at uv reads (wrapped); the texture is not empty.
inline size_t nearestTexelIndex(const Texture& texture, glm::vec2 uv) {
  const int x = wrapCoordinate(static_cast<int>(std::floor(uv.x * texture.width)), texture.width, texture.wrapS);
  const int y = wrapCoordinate(static_cast<int>(std::floor(uv.y * texture.height)), texture.height, texture.wrapT);
  return static_cast<size_t>(y) * texture.width + x;
}

template <int N>
inline glm::vec<N, float> nearest(const Texture& texture, glm::vec2 uv) {
  if (texture.width <= 0 || texture.height <= 0) return glm::vec<N, float>(1.0f);
  return texel<N>(texture, nearestTexelIndex(texture, uv));
}

template <int N>
inline glm::vec<N, float> lookup(const Texture& texture, glm::vec2 uv) {
  return texture.filter == TextureFilter::Nearest ? nearest<N>(texture, uv) : bilinear<N>(texture, uv);
}

// A hint to the cache (x86 prefetcht0; nothing elsewhere): never faults, changes no value. An asm statement
// because GCC 12 deletes a __builtin_prefetch whose result an inline helper does not otherwise use.
inline void prefetchLine(const void* p) {
#if defined(__x86_64__) || defined(__i386__)
  asm volatile("prefetcht0 %0" : : "m"(*static_cast<const char*>(p)));
#else
  (void)p;
#endif
}

// Prefetches the texels that baseColor(scene, triangle, uv) reads (the bilinear footprint's first column in
// its two rows, or the nearest texel). The textures have no mipmaps, so a minified lookup misses the cache; the
// resolves issue these a row of pixels ahead of the lookups.
inline void prefetchBaseColor(const Scene& scene, uint32_t triangle, glm::vec2 uv) {
  const Material& m = scene.materials[scene.triangleMaterial[triangle]];
  if (m.baseColorTexture < 0) return;
  const Texture& t = scene.textures[m.baseColorTexture];
  if (t.width <= 0 || t.height <= 0) return;
  size_t first, second;
  if (t.filter == TextureFilter::Nearest) {
    first = second = nearestTexelIndex(t, uv);
  } else {
    const BilinearFootprint f = bilinearFootprint(t, uv);
    first = static_cast<size_t>(f.ys[0]) * t.width + f.xs[0];
    second = static_cast<size_t>(f.ys[1]) * t.width + f.xs[0];
  }
  if (!t.codes.empty()) {
    prefetchLine(&t.codes[first]);
    prefetchLine(&t.codes[second]);
  } else {
    prefetchLine(&t.texels[first]);
    prefetchLine(&t.texels[second]);
  }
}

// baseColorFactor × the base-colour texture's lookup, first N channels.
template <int N>
inline glm::vec<N, float> baseColor(const Scene& scene, uint32_t triangle, glm::vec2 uv) {
  const Material& m = scene.materials[scene.triangleMaterial[triangle]];
  glm::vec<N, float> c(m.baseColorFactor);
  if (m.baseColorTexture >= 0) c *= lookup<N>(scene.textures[m.baseColorTexture], uv);
  return c;
}

}  // namespace rsmref::texture
