#include "common/analysis/error_maps.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "common/analysis/colormap.h"
#include "common/analysis/font.h"
#include "common/core/color.h"
#include "common/core/error.h"

namespace rsmref::analysis {

namespace {

constexpr int kMinWidth = 320;
constexpr int kPad = 6, kBarHeight = 12;
constexpr std::array<uint8_t, 3> kBackground = {24, 24, 24};
constexpr std::array<uint8_t, 3> kInvalid = kInvalidPixel;
constexpr std::array<uint8_t, 3> kText = {235, 235, 235};

int lineHeight(int scale) { return (kGlyphHeight + 4) * scale; }

uint8_t toByte(double v) { return static_cast<uint8_t>(std::lround(std::clamp(v, 0.0, 1.0) * 255.0)); }

std::string formatNumber(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

void fill(Rgb8Image& img, int x0, int y0, int x1, int y1, const std::array<uint8_t, 3>& c) {
  for (int y = std::max(0, y0); y < std::min(img.height, y1); ++y)
    for (int x = std::max(0, x0); x < std::min(img.width, x1); ++x) {
      const size_t o = (static_cast<size_t>(y) * img.width + x) * 3;
      img.rgb[o] = c[0];
      img.rgb[o + 1] = c[1];
      img.rgb[o + 2] = c[2];
    }
}

// Canvas of the magnified image plus `strip` rows below, background-filled.
Rgb8Image canvas(int width, int height, int strip, int& scale, int minWidth = kMinWidth) {
  scale = mapMagnification(width, height);
  Rgb8Image img;
  img.width = std::max(width * scale, minWidth);
  img.height = height * scale + strip;
  img.rgb.assign(static_cast<size_t>(img.width) * img.height * 3, 0);
  fill(img, 0, 0, img.width, img.height, kBackground);
  return img;
}

void putPixel(Rgb8Image& img, int x, int y, int scale, const std::array<uint8_t, 3>& c) {
  fill(img, x * scale, y * scale, (x + 1) * scale, (y + 1) * scale, c);
}

}  // namespace

int legendTextScale(int canvasWidth) { return canvasWidth >= 480 ? 2 : 1; }

int legendHeight(int canvasWidth) {
  return kPad + kBarHeight + 4 + 3 * lineHeight(legendTextScale(canvasWidth)) + kPad;
}

int mapMagnification(int width, int height) {
  const int longest = std::max(width, height);
  return longest >= 256 ? 1 : std::max(1, 256 / std::max(longest, 1));
}

ErrorFields errorFields(const Image& test, const Image& ref, const ChannelSet& set) {
  return errorFields(test, set, ref, set);
}

ErrorFields errorFields(const Image& test, const ChannelSet& testSet, const Image& ref, const ChannelSet& set) {
  const auto w = pixelWeights(set);
  std::vector<int> ti, ri;
  for (size_t c = 0; c < set.names.size() && c < testSet.names.size(); ++c) {
    ti.push_back(test.requireChannel(testSet.names[c]));
    ri.push_back(ref.requireChannel(set.names[c]));
  }
  const size_t n = static_cast<size_t>(ref.width) * ref.height, ntc = test.channels.size(), nrc = ref.channels.size();
  ErrorFields f;
  f.signedDiff.resize(n);
  f.absError.resize(n);
  f.relError.resize(n);
  for (size_t p = 0; p < n; ++p) {
    double s = 0, a = 0, rel = 0;
    for (size_t c = 0; c < ti.size(); ++c) {
      const double t = test.pixels[p * ntc + ti[c]], r = ref.pixels[p * nrc + ri[c]], d = t - r;
      s += w[c] * d;
      a += w[c] * std::fabs(d);
      rel += d * d / (r * r + kRelMseEpsilon);
    }
    f.signedDiff[p] = s;
    f.absError[p] = a;
    f.relError[p] = std::sqrt(rel / static_cast<double>(ti.size()));
  }
  return f;
}

MapRangeSpec parseMapRange(const std::string& text) {
  const std::string bad =
      "--map-range must be max, pNN (0 < NN < 100, e.g. p99) or a positive number, not '" + text + "'";
  MapRangeSpec spec;
  if (text == "max") {
    spec.kind = MapRangeSpec::Kind::Max;
    return spec;
  }
  const bool percentile = !text.empty() && text[0] == 'p';
  const std::string number = percentile ? text.substr(1) : text;
  char* end = nullptr;
  const double v = std::strtod(number.c_str(), &end);
  if (number.empty() || end != number.c_str() + number.size() || !std::isfinite(v) || !(v > 0)) throw Error(bad);
  if (percentile && !(v < 100)) throw Error(bad);
  spec.kind = percentile ? MapRangeSpec::Kind::Percentile : MapRangeSpec::Kind::Value;
  spec.value = v;
  return spec;
}

std::string mapRangeName(const MapRangeSpec& spec) {
  if (spec.kind == MapRangeSpec::Kind::Max) return "max";
  char buf[40];
  std::snprintf(buf, sizeof buf, spec.kind == MapRangeSpec::Kind::Percentile ? "p%g" : "%g", spec.value);
  return buf;
}

MapRange mapRange(const std::vector<double>& magnitudes, const std::vector<uint8_t>& valid, const MapRangeSpec& spec) {
  MapRange r;
  std::vector<double> v;
  for (size_t p = 0; p < magnitudes.size(); ++p)
    if (valid[p] && std::isfinite(magnitudes[p])) v.push_back(magnitudes[p]);
  r.validPixels = static_cast<int64_t>(v.size());
  for (double m : v) r.max = std::max(r.max, m);
  switch (spec.kind) {
    case MapRangeSpec::Kind::Max:
      r.hi = r.max;
      r.how = "max";
      break;
    case MapRangeSpec::Kind::Value:
      r.hi = spec.value;
      r.how = "value";
      break;
    case MapRangeSpec::Kind::Percentile:
      r.hi = percentile(v, spec.value);
      r.how = mapRangeName(spec);
      if (!(r.hi > 0) && r.max > 0) {
        r.hi = r.max;
        r.how = "max (" + mapRangeName(spec) + " is 0)";
      }
      break;
  }
  for (double m : v) r.clipped += m > r.hi ? 1 : 0;
  return r;
}

std::array<uint8_t, 3> mapColour(double v, MapKind kind, const MapLegend& legend) {
  if (kind == MapKind::Diverging) {
    if (legend.clip && v > legend.hi) return kClipDivergingHigh;
    if (legend.clip && v < -legend.hi) return kClipDivergingLow;
    const std::array<float, 3> c = diverging(legend.hi > 0 ? v / legend.hi : 0.0);
    return {toByte(c[0]), toByte(c[1]), toByte(c[2])};
  }
  if (legend.clip && v > legend.hi) return kClipMagma;
  const double span = legend.hi - legend.lo;
  const std::array<float, 3> c = magma(span > 0 ? (v - legend.lo) / span : 0.0);
  return {toByte(c[0]), toByte(c[1]), toByte(c[2])};
}

namespace {

// Colours the map's pixels into img, each pixel a scale × scale block.
void paintMap(Rgb8Image& img, const std::vector<double>& values, int width, int height,
              const std::vector<uint8_t>& valid, int scale, MapKind kind, const MapLegend& legend) {
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const size_t p = static_cast<size_t>(y) * width + x;
      putPixel(img, x, y, scale, valid[p] ? mapColour(values[p], kind, legend) : kInvalid);
    }
}

// The colour bar (with clip swatches at its ends when legend.clip) and its numbers, from row top of img.
void paintLegend(Rgb8Image& img, int top, MapKind kind, const MapLegend& legend) {
  const int ts = legendTextScale(img.width), lh = lineHeight(ts);
  constexpr int kSwatch = 12, kGap = 3;
  const int x0 = 8, x1 = img.width - 8;
  const int barTop = top + kPad;
  const int b0 = legend.clip && kind == MapKind::Diverging ? x0 + kSwatch + kGap : x0;
  const int b1 = legend.clip ? x1 - kSwatch - kGap : x1;
  for (int x = b0; x < b1; ++x) {
    const double u = (x - b0 + 0.5) / static_cast<double>(b1 - b0);
    const double t = kind == MapKind::Diverging ? 2.0 * u - 1.0 : u;
    const std::array<float, 3> c = kind == MapKind::Magma ? magma(t) : diverging(t);
    fill(img, x, barTop, x + 1, barTop + kBarHeight, {toByte(c[0]), toByte(c[1]), toByte(c[2])});
  }
  if (legend.clip) {
    fill(img, x1 - kSwatch, barTop, x1, barTop + kBarHeight,
         kind == MapKind::Diverging ? kClipDivergingHigh : kClipMagma);
    if (kind == MapKind::Diverging) fill(img, x0, barTop, x0 + kSwatch, barTop + kBarHeight, kClipDivergingLow);
  }
  const int textY = barTop + kBarHeight + 4;
  const std::string lo = formatNumber(legend.lo), hi = formatNumber(legend.hi);
  drawText(img.rgb, img.width, img.height, b0, textY, lo, ts, kText);
  drawText(img.rgb, img.width, img.height, b1 - textWidth(hi, ts), textY, hi, ts, kText);
  if (kind == MapKind::Diverging)
    drawText(img.rgb, img.width, img.height, (b0 + b1 - textWidth("0", ts)) / 2, textY, "0", ts, kText);
  drawText(img.rgb, img.width, img.height, x0, textY + lh, legend.title, ts, kText);
  drawText(img.rgb, img.width, img.height, x0, textY + 2 * lh, legend.note, ts, kText);
}

}  // namespace

Rgb8Image renderErrorMap(const std::vector<double>& values, int width, int height, const std::vector<uint8_t>& valid,
                         MapKind kind, const MapLegend& legend) {
  int scale = 1;
  const int canvasWidth = std::max(width * mapMagnification(width, height), legend.minWidth);
  Rgb8Image img = canvas(width, height, legendHeight(canvasWidth), scale, legend.minWidth);
  paintMap(img, values, width, height, valid, scale, kind, legend);
  paintLegend(img, height * scale, kind, legend);
  return img;
}

double displayScale(const Image& ref, const ChannelSet& set, const std::vector<uint8_t>& valid) {
  const auto y = pixelScalar(ref, set);
  std::vector<double> v;
  for (size_t p = 0; p < y.size(); ++p)
    if (valid[p]) v.push_back(y[p]);
  const double p99 = percentile(v, 99.0);
  return p99 > 0 ? 1.0 / p99 : 1.0;
}

Rgb8Image toneMapForDisplay(const Image& image, const ChannelSet& set, double scale, const std::string& caption) {
  int mag = 1;
  const int canvasWidth = std::max(image.width * mapMagnification(image.width, image.height), kMinWidth);
  const int ts = legendTextScale(canvasWidth);
  Rgb8Image img = canvas(image.width, image.height, kPad + lineHeight(ts) + kPad, mag);
  std::vector<int> idx;
  for (const auto& n : set.names) idx.push_back(image.requireChannel(n));
  const auto grey = pixelScalar(image, set);
  const size_t nc = image.channels.size();
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) {
      const size_t p = static_cast<size_t>(y) * image.width + x;
      std::array<uint8_t, 3> c;
      for (int k = 0; k < 3; ++k) {
        const double v = set.rgbTriplet ? image.pixels[p * nc + idx[k]] : grey[p];
        c[k] = toByte(linearToSrgb(v * scale));
      }
      putPixel(img, x, y, mag, c);
    }
  drawText(img.rgb, img.width, img.height, 8, image.height * mag + kPad, caption, ts, kText);
  return img;
}

void writeRgbPng(const std::string& path, const Rgb8Image& image) {
  if (image.width <= 0 || image.height <= 0) throw Error(path + ": refusing to write an empty image");
  writePng8(path, image.width, image.height, 3, image.rgb);
}

}  // namespace rsmref::analysis
