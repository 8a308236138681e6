#include <glm/gtc/constants.hpp>

#include "common/analysis/flip.h"

#include "common/core/error.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "common/core/color.h"
#include "common/core/parallel.h"

namespace rsmref::analysis {

namespace {

// flip_api.py compute_ldrflip: colour and feature exponents.
constexpr double kQc = 0.7, kQf = 0.5;
// flip_api.py redistribute_errors.
constexpr double kPc = 0.4, kPt = 0.95;
// flip_api.py feature_detection: peak-to-trough width of the human edge detection filter, degrees.
constexpr double kFeatureWidthDegrees = 0.082;

// flip_api.py generate_spatial_filter: CSF Gaussian-sum parameters (a1, b1, a2, b2) per opponent channel.
struct CsfParams {
  double a1, b1, a2, b2;
};
constexpr CsfParams kCsfAchromatic{1.0, 0.0047, 0.0, 1e-5};
constexpr CsfParams kCsfRedGreen{1.0, 0.0053, 0.0, 1e-5};
constexpr CsfParams kCsfBlueYellow{34.1, 0.04, 13.5, 0.025};

// D65 white (flip_api.py color_space_transform).
constexpr double kWhite[3] = {0.950428545, 1.0, 1.088900371};
constexpr double kInvWhite[3] = {1.052156925, 1.0, 0.918357670};

struct V3 {
  double x, y, z;
};

V3 linearRgbToXyz(V3 c) {
  // flip_api.py: exact rational sRGB (D65) matrix.
  return {c.x * (10135552.0 / 24577794) + c.y * (8788810.0 / 24577794) + c.z * (4435075.0 / 24577794),
          c.x * (2613072.0 / 12288897) + c.y * (8788810.0 / 12288897) + c.z * (887015.0 / 12288897),
          c.x * (1425312.0 / 73733382) + c.y * (8788810.0 / 73733382) + c.z * (70074185.0 / 73733382)};
}

V3 xyzToLinearRgb(V3 c) {
  return {3.241003275 * c.x - 1.537398934 * c.y - 0.498615861 * c.z,
          -0.969224334 * c.x + 1.875930071 * c.y + 0.041554224 * c.z,
          0.055639423 * c.x - 0.204011202 * c.y + 1.057148933 * c.z};
}

V3 xyzToYcxcz(V3 c) {
  const double x = c.x * kInvWhite[0], y = c.y * kInvWhite[1], z = c.z * kInvWhite[2];
  return {116.0 * y - 16.0, 500.0 * (x - y), 200.0 * (y - z)};
}

V3 ycxczToXyz(V3 c) {
  const double y = (c.x + 16.0) / 116.0, x = y + c.y / 500.0, z = y - c.z / 200.0;
  return {x * kWhite[0], y * kWhite[1], z * kWhite[2]};
}

V3 xyzToLab(V3 c) {
  constexpr double delta = 6.0 / 29.0;
  auto f = [](double t) { return t > delta * delta * delta ? std::cbrt(t) : t / (3.0 * delta * delta) + 4.0 / 29.0; };
  const double fx = f(c.x * kInvWhite[0]), fy = f(c.y * kInvWhite[1]), fz = f(c.z * kInvWhite[2]);
  return {116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)};
}

// flip_api.py hunt_adjustment: chroma scaled by 0.01 L*.
V3 hunt(V3 lab) { return {lab.x, 0.01 * lab.x * lab.y, 0.01 * lab.x * lab.z}; }

double hyab(V3 a, V3 b) {
  const double dl = a.x - b.x, da = a.y - b.y, db = a.z - b.z;
  return std::fabs(dl) + std::sqrt(da * da + db * db);
}

// Separable correlation with clamp-to-edge borders: out(x, y) = Σ_j Σ_i kx[i] ky[j] in(x + i − r, y + j − r).
std::vector<double> filterSeparable(const std::vector<double>& in, int width, int height, const std::vector<double>& kx,
                                    const std::vector<double>& ky) {
  const int rx = static_cast<int>(kx.size() / 2), ry = static_cast<int>(ky.size() / 2);
  std::vector<double> tmp(in.size()), out(in.size());
  parallelForChunks(height, 16, [&](int64_t y0, int64_t y1) {
    for (int64_t y = y0; y < y1; ++y)
      for (int x = 0; x < width; ++x) {
        double s = 0;
        for (int i = -rx; i <= rx; ++i)
          s += kx[i + rx] * in[static_cast<size_t>(y) * width + std::clamp(x + i, 0, width - 1)];
        tmp[static_cast<size_t>(y) * width + x] = s;
      }
  });
  parallelForChunks(height, 16, [&](int64_t y0, int64_t y1) {
    for (int64_t y = y0; y < y1; ++y)
      for (int x = 0; x < width; ++x) {
        double s = 0;
        for (int j = -ry; j <= ry; ++j)
          s += ky[j + ry] * tmp[static_cast<size_t>(std::clamp<int64_t>(y + j, 0, height - 1)) * width + x];
        out[static_cast<size_t>(y) * width + x] = s;
      }
  });
  return out;
}

// CSF filter of one channel as a sum of separable Gaussian terms, normalised to unit sum over the
// (2r+1)² support (generate_spatial_filter: r = ⌈3 √(b_max / (2π²)) · ppd⌉ over all channels' b).
std::vector<double> csfFilter(const std::vector<double>& in, int width, int height, const CsfParams& p, double ppd) {
  const double bMax = std::max(
      {kCsfAchromatic.b1, kCsfAchromatic.b2, kCsfRedGreen.b1, kCsfRedGreen.b2, kCsfBlueYellow.b1, kCsfBlueYellow.b2});
  const int r =
      static_cast<int>(std::ceil(3.0 * std::sqrt(bMax / (2.0 * glm::pi<double>() * glm::pi<double>())) * ppd));
  const double dx = 1.0 / ppd;
  const double amp[2] = {p.a1 * std::sqrt(glm::pi<double>() / p.b1), p.a2 * std::sqrt(glm::pi<double>() / p.b2)};
  const double b[2] = {p.b1, p.b2};
  std::vector<double> e[2];
  double total = 0;
  for (int k = 0; k < 2; ++k) {
    e[k].resize(2 * r + 1);
    double s = 0;
    for (int i = -r; i <= r; ++i) {
      e[k][i + r] = std::exp(-glm::pi<double>() * glm::pi<double>() * (i * dx) * (i * dx) / b[k]);
      s += e[k][i + r];
    }
    total += amp[k] * s * s;
  }
  std::vector<double> out(in.size(), 0.0);
  for (int k = 0; k < 2; ++k) {
    if (amp[k] == 0.0) continue;
    std::vector<double> ky = e[k];
    for (double& v : ky) v *= amp[k] / total;
    const auto part = filterSeparable(in, width, height, e[k], ky);
    for (size_t i = 0; i < out.size(); ++i) out[i] += part[i];
  }
  return out;
}

// feature_detection: first (edge) or second (point) derivative of a Gaussian along x, positive weights
// normalised to sum 1 and negative weights to −1 over the 2-D kernel. The kernel is h(x) · g(y), and every
// column x has one sign, so the normalisation divides h by (Σ of h's weights of that sign) · Σ g.
struct FeatureKernels {
  std::vector<double> edge, point, gauss;  // 1-D factors; the 2-D kernel is factor(x) · gauss(y)
};

FeatureKernels featureKernels(double ppd) {
  const double sd = 0.5 * kFeatureWidthDegrees * ppd;
  const int r = static_cast<int>(std::ceil(3.0 * sd));
  FeatureKernels k;
  k.gauss.resize(2 * r + 1);
  k.edge.resize(2 * r + 1);
  k.point.resize(2 * r + 1);
  double gsum = 0;
  for (int i = -r; i <= r; ++i) {
    const double g = std::exp(-(i * i) / (2.0 * sd * sd));
    k.gauss[i + r] = g;
    gsum += g;
    k.edge[i + r] = -i * g;
    k.point[i + r] = (i * i / (sd * sd) - 1.0) * g;
  }
  for (auto* h : {&k.edge, &k.point}) {
    double pos = 0, neg = 0;
    for (double v : *h) (v > 0 ? pos : neg) += v;
    for (double& v : *h) v = v > 0 ? v / (pos * gsum) : (v < 0 ? v / (-neg * gsum) : 0.0);
  }
  return k;
}

double cmaxValue() {
  static const double value =
      std::pow(hyab(hunt(xyzToLab(linearRgbToXyz({0, 1, 0}))), hunt(xyzToLab(linearRgbToXyz({0, 0, 1})))), kQc);
  return value;
}

}  // namespace

