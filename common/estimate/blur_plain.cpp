#include "common/estimate/blur_plain.h"

#include <algorithm>
#include <cmath>

namespace rsmref {

std::vector<glm::vec3> edgeAwareBlurPlain(const GBuffer& g, const BlurOptions& o, const std::vector<glm::vec3>& in) {
  const int r = o.size / 2, W = g.width, H = g.height;
  const float sigma = std::max(0.5f, static_cast<float>(o.size - 1) / 4.0f);
  const bool integral = std::floor(o.normalExponent) == o.normalExponent;
  auto gauss = [&](int k) { return std::exp(-static_cast<float>(k * k) / (2.0f * sigma * sigma)); };
  auto weight = [&](size_t p, size_t q, float sw) {
    const float invTol = 1.0f / (o.depthTolerance * g.depth[p]);
    const float dd = g.depth[q] - g.depth[p];
    const float wd = sw * std::max(0.0f, 1.0f - std::fabs(dd) * invTol);
    float c = g.nWorld[p].x * g.nWorld[q].x + g.nWorld[p].y * g.nWorld[q].y + g.nWorld[p].z * g.nWorld[q].z;
    c = c > 0.0f ? c : 0.0f;
    float wn = 1.0f;
    if (integral) {
      for (int e = static_cast<int>(o.normalExponent); e > 0; e >>= 1) {
        if (e & 1) wn = wn * c;
        if (e > 1) c = c * c;
      }
    } else {
      wn = std::pow(c, o.normalExponent);
    }
    return (wd * wn) * (g.valid[q] ? 1.0f : 0.0f);
  };
  // One filter over a list of taps (offset and spatial weight), in the list's order.
  struct Tap {
    int dx, dy;
    float spatial;
  };
  auto filter = [&](const std::vector<glm::vec3>& src, const std::vector<Tap>& taps) {
    std::vector<glm::vec3> dst(src.size(), glm::vec3(0.0f));
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const size_t p = g.index(x, y);
        if (!g.valid[p]) continue;
        float ws = 0.0f;
        glm::vec3 acc(0.0f);
        for (const Tap& t : taps) {
          const int qx = x + t.dx, qy = y + t.dy;
          if (qx < 0 || qx >= W || qy < 0 || qy >= H) continue;
          const size_t q = g.index(qx, qy);
          const float w = weight(p, q, t.spatial);
          ws = ws + w;
          for (int c = 0; c < 3; ++c) acc[c] = acc[c] + w * src[q][c];
        }
        if (ws > 0.0f)
          for (int c = 0; c < 3; ++c) dst[p][c] = acc[c] / ws;
      }
    return dst;
  };
  std::vector<Tap> horizontal, vertical, square;  // square: the 2-D filter, rows then columns
  for (int k = -r; k <= r; ++k) {
    horizontal.push_back({k, 0, gauss(k)});
    vertical.push_back({0, k, gauss(k)});
    for (int a = -r; a <= r; ++a) square.push_back({a, k, gauss(a) * gauss(k)});
  }
  return o.separable ? filter(filter(in, horizontal), vertical) : filter(in, square);
}

glm::vec3 upsampledPixelPlain(const IndirectBuffer& ind, const std::vector<glm::vec3>& signal, const GBuffer& g, int x,
                              int y) {
  if (!g.valid[g.index(x, y)]) return glm::vec3(0.0f);
  const int w = ind.width, h = ind.height;
  const float sx = static_cast<float>(w) / static_cast<float>(g.width);
  const float sy = static_cast<float>(h) / static_cast<float>(g.height);
  const float fx = static_cast<float>(x) * sx, fy = static_cast<float>(y) * sy;
  const int ix0 = std::min(static_cast<int>(fx), w - 1), iy0 = std::min(static_cast<int>(fy), h - 1);
  const int ix1 = std::min(ix0 + 1, w - 1), iy1 = std::min(iy0 + 1, h - 1);
  const float tx = fx - static_cast<float>(ix0), ty = fy - static_cast<float>(iy0);
  const int xs[2] = {ix0, ix1}, ys[2] = {iy0, iy1};
  const float wx[2] = {1.0f - tx, tx}, wy[2] = {1.0f - ty, ty};
  glm::vec3 sum(0.0f);
  float wsum = 0.0f;
  for (int b = 0; b < 2; ++b)
    for (int a = 0; a < 2; ++a) {
      const size_t ii = static_cast<size_t>(ys[b]) * w + xs[a];
      if (!ind.valid[ii]) continue;
      const float wt = wx[a] * wy[b];
      sum += wt * signal[ii];
      wsum += wt;
    }
  return wsum > 0.0f ? sum / wsum : glm::vec3(0.0f);
}

std::vector<glm::vec3> upsampleIndirectPlain(const IndirectBuffer& ind, const std::vector<glm::vec3>& signal,
                                             const GBuffer& g) {
  std::vector<glm::vec3> out(g.pixelCount());
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) out[g.index(x, y)] = upsampledPixelPlain(ind, signal, g, x, y);
  return out;
}

}  // namespace rsmref
