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

}  // namespace rsmref