double defaultPixelsPerDegree() { return 0.7 * 3840.0 / 0.7 * glm::pi<double>() / 180.0; }

double acesToneMap(double value, double exposure) {
  // flip_api.py tone_map, "aces": Narkowicz's ACES fit with the 0.6 pre-exposure cancellation included.
  constexpr double k0 = 0.6 * 0.6 * 2.51, k1 = 0.6 * 0.03, k3 = 0.6 * 0.6 * 2.43, k4 = 0.6 * 0.59, k5 = 0.14;
  const double x = std::exp2(exposure) * std::max(value, 0.0);
  if (!std::isfinite(x)) return 1.0;
  const double y = (k0 * x * x + k1 * x) / (k3 * x * x + k4 * x + k5);
  return std::clamp(y, 0.0, 1.0);
}

void requireValidPixelsPerDegree(double ppd) {
  if (!(ppd > 0.0 && ppd <= kMaxPixelsPerDegree)) {
    char text[64];
    std::snprintf(text, sizeof text, "%g", ppd);
    throw Error(std::string("--ppd ") + text + ": FLIP's pixels per degree must be in (0, 1000]");
  }
}

std::vector<float> ldrFlipLinear(const std::vector<float>& refLin, const std::vector<float>& testLin, int width,
                                 int height, double ppd) {
  requireValidPixelsPerDegree(ppd);
  const size_t n = static_cast<size_t>(width) * height;
  const double cmax = cmaxValue(), pccmax = kPc * cmax;
  // Opponent planes (Y', Cx, Cz) and normalised luminance for both images.
  std::vector<double> opp[2][3], lum[2];
  const std::vector<float>* src[2] = {&refLin, &testLin};
  for (int img = 0; img < 2; ++img) {
    for (auto& p : opp[img]) p.resize(n);
    lum[img].resize(n);
    parallelForChunks(static_cast<int64_t>(n), 4096, [&](int64_t p0, int64_t p1) {
      for (int64_t p = p0; p < p1; ++p) {
        const V3 ycc = xyzToYcxcz(linearRgbToXyz({(*src[img])[3 * p], (*src[img])[3 * p + 1], (*src[img])[3 * p + 2]}));
        opp[img][0][p] = ycc.x;
        opp[img][1][p] = ycc.y;
        opp[img][2][p] = ycc.z;
        lum[img][p] = (ycc.x + 16.0) / 116.0;
      }
    });
    opp[img][0] = csfFilter(opp[img][0], width, height, kCsfAchromatic, ppd);
    opp[img][1] = csfFilter(opp[img][1], width, height, kCsfRedGreen, ppd);
    opp[img][2] = csfFilter(opp[img][2], width, height, kCsfBlueYellow, ppd);
  }
  const FeatureKernels fk = featureKernels(ppd);
  std::vector<double> edgeX[2], edgeY[2], pointX[2], pointY[2];
  for (int img = 0; img < 2; ++img) {
    edgeX[img] = filterSeparable(lum[img], width, height, fk.edge, fk.gauss);
    edgeY[img] = filterSeparable(lum[img], width, height, fk.gauss, fk.edge);
    pointX[img] = filterSeparable(lum[img], width, height, fk.point, fk.gauss);
    pointY[img] = filterSeparable(lum[img], width, height, fk.gauss, fk.point);
  }
  std::vector<float> out(n);
  parallelForChunks(static_cast<int64_t>(n), 4096, [&](int64_t p0, int64_t p1) {
    for (int64_t p = p0; p < p1; ++p) {
      V3 lab[2];
      for (int img = 0; img < 2; ++img) {
        V3 rgb = xyzToLinearRgb(ycxczToXyz({opp[img][0][p], opp[img][1][p], opp[img][2][p]}));
        rgb = {std::clamp(rgb.x, 0.0, 1.0), std::clamp(rgb.y, 0.0, 1.0), std::clamp(rgb.z, 0.0, 1.0)};
        lab[img] = hunt(xyzToLab(linearRgbToXyz(rgb)));
      }
      const double powered = std::pow(hyab(lab[0], lab[1]), kQc);
      const double deltaC =
          powered < pccmax ? (kPt / pccmax) * powered : kPt + ((powered - pccmax) / (cmax - pccmax)) * (1.0 - kPt);
      const double edge = std::fabs(std::hypot(edgeX[0][p], edgeY[0][p]) - std::hypot(edgeX[1][p], edgeY[1][p]));
      const double point = std::fabs(std::hypot(pointX[0][p], pointY[0][p]) - std::hypot(pointX[1][p], pointY[1][p]));
      const double deltaF = std::pow(std::max(edge, point) / std::sqrt(2.0), kQf);
      out[p] = static_cast<float>(std::pow(deltaC, 1.0 - deltaF));
    }
  });
  return out;
}

