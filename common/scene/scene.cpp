#include "common/scene/scene.h"

#include <algorithm>
#include <cmath>

#include <glm/common.hpp>

namespace rsmref {

void Bounds3::extend(const glm::vec3& p) {
  lower = glm::min(lower, p);
  upper = glm::max(upper, p);
}

namespace {

int wrapCoordinate(int i, int n, WrapMode mode) {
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

}  // namespace

glm::vec4 sampleBilinear(const Texture& texture, glm::vec2 uv) {
  if (texture.width <= 0 || texture.height <= 0) return glm::vec4(1.0f);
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
  auto filter = [&](const auto& texel) {
    const glm::vec4 top = texel(0, 0) * (1.0f - tx) + texel(1, 0) * tx;
    const glm::vec4 bottom = texel(0, 1) * (1.0f - tx) + texel(1, 1) * tx;
    return top * (1.0f - ty) + bottom * ty;
  };
  if (!texture.codes.empty()) {
    const auto& f = texture.fromCode;
    return filter([&](int i, int j) {
      const uint32_t c = texture.codes[static_cast<size_t>(ys[j]) * texture.width + xs[i]];
      return glm::vec4(f[0][c & 255u], f[1][(c >> 8) & 255u], f[2][(c >> 16) & 255u], f[3][c >> 24]);
    });
  }
  return filter([&](int i, int j) { return texture.texels[static_cast<size_t>(ys[j]) * texture.width + xs[i]]; });
}

glm::vec4 sampleNearest(const Texture& texture, glm::vec2 uv) {
  if (texture.width <= 0 || texture.height <= 0) return glm::vec4(1.0f);
  const int x = wrapCoordinate(static_cast<int>(std::floor(uv.x * texture.width)), texture.width, texture.wrapS);
  const int y = wrapCoordinate(static_cast<int>(std::floor(uv.y * texture.height)), texture.height, texture.wrapT);
  const size_t i = static_cast<size_t>(y) * texture.width + x;
  if (!texture.codes.empty()) {
    const auto& f = texture.fromCode;
    const uint32_t c = texture.codes[i];
    return glm::vec4(f[0][c & 255u], f[1][(c >> 8) & 255u], f[2][(c >> 16) & 255u], f[3][c >> 24]);
  }
  return texture.texels[i];
}

glm::vec4 sampleTexture(const Texture& texture, glm::vec2 uv) {
  return texture.filter == TextureFilter::Nearest ? sampleNearest(texture, uv) : sampleBilinear(texture, uv);
}

glm::vec4 Scene::baseColor(uint32_t triangle, glm::vec2 uv) const {
  const Material& m = materials[triangleMaterial[triangle]];
  glm::vec4 c = m.baseColorFactor;
  if (m.baseColorTexture >= 0) c *= sampleTexture(textures[m.baseColorTexture], uv);
  return c;
}

}  // namespace rsmref
