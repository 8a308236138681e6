#include "common/analysis/metrics.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <sstream>

#include "common/core/channels.h"
#include "common/core/error.h"

namespace rsmref::analysis {

namespace {

std::string lastComponent(const std::string& name) {
  const size_t dot = name.rfind('.');
  return dot == std::string::npos ? name : name.substr(dot + 1);
}

// The part before the last '.', "" for a name without one.
std::string baseOf(const std::string& name) {
  const size_t dot = name.rfind('.');
  return dot == std::string::npos ? std::string() : name.substr(0, dot);
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// The red, green, blue channels of base ("" = the plain R, G, B) in the image, or an empty set.
ChannelSet triplet(const Image& image, const std::string& base) {
  std::array<std::string, 3> found;
  for (const auto& n : image.channels) {
    if (baseOf(n) != base) continue;
    const int c = colourComponent(n);
    if (c >= 0 && found[c].empty()) found[c] = n;
  }
  if (found[0].empty() || found[1].empty() || found[2].empty()) return {};
  return {{found[0], found[1], found[2]}, true};
}

std::string channelList(const Image& image) {
  std::string s;
  const size_t shown = std::min<size_t>(image.channels.size(), 12);
  for (size_t i = 0; i < shown; ++i) s += (i ? ", " : "") + image.channels[i];
  if (image.channels.size() > shown) s += ", ... (" + std::to_string(image.channels.size()) + " in all)";
  return s.empty() ? "none" : s;
}

ChannelSet resolveAuto(const Image& image) {
  if (ChannelSet s = triplet(image, channels::kIndirect); s.rgbTriplet) return s;
  if (ChannelSet s = triplet(image, ""); s.rgbTriplet) return s;
  std::vector<std::string> bases;
  for (const auto& n : image.channels)
    if (colourComponent(n) >= 0 && !baseOf(n).empty()) bases.push_back(baseOf(n));
  std::sort(bases.begin(), bases.end());
  for (const auto& b : bases)
    if (ChannelSet s = triplet(image, b); s.rgbTriplet) return s;
  std::vector<std::string> colour;
  for (const auto& n : image.channels)
    if (!isAlphaChannel(n)) colour.push_back(n);
  if (colour.size() == 1 && image.channels.size() <= 2) return {colour, false};
  throw Error("has neither E_ind nor an R,G,B layer nor a single grey channel (channels: " + channelList(image) +
              "); name the channels with --channels");
}

}  // namespace

int colourComponent(const std::string& name) {
  const std::string c = lower(lastComponent(name));
  if (c == "r" || c == "red") return 0;
  if (c == "g" || c == "green") return 1;
  if (c == "b" || c == "blue") return 2;
  return -1;
}

std::string channelSetBase(const ChannelSet& set) { return set.rgbTriplet ? baseOf(set.names[0]) : std::string(); }

bool isAlphaChannel(const std::string& name) {
  const std::string c = lower(lastComponent(name));
  return c == "a" || c == "alpha";
}

ChannelSet resolveChannels(const Image& image, const std::string& spec) {
  if (spec == kAutoChannels) return resolveAuto(image);
  ChannelSet set;
  if (spec.find(',') != std::string::npos) {
    std::stringstream ss(spec);
    std::string name;
    while (std::getline(ss, name, ','))
      if (!name.empty()) set.names.push_back(name);
    if (set.names.size() == 3) {
      std::array<std::string, 3> ordered;
      const std::string base = baseOf(set.names[0]);
      bool colour = true;
      for (const auto& n : set.names) {
        const int c = colourComponent(n);
        colour = colour && c >= 0 && baseOf(n) == base && ordered[c].empty();
        if (colour) ordered[c] = n;
      }
      if (colour) set = {{ordered[0], ordered[1], ordered[2]}, true};
    }
  } else if (ChannelSet s = triplet(image, spec); s.rgbTriplet) {
    set = s;
  } else {
    set.names.push_back(spec);
  }
  if (set.names.empty()) throw Error("empty channel set '" + spec + "'");
  for (const auto& n : set.names)
    if (!image.hasChannel(n)) throw Error("image has no channel '" + n + "'");
  return set;
}

std::vector<uint8_t> validityMask(const Image& test, const Image& ref, const std::string& maskChannel) {
  const size_t n = static_cast<size_t>(ref.width) * ref.height;
  std::vector<uint8_t> valid(n, 1);
  if (maskChannel.empty()) return valid;
  for (const Image* img : {&test, &ref}) {
    const int c = img->channelIndex(maskChannel);
    if (c < 0) continue;
    const size_t nc = img->channels.size();
    for (size_t p = 0; p < n; ++p)
      if (!(img->pixels[p * nc + c] >= 0.5f)) valid[p] = 0;
  }
  return valid;
}

std::vector<double> pixelWeights(const ChannelSet& set) {
  if (set.rgbTriplet) return {kLumR, kLumG, kLumB};
  return std::vector<double>(set.names.size(), 1.0 / static_cast<double>(set.names.size()));
}

std::vector<double> pixelScalar(const Image& image, const ChannelSet& set) {
  const auto w = pixelWeights(set);
  std::vector<int> idx;
  for (const auto& n : set.names) idx.push_back(image.requireChannel(n));
  const size_t n = static_cast<size_t>(image.width) * image.height, nc = image.channels.size();
  std::vector<double> out(n, 0.0);
  for (size_t p = 0; p < n; ++p) {
    double s = 0;
    for (size_t c = 0; c < idx.size(); ++c) s += w[c] * image.pixels[p * nc + idx[c]];
    out[p] = s;
  }
  return out;
}

double percentile(std::vector<double> values, double q) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const double rank = std::clamp(q / 100.0, 0.0, 1.0) * static_cast<double>(values.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(rank));
  const size_t hi = std::min(lo + 1, values.size() - 1);
  const double f = rank - static_cast<double>(lo);
  return values[lo] + f * (values[hi] - values[lo]);
}

double meanSsim(const std::vector<double>& x, const std::vector<double>& y, int width, int height,
                const std::vector<uint8_t>& valid, double dynamicRange) {
  const double c1 = (kSsimK1 * dynamicRange) * (kSsimK1 * dynamicRange);
  const double c2 = (kSsimK2 * dynamicRange) * (kSsimK2 * dynamicRange);
  double g[2 * kSsimRadius + 1];
  for (int i = -kSsimRadius; i <= kSsimRadius; ++i)
    g[i + kSsimRadius] = std::exp(-(i * i) / (2.0 * kSsimSigma * kSsimSigma));
  double sum = 0;
  int64_t count = 0;
  for (int py = 0; py < height; ++py) {
    for (int px = 0; px < width; ++px) {
      if (!valid[static_cast<size_t>(py) * width + px]) continue;
      double wsum = 0, mx = 0, my = 0, sxx = 0, syy = 0, sxy = 0;
      for (int dy = -kSsimRadius; dy <= kSsimRadius; ++dy) {
        const int qy = py + dy;
        if (qy < 0 || qy >= height) continue;
        for (int dx = -kSsimRadius; dx <= kSsimRadius; ++dx) {
          const int qx = px + dx;
          if (qx < 0 || qx >= width) continue;
          const size_t q = static_cast<size_t>(qy) * width + qx;
          if (!valid[q]) continue;
          const double w = g[dx + kSsimRadius] * g[dy + kSsimRadius];
          wsum += w;
          mx += w * x[q];
          my += w * y[q];
          sxx += w * x[q] * x[q];
          syy += w * y[q] * y[q];
          sxy += w * x[q] * y[q];
        }
      }
      mx /= wsum;
      my /= wsum;
      const double vx = std::max(0.0, sxx / wsum - mx * mx), vy = std::max(0.0, syy / wsum - my * my);
      const double cxy = sxy / wsum - mx * my;
      const double num = (2 * mx * my + c1) * (2 * cxy + c2);
      const double den = (mx * mx + my * my + c1) * (vx + vy + c2);
      // Both constants are 0 only for an all-black reference; identical black images are then a perfect match.
      sum += den > 0 ? num / den : (vx == vy && mx == my ? 1.0 : 0.0);
      ++count;
    }
  }
  return count ? sum / static_cast<double>(count) : 1.0;
}

ErrorMetrics computeMetrics(const Image& test, const Image& ref, const ChannelSet& set,
                            const std::vector<uint8_t>& valid) {
  return computeMetrics(test, set, ref, set, valid);
}

ErrorMetrics computeMetrics(const Image& test, const ChannelSet& testSet, const Image& ref, const ChannelSet& set,
                            const std::vector<uint8_t>& valid) {
  if (test.width != ref.width || test.height != ref.height) throw Error("images differ in size");
  if (testSet.names.size() != set.names.size()) throw Error("the channel sets differ in size");
  ErrorMetrics m;
  m.channelCount = static_cast<int>(set.names.size());
  const auto w = pixelWeights(set);
  std::vector<int> ti, ri;
  for (size_t c = 0; c < set.names.size(); ++c) {
    ti.push_back(test.requireChannel(testSet.names[c]));
    ri.push_back(ref.requireChannel(set.names[c]));
  }
  const size_t ntc = test.channels.size(), nrc = ref.channels.size();
  const int W = ref.width, H = ref.height;
  double sumAbs = 0, sumSq = 0, sumRel = 0, sumSigned = 0;
  std::vector<double> pixelErrors;
  pixelErrors.reserve(static_cast<size_t>(W) * H);
  m.peak = 0;
  bool first = true;
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) {
      const size_t p = static_cast<size_t>(y) * W + x;
      if (!valid[p]) continue;
      ++m.validPixels;
      double e = 0;
      for (size_t c = 0; c < ti.size(); ++c) {
        const double t = test.pixels[p * ntc + ti[c]], r = ref.pixels[p * nrc + ri[c]];
        if (!std::isfinite(t)) ++m.nonFiniteTest;
        if (!std::isfinite(r)) ++m.nonFiniteRef;
        const double d = t - r, a = std::fabs(d);
        sumAbs += a;
        sumSq += d * d;
        sumSigned += d;
        sumRel += d * d / (r * r + kRelMseEpsilon);
        m.sumTest += t;
        m.sumRef += r;
        if (first || r > m.peak) m.peak = r;
        if (first || a > m.maxAbsError) {
          m.maxAbsError = a;
          m.maxX = x;
          m.maxY = y;
          m.maxChannel = set.names[c];
        }
        first = false;
        e += w[c] * a;
      }
      pixelErrors.push_back(e);
    }
  }
  const double n = static_cast<double>(m.validPixels) * m.channelCount;
  if (m.validPixels > 0) {
    m.mae = sumAbs / n;
    m.mse = sumSq / n;
    m.rmse = std::sqrt(m.mse);
    m.relMse = sumRel / n;
    m.meanSignedError = sumSigned / n;
    // Undefined (NaN) when a compared value is NaN, as every other metric then: not +inf (issue 35).
    m.psnr = std::isnan(m.mse) ? m.mse
             : m.mse > 0       ? 10.0 * std::log10(m.peak * m.peak / m.mse)
                               : std::numeric_limits<double>::infinity();
  }
  for (size_t i = 0; i < kErrorPercentiles.size(); ++i)
    m.percentiles[i] = percentile(pixelErrors, kErrorPercentiles[i]);

  const auto ly = pixelScalar(ref, set), lx = pixelScalar(test, testSet);
  double lmax = 0;
  for (size_t p = 0; p < ly.size(); ++p)
    if (valid[p]) lmax = std::max(lmax, ly[p]);
  m.ssimDynamicRange = lmax;
  m.ssim = meanSsim(lx, ly, W, H, valid, lmax);
  return m;
}

}  // namespace rsmref::analysis
