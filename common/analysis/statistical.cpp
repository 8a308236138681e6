#include "common/analysis/statistical.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/analysis/metrics.h"
#include "common/core/channels.h"

namespace rsmref::analysis {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
nlohmann::json num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(v > 0 ? "inf" : "-inf"); }
}  // namespace

double regularizedIncompleteBeta(double x, double a, double b) {
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  const double lnFront = std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) + b * std::log1p(-x);
  // The continued fraction converges fast for x < (a + 1)/(a + b + 2); use the symmetry otherwise.
  auto cf = [](double x, double a, double b) {
    constexpr double kTiny = 1e-300, kEps = 1e-15;
    double c = 1, d = 1 - (a + b) * x / (a + 1);
    if (std::fabs(d) < kTiny) d = kTiny;
    d = 1 / d;
    double h = d;
    for (int m = 1; m <= 300; ++m) {
      const int m2 = 2 * m;
      double aa = m * (b - m) * x / ((a + m2 - 1) * (a + m2));
      d = 1 + aa * d;
      if (std::fabs(d) < kTiny) d = kTiny;
      c = 1 + aa / c;
      if (std::fabs(c) < kTiny) c = kTiny;
      d = 1 / d;
      h *= d * c;
      aa = -(a + m) * (a + b + m) * x / ((a + m2) * (a + m2 + 1));
      d = 1 + aa * d;
      if (std::fabs(d) < kTiny) d = kTiny;
      c = 1 + aa / c;
      if (std::fabs(c) < kTiny) c = kTiny;
      d = 1 / d;
      const double del = d * c;
      h *= del;
      if (std::fabs(del - 1) < kEps) break;
    }
    return h;
  };
  if (x < (a + 1) / (a + b + 2)) return std::exp(lnFront) * cf(x, a, b) / a;
  return 1 - std::exp(lnFront) * cf(1 - x, b, a) / b;
}

double studentTwoSidedP(double t, double nu) {
  if (std::isnan(t)) return 1;
  if (std::isinf(t)) return 0;
  return regularizedIncompleteBeta(nu / (nu + t * t), nu / 2, 0.5);
}

StatisticalResult statisticalCompare(const Image& port, const Image& golden, const std::string& base, int tileSize,
                                     double alpha) {
  StatisticalResult r;
  r.tileSize = tileSize;
  r.alpha = alpha;
  const ChannelSet set{rgb(base), true};
  const std::vector<double> yp = pixelScalar(port, set), yg = pixelScalar(golden, set);
  const std::vector<uint8_t> valid = validityMask(port, golden, channels::kMask);
  const int W = golden.width, H = golden.height;
  for (int ty = 0; ty < H; ty += tileSize)
    for (int tx = 0; tx < W; tx += tileSize) {
      TileTest tt;
      tt.x0 = tx;
      tt.y0 = ty;
      tt.x1 = std::min(W, tx + tileSize);
      tt.y1 = std::min(H, ty + tileSize);
      double sp = 0, sg = 0;
      for (int y = tt.y0; y < tt.y1; ++y)
        for (int x = tt.x0; x < tt.x1; ++x) {
          const size_t p = static_cast<size_t>(y) * W + x;
          if (!valid[p]) continue;
          ++tt.n;
          sp += yp[p];
          sg += yg[p];
        }
      if (tt.n < 2) {
        r.tiles.push_back(tt);
        continue;
      }
      const double nn = static_cast<double>(tt.n);
      tt.meanPort = sp / nn;
      tt.meanGolden = sg / nn;
      tt.meanDiff = tt.meanPort - tt.meanGolden;
      double ss = 0;
      for (int y = tt.y0; y < tt.y1; ++y)
        for (int x = tt.x0; x < tt.x1; ++x) {
          const size_t p = static_cast<size_t>(y) * W + x;
          if (!valid[p]) continue;
          const double d = (yp[p] - yg[p]) - tt.meanDiff;
          ss += d * d;
        }
      tt.sd = std::sqrt(ss / (nn - 1));
      const double se = tt.sd / std::sqrt(nn);
      if (se > 0) {
        tt.t = tt.meanDiff / se;
        tt.p = studentTwoSidedP(tt.t, nn - 1);
      } else {
        tt.t = tt.meanDiff == 0 ? 0 : (tt.meanDiff > 0 ? kInf : -kInf);
        tt.p = tt.meanDiff == 0 ? 1 : 0;
      }
      ++r.tested;
      r.minP = std::min(r.minP, tt.p);
      r.tiles.push_back(tt);
    }
  // Holm (1979): sort the m p-values ascending, reject while p_(k) ≤ α/(m − k) (k = 0-based rank).
  std::vector<size_t> order;
  for (size_t i = 0; i < r.tiles.size(); ++i)
    if (r.tiles[i].n >= 2) order.push_back(i);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return r.tiles[a].p < r.tiles[b].p; });
  const size_t m = order.size();
  for (size_t k = 0; k < m; ++k) {
    TileTest& tt = r.tiles[order[k]];
    tt.holmThreshold = alpha / static_cast<double>(m - k);
    if (!(tt.p <= tt.holmThreshold)) break;
    tt.rejected = true;
    ++r.rejected;
  }
  r.verdict = r.rejected > 0 ? Verdict::Fail : Verdict::Pass;
  return r;
}

nlohmann::json statisticalJson(const StatisticalResult& s) {
  nlohmann::json tiles = nlohmann::json::array();
  for (const TileTest& t : s.tiles) {
    if (t.n < 2) continue;
    tiles.push_back({{"rect", {t.x0, t.y0, t.x1, t.y1}},
                     {"n", t.n},
                     {"meanPort", t.meanPort},
                     {"meanGolden", t.meanGolden},
                     {"meanDiff", t.meanDiff},
                     {"sd", t.sd},
                     {"t", num(t.t)},
                     {"p", t.p},
                     {"rejected", t.rejected}});
  }
  return {{"test", "paired per-tile t-test of luminance differences, Holm-corrected"},
          {"tileSize", s.tileSize},
          {"alpha", s.alpha},
          {"tested", s.tested},
          {"rejected", s.rejected},
          {"minP", s.minP},
          {"verdict", verdictName(s.verdict)},
          {"tiles", tiles}};
}

}  // namespace rsmref::analysis