std::vector<float> ldrFlip(const std::vector<float>& refSrgb, const std::vector<float>& testSrgb, int width, int height,
                           double ppd) {
  std::vector<float> r(refSrgb.size()), t(testSrgb.size());
  for (size_t i = 0; i < r.size(); ++i) r[i] = static_cast<float>(srgbToLinear(refSrgb[i]));
  for (size_t i = 0; i < t.size(); ++i) t[i] = static_cast<float>(srgbToLinear(testSrgb[i]));
  return ldrFlipLinear(r, t, width, height, ppd);
}

FlipExposures hdrExposureRange(const std::vector<float>& refLin, int width, int height,
                               const std::vector<uint8_t>& valid) {
  // compute_exposure_params, "aces", t_max = t_min = 0.85: the positive root of T(x) = t.
  constexpr double k0 = 0.6 * 0.6 * 2.51, k1 = 0.6 * 0.03, k2 = 0.0, k3 = 0.6 * 0.6 * 2.43, k4 = 0.6 * 0.59, k5 = 0.14,
                   t = 0.85;
  const double c0 = (k1 - k4 * t) / (k0 - k3 * t), c1 = (k2 - k5 * t) / (k0 - k3 * t);
  const double xT = -0.5 * c0 + std::sqrt(0.25 * c0 * c0 - c1);
  std::vector<double> y, positive;
  const size_t n = static_cast<size_t>(width) * height;
  for (size_t p = 0; p < n; ++p) {
    if (!valid[p]) continue;
    const double l = 0.2126 * refLin[3 * p] + 0.7152 * refLin[3 * p + 1] + 0.0722 * refLin[3 * p + 2];
    y.push_back(l);
    if (l > 0) positive.push_back(l);
  }
  FlipExposures e;
  if (positive.empty()) return e;
  const double yMax = *std::max_element(positive.begin(), positive.end());
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const size_t m = v.size() / 2;
    return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
  };
  double yMedian = median(y);
  if (!(yMedian > 0)) yMedian = median(positive);
  e.start = std::log2(xT / yMax);
  e.stop = std::log2(xT / yMedian);
  e.count = e.start == e.stop ? 1 : std::max(2, static_cast<int>(std::ceil(e.stop - e.start)));
  return e;
}

