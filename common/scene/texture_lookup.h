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

inline int wrapCoordinate(int i, int n, WrapMode mode) {
  switch (mode) {
    case WrapMode::ClampToEdge:
      return std::clamp(i, 0, n - 1);
    case WrapMode::MirroredRepeat: {
      const int period = 2 * n;
      int m = i % period;
      if (m < 0) m += period;
      return m < n ? m : period - 1 - m;
    }
    case WrapMode::Repeat:
    default: {
      int m = i % n;
      return m < 0 ? m + n : m;
    }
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

template <int N>
inline glm::vec<N, float> bilinear(const Texture& texture, glm::vec2 uv) {
  if (texture.width <= 0 || texture.height <= 0) return glm::vec<N, float>(1.0f);
  // Texel centres sit at (i + 0.5) / size, as in OpenGL's GL_LINEAR.
  const float x = uv.x * texture.width - 0.5f, y = uv.y * texture.height - 0.5f;
  const float fx = std::floor(x), fy = std::floor(y);
  const float tx = x - fx, ty = y - fy;
  const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
  // Wrapped coordinates of the two columns and rows; every wrap mode maps 0 ≤ i < n to i, so the common case
  // of a footprint inside the texture needs no wrapping (no integer divisions).
  auto wrapPair = [](int i0, int n, WrapMode mode, int(&out)[2]) {
    const bool inside = i0 >= 0 && i0 + 1 < n;
    out[0] = inside ? i0 : wrapCoordinate(i0, n, mode);
    out[1] = inside ? i0 + 1 : wrapCoordinate(i0 + 1, n, mode);
  };
  int xs[2], ys[2];
  wrapPair(x0, texture.width, texture.wrapS, xs);
  wrapPair(y0, texture.height, texture.wrapT, ys);
  auto at = [&](int i, int j) { return texel<N>(texture, static_cast<size_t>(ys[j]) * texture.width + xs[i]); };
  const glm::vec<N, float> top = at(0, 0) * (1.0f - tx) + at(1, 0) * tx;
  const glm::vec<N, float> bottom = at(0, 1) * (1.0f - tx) + at(1, 1) * tx;
  return top * (1.0f - ty) + bottom * ty;
}

template <int N>
inline glm::vec<N, float> nearest(const Texture& texture, glm::vec2 uv) {
  if (texture.width <= 0 || texture.height <= 0) return glm::vec<N, float>(1.0f);
  const int x = wrapCoordinate(static_cast<int>(std::floor(uv.x * texture.width)), texture.width, texture.wrapS);
  const int y = wrapCoordinate(static_cast<int>(std::floor(uv.y * texture.height)), texture.height, texture.wrapT);
  return texel<N>(texture, static_cast<size_t>(y) * texture.width + x);
}

template <int N>
inline glm::vec<N, float> lookup(const Texture& texture, glm::vec2 uv) {
  return texture.filter == TextureFilter::Nearest ? nearest<N>(texture, uv) : bilinear<N>(texture, uv);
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