std::vector<float> hdrFlip(const std::vector<float>& refLin, const std::vector<float>& testLin, int width, int height,
                           double ppd, const FlipExposures& ex) {
  const size_t n = static_cast<size_t>(width) * height;
  std::vector<float> out(n, 0.0f), r(3 * n), t(3 * n);
  const double step = (ex.stop - ex.start) / std::max(ex.count - 1, 1);
  for (int i = 0; i < ex.count; ++i) {
    const double exposure = ex.start + i * step;
    parallelForChunks(static_cast<int64_t>(3 * n), 16384, [&](int64_t k0, int64_t k1) {
      for (int64_t k = k0; k < k1; ++k) {
        r[k] = static_cast<float>(acesToneMap(refLin[k], exposure));
        t[k] = static_cast<float>(acesToneMap(testLin[k], exposure));
      }
    });
    const auto ldr = ldrFlipLinear(r, t, width, height, ppd);
    for (size_t p = 0; p < n; ++p) out[p] = std::max(out[p], ldr[p]);
  }
  return out;
}

double flipWeightedPercentile(std::vector<double> values, double q) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  double total = 0;
  for (double v : values) total += v;
  const double target = total * q / 100.0;
  double cum = 0;
  size_t i = 0;
  for (; i < values.size(); ++i) {
    cum += values[i];
    if (cum >= target) break;
  }
  if (i >= values.size() - 1) return values.back();
  return 0.5 * (values[i] + values[i + 1]);
}

FlipStats flipStats(const std::vector<float>& map, const std::vector<uint8_t>& valid) {
  FlipStats s;
  std::vector<double> v;
  for (size_t p = 0; p < map.size(); ++p)
    if (valid[p]) v.push_back(map[p]);
  if (v.empty()) return s;
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / static_cast<double>(v.size());
  s.min = *std::min_element(v.begin(), v.end());
  s.max = *std::max_element(v.begin(), v.end());
  s.weightedMedian = flipWeightedPercentile(v, 50);
  s.weightedQuartile1 = flipWeightedPercentile(v, 25);
  s.weightedQuartile3 = flipWeightedPercentile(v, 75);
  return s;
}

}  // namespace rsmref::analysis
