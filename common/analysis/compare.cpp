#include <glm/gtc/constants.hpp>
#include <OpenImageIO/strutil.h>

#include "common/core/json_text.h"
#include "common/analysis/compare.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "common/core/channels.h"
#include "common/core/color.h"
#include "common/core/version.h"

namespace rsmref::analysis {

namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

// JSON number, or null where it is not finite (JSON has no inf/NaN).
nlohmann::json num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

std::string sizeText(const Image& img) { return std::to_string(img.width) + "x" + std::to_string(img.height); }

bool hasRgb(const Image& img, const std::string& base) {
  for (const auto& n : channels::rgb(base))
    if (!img.hasChannel(n)) return false;
  return true;
}

// The channel set as interleaved RGB for FLIP: the triplet itself, or the per-pixel scalar as grey.
std::vector<float> flipInput(const Image& img, const ChannelSet& set, bool clampUnit) {
  const size_t n = static_cast<size_t>(img.width) * img.height, nc = img.channels.size();
  std::vector<float> out(3 * n);
  const auto grey = set.rgbTriplet ? std::vector<double>() : pixelScalar(img, set);
  std::array<int, 3> idx{};
  if (set.rgbTriplet)
    for (int k = 0; k < 3; ++k) idx[k] = img.requireChannel(set.names[k]);
  for (size_t p = 0; p < n; ++p)
    for (int k = 0; k < 3; ++k) {
      float v = set.rgbTriplet ? img.pixels[p * nc + idx[k]] : static_cast<float>(grey[p]);
      if (!std::isfinite(v)) v = 0.0f;
      out[3 * p + k] = clampUnit ? std::clamp(v, 0.0f, 1.0f) : v;
    }
  return out;
}

}  // namespace

MapRangeSpec relativeMapRange(const MapRangeSpec& spec) {
  return spec.kind == MapRangeSpec::Kind::Value ? MapRangeSpec{} : spec;
}

std::string rangeNote(const MapRange& range) {
  char buf[160];
  const double pct = range.validPixels > 0 ? 100.0 * static_cast<double>(range.clipped) / range.validPixels : 0.0;
  if (range.clipped > 0)
    std::snprintf(buf, sizeof buf, "top = %s, max %.3g, %lld px (%.2g%%) above", range.how.c_str(), range.max,
                  static_cast<long long>(range.clipped), pct);
  else
    std::snprintf(buf, sizeof buf, "top = %s, max %.3g, none above", range.how.c_str(), range.max);
  return buf;
}

nlohmann::json mapRangeJson(const MapRange& range) {
  return {{"top", range.hi},
          {"max", range.max},
          {"how", range.how},
          {"clippedPixels", range.clipped},
          {"clippedFraction", range.validPixels > 0 ? static_cast<double>(range.clipped) / range.validPixels : 0.0}};
}

std::string dumpJson(const nlohmann::json& j, int indent) { return jsonText(j, indent); }

FlipMode parseFlipMode(const std::string& v) {
  if (v == "auto") return FlipMode::Auto;
  if (v == "hdr") return FlipMode::Hdr;
  if (v == "ldr") return FlipMode::Ldr;
  if (v == "off") return FlipMode::Off;
  throw Error("--flip must be auto, hdr, ldr or off, not '" + v + "'");
}

const char* flipModeName(FlipMode m) {
  switch (m) {
    case FlipMode::Auto:
      return "auto";
    case FlipMode::Hdr:
      return "hdr";
    case FlipMode::Ldr:
      return "ldr";
    case FlipMode::Off:
      break;
  }
  return "off";
}

InputTransfer parseInputTransfer(const std::string& v) {
  if (v == "auto") return InputTransfer::Auto;
  if (v == "srgb") return InputTransfer::Srgb;
  if (v == "linear") return InputTransfer::Linear;
  throw Error("--input-transfer must be auto, srgb or linear, not '" + v + "'");
}

void parseScale(const std::string& v, CompareOptions& o) {
  if (v == "auto") {
    o.fitScale = true;
    o.scale = 1;
    return;
  }
  char* end = nullptr;
  const double k = std::strtod(v.c_str(), &end);
  if (v.empty() || end != v.c_str() + v.size() || !std::isfinite(k) || !(k > 0))
    throw Error("--scale must be auto or a positive number, not '" + v + "'");
  o.fitScale = false;
  o.scale = k;
}

FlipMode resolveFlipMode(FlipMode mode, const Image& test, const Image& ref) {
  if (mode != FlipMode::Auto) return mode;
  return test.encoding.displayReferred && ref.encoding.displayReferred ? FlipMode::Ldr : FlipMode::Hdr;
}

void decodeInputTransfer(Image& image, InputTransfer transfer, const std::string& maskChannel) {
  const bool srgb =
      transfer == InputTransfer::Srgb || (transfer == InputTransfer::Auto && image.encoding.displayReferred);
  if (!srgb || image.encoding.transfer == "srgb") return;
  // OpenImageIO gives code / (2^bits − 1) as a float; the exact code value is decoded, as a lookup table would.
  const double codes = image.encoding.dataType == "uint8" ? 255.0 : image.encoding.dataType == "uint16" ? 65535.0 : 0.0;
  const size_t nc = image.channels.size(), n = static_cast<size_t>(image.width) * image.height;
  for (size_t c = 0; c < nc; ++c) {
    if (isAlphaChannel(image.channels[c]) || image.channels[c] == maskChannel) continue;
    for (size_t p = 0; p < n; ++p) {
      float& v = image.pixels[p * nc + c];
      const double encoded = codes > 0 ? std::round(static_cast<double>(v) * codes) / codes : static_cast<double>(v);
      v = static_cast<float>(srgbToLinear(encoded));
    }
  }
  image.encoding.transfer = "srgb";
}

Image readComparisonInput(const std::string& path, InputTransfer transfer, const std::string& maskChannel,
                          int64_t maxPixels) {
  Image image = readAnyImage(path, maxPixels);
  decodeInputTransfer(image, transfer, maskChannel);
  return image;
}

const std::vector<CommonFactor>& commonFactors() {
  static const std::vector<CommonFactor> factors = [] {
    const double pi = glm::pi<double>();
    const std::string piCause =
        "radiance against irradiance (L = rho/pi E), or a kernel with or without the "
        "Lambertian 1/pi (thesis Eq. 3.2 drops it)";
    std::vector<CommonFactor> f = {
        {"1", 1.0, "the same units"},
        {"1/pi", 1.0 / pi, "the test is pi times the reference: " + piCause},
        {"pi", pi, "the test is 1/pi of the reference: " + piCause},
        {"1/(2pi)", 1.0 / (2.0 * pi), "the test is 2pi times the reference: a hemisphere's solid angle"},
        {"2pi", 2.0 * pi, "the test is 1/(2pi) of the reference: a hemisphere's solid angle"},
        {"1/(4pi)", 1.0 / (4.0 * pi),
         "the test is 4pi times the reference: a point light's power against its "
         "intensity (Phi = 4pi I)"},
        {"4pi", 4.0 * pi,
         "the test is 1/(4pi) of the reference: a point light's intensity against its power "
         "(I = Phi / 4pi)"},
        {"1/2", 0.5, "the test is twice the reference: counted twice (two-sided, two lights)"},
        {"2", 2.0, "the test is half the reference: half of it missing (one side, one of two lights)"},
        {"1/4", 0.25, "the test is 4 times the reference: a sum over 2x2 pixels, not their mean"},
        {"4", 4.0, "the test is a quarter of the reference: a mean over 2x2 pixels where a sum was meant"},
    };
    for (int e = -6; e <= 6; ++e) {
      if (e == 0) continue;
      f.push_back(
          {"1e" + std::to_string(e), std::pow(10.0, e), "a unit prefix or an exposure of 10^" + std::to_string(-e)});
    }
    return f;
  }();
  return factors;
}

FactorMatch nearestCommonFactor(double k) {
  FactorMatch m;
  double best = INFINITY;
  for (const CommonFactor& f : commonFactors()) {
    const double d = std::fabs(std::log(k / f.value));
    if (d < best) {
      best = d;
      m.factor = &f;
    }
  }
  if (m.factor) m.off = std::fabs(k / m.factor->value - 1.0);
  return m;
}

std::string scaleAdvice(double k) {
  char buf[512];
  const FactorMatch m = nearestCommonFactor(k);
  if (m.within())
    std::snprintf(buf, sizeof buf,
                  "K = %.5g (1/K = %.5g) is %s within %.2g %%: %s (K also holds the test's own "
                  "energy error)",
                  k, 1.0 / k, m.factor->name.c_str(), 100.0 * m.off, m.factor->cause.c_str());
  else
    std::snprintf(buf, sizeof buf, "K = %.5g (1/K = %.5g) is no common factor within %.0f %% (nearest %s, %.2g %% off)",
                  k, 1.0 / k, 100.0 * kCommonFactorTolerance, m.factor ? m.factor->name.c_str() : "none",
                  100.0 * m.off);
  return buf;
}

ScaleFit fitTestScale(const Image& test, const ChannelSet& testSet, const Image& ref, const ChannelSet& refSet,
                      const std::vector<uint8_t>& valid) {
  std::vector<int> ti, ri;
  for (size_t c = 0; c < refSet.names.size(); ++c) {
    ti.push_back(test.requireChannel(testSet.names[c]));
    ri.push_back(ref.requireChannel(refSet.names[c]));
  }
  const size_t n = static_cast<size_t>(ref.width) * ref.height, ntc = test.channels.size(), nrc = ref.channels.size();
  double tr = 0, tt = 0, sumT = 0, sumR = 0;
  for (size_t p = 0; p < n; ++p) {
    if (!valid[p]) continue;
    for (size_t c = 0; c < ti.size(); ++c) {
      const double t = test.pixels[p * ntc + ti[c]], r = ref.pixels[p * nrc + ri[c]];
      if (!std::isfinite(t) || !std::isfinite(r)) continue;
      tr += t * r;
      tt += t * t;
      sumT += t;
      sumR += r;
    }
  }
  if (!(tt > 0)) throw Error("--scale auto: the test is 0 over the valid pixels, so no scale fits");
  ScaleFit fit;
  fit.k = sumR / sumT;
  fit.leastSquares = tr / tt;
  if (!std::isfinite(fit.k) || !(fit.k > 0)) {
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "--scale auto: the ratio of sums is %g (least squares %g), not positive (the test and the "
                  "reference are not alike up to a scale)",
                  fit.k, fit.leastSquares);
    throw Error(buf);
  }
  fit.nearest = nearestCommonFactor(fit.k);
  return fit;
}

Image flippedImage(const Image& image, bool rows, bool cols) {
  Image out = image;
  const size_t nc = image.channels.size();
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) {
      const int sx = cols ? image.width - 1 - x : x, sy = rows ? image.height - 1 - y : y;
      const size_t src = (static_cast<size_t>(sy) * image.width + sx) * nc,
                   dst = (static_cast<size_t>(y) * image.width + x) * nc;
      std::copy_n(&image.pixels[src], nc, &out.pixels[dst]);
    }
  return out;
}

namespace {

// RMSE of the test read mirrored (rows, cols) against the reference, over the pixels valid in both as read.
double mirroredRmse(const Image& test, const ChannelSet& testSet, const Image& ref, const ChannelSet& refSet,
                    const std::vector<uint8_t>& refValid, int testMask, bool rows, bool cols) {
  const int W = ref.width, H = ref.height;
  const size_t nt = test.channels.size(), nr = ref.channels.size();
  std::vector<int> ti, ri;
  for (size_t c = 0; c < refSet.names.size(); ++c) {
    ti.push_back(test.requireChannel(testSet.names[c]));
    ri.push_back(ref.requireChannel(refSet.names[c]));
  }
  double sq = 0;
  int64_t count = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const size_t p = static_cast<size_t>(y) * W + x;
      const size_t q = static_cast<size_t>(rows ? H - 1 - y : y) * W + (cols ? W - 1 - x : x);
      if (!refValid[p] || (testMask >= 0 && !(test.pixels[q * nt + testMask] >= 0.5f))) continue;
      for (size_t c = 0; c < ti.size(); ++c) {
        const double d = double(test.pixels[q * nt + ti[c]]) - ref.pixels[p * nr + ri[c]];
        if (!std::isfinite(d)) continue;
        sq += d * d;
        ++count;
      }
    }
  return count > 0 ? std::sqrt(sq / static_cast<double>(count)) : NAN;
}

}  // namespace

OrientationCheck checkOrientation(const Image& test, const ChannelSet& testSet, const Image& ref,
                                  const ChannelSet& refSet, const std::string& maskChannel) {
  OrientationCheck o;
  // The reference's own mask; the test's is read where the mirrored pixel comes from.
  std::vector<uint8_t> refValid = validityMask(ref, ref, maskChannel);
  const int testMask = maskChannel.empty() ? -1 : test.channelIndex(maskChannel);
  o.rmseAsGiven = mirroredRmse(test, testSet, ref, refSet, refValid, testMask, false, false);
  o.rmseFlipRows = mirroredRmse(test, testSet, ref, refSet, refValid, testMask, true, false);
  o.rmseFlipCols = mirroredRmse(test, testSet, ref, refSet, refValid, testMask, false, true);
  const double best = std::min(o.rmseFlipRows, o.rmseFlipCols);
  if (std::isfinite(best) && std::isfinite(o.rmseAsGiven) && best < 0.5 * o.rmseAsGiven)
    o.better = o.rmseFlipRows <= o.rmseFlipCols ? "--flip-rows" : "--flip-cols";
  return o;
}

Image scaledImage(const Image& image, double k, const std::string& maskChannel) {
  Image out = image;
  const size_t nc = out.channels.size(), n = static_cast<size_t>(out.width) * out.height;
  for (size_t c = 0; c < nc; ++c) {
    if (isAlphaChannel(out.channels[c]) || out.channels[c] == maskChannel) continue;
    for (size_t p = 0; p < n; ++p) out.pixels[p * nc + c] = static_cast<float>(k * out.pixels[p * nc + c]);
  }
  return out;
}

ComparedChannels checkComparable(const Image& test, const std::string& testPath, const Image& ref,
                                 const std::string& refPath, const std::string& channelSpec) {
  if (test.width != ref.width || test.height != ref.height)
    throw MismatchError(testPath + " (" + sizeText(test) + ") and " + refPath + " (" + sizeText(ref) +
                        ") differ in size");
  ComparedChannels sets;
  if (channelSpec == kAutoChannels) {
    try {
      sets.ref = resolveChannels(ref, channelSpec);
    } catch (const Error& e) {
      throw MismatchError(refPath + " " + e.what());
    }
    try {
      sets.test = resolveChannels(test, channelSpec);
    } catch (const Error& e) {
      throw MismatchError(testPath + " " + e.what());
    }
    if (sets.test.rgbTriplet != sets.ref.rgbTriplet || sets.test.names.size() != sets.ref.names.size())
      throw MismatchError(testPath + "'s channels " + OIIO::Strutil::join(sets.test.names, ",") + " and " + refPath +
                          "'s channels " + OIIO::Strutil::join(sets.ref.names, ",") +
                          " are not the same kind of set (name them "
                          "with --channels)");
    return sets;
  }
  try {
    sets.ref = resolveChannels(ref, channelSpec);
  } catch (const Error&) {
    throw MismatchError(refPath + " has no channel set '" + channelSpec + "' (compared with " + testPath + ")");
  }
  for (const auto& n : sets.ref.names)
    if (!test.hasChannel(n)) throw MismatchError(testPath + " has no channel '" + n + "' that " + refPath + " has");
  sets.test = sets.ref;
  return sets;
}

namespace {

// The layers that go with a compared layer: E_ind → E_ind_novis, E_ind_window, E_ind_window_novis (a light's
// layer likewise: light1.E_ind → light1.E_ind_novis, ...). Only the E_ind family has them.
bool isIndirectLayer(const std::string& base) {
  const std::string& e = channels::kIndirect;
  return base == e ||
         (base.size() > e.size() + 1 && base.compare(base.size() - e.size() - 1, std::string::npos, "." + e) == 0);
}
std::string noVisLayer(const std::string& base) { return base + "_novis"; }
std::string windowLayer(const std::string& base) { return base + "_window"; }
std::string windowNoVisLayer(const std::string& base) { return base + "_window_novis"; }

RgbNames rgbNames(const std::string& base) { return channels::rgb(base); }
RgbNames namesOf(const ChannelSet& set) { return {set.names[0], set.names[1], set.names[2]}; }

// The test's estimate without visibility: the --test-novis image's twin of the compared layer, else its copy of
// the compared channels (a run with visibility off); or the test's own twin. Null image where there is none.
struct NoVisSource {
  const Image* image = nullptr;
  RgbNames names;
};
NoVisSource findTestNoVis(const Image& test, const ChannelSet& testSet, const Image* testNoVis,
                          const std::string& refNoVisBase) {
  const std::string base = channelSetBase(testSet);
  if (testNoVis) {
    std::vector<std::string> candidates;
    if (isIndirectLayer(base)) candidates.push_back(noVisLayer(base));
    candidates.push_back(refNoVisBase);
    for (const auto& c : candidates)
      if (hasRgb(*testNoVis, c)) return {testNoVis, rgbNames(c)};
    bool all = true;
    for (const auto& n : testSet.names) all = all && testNoVis->hasChannel(n);
    if (all) return {testNoVis, namesOf(testSet)};
    throw MismatchError("the without-visibility test image has neither " + refNoVisBase + " nor " +
                        OIIO::Strutil::join(testSet.names, ","));
  }
  if (isIndirectLayer(base) && hasRgb(test, noVisLayer(base))) return {&test, rgbNames(noVisLayer(base))};
  return {};
}

// The rmax of a header's params (an estimate's "rmax", a window reference's "window.rmax"), NaN where absent.
double headerRmax(const Image& img, bool window) {
  auto it = img.strings.find(channels::kAttrParams);
  if (it == img.strings.end()) return NAN;
  const auto j = nlohmann::json::parse(it->second, nullptr, false);
  if (!j.is_object()) return NAN;
  const auto& holder = window ? j.value("window", nlohmann::json::object()) : j;
  return holder.is_object() && holder.contains("rmax") && holder["rmax"].is_number() ? holder["rmax"].get<double>()
                                                                                     : NAN;
}

// A window of r_max ≥ √2 RSM widths reaches every texel from any projection inside the RSM.
constexpr double kWholeRsmRmax = 1.41421356;

std::string energyWarning(double ratio, const Image& test) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "energy test/ref = %.4g is outside [%.2g, %.3g]: ", ratio, kEnergyRatioLow,
                kEnergyRatioHigh);
  std::string s = buf;
  const double rmax = headerRmax(test, false);
  if (std::isfinite(rmax) && rmax < kWholeRsmRmax && ratio < kEnergyRatioLow) {
    std::snprintf(buf, sizeof buf,
                  "the test's --rmax %.3g window reaches only part of the RSM (truncation: compare with a "
                  "`rsmref reference --window-of` for the error split); or ",
                  rmax);
    s += buf;
  }
  return s + "other units or another quantity? try --scale auto (" + scaleAdvice(1.0 / ratio) + ")";
}

}  // namespace

std::optional<CertifiedBound> certifiedBoundOf(const Image& img, const std::vector<uint8_t>& valid) {
  const auto boundNames = rgbNames(channels::kIndirectBound), valueNames = rgbNames(channels::kIndirect);
  int b[3], e[3];
  for (int c = 0; c < 3; ++c) {
    b[c] = img.channelIndex(boundNames[c]);
    e[c] = img.channelIndex(valueNames[c]);
    if (b[c] < 0 || e[c] < 0) return std::nullopt;
  }
  CertifiedBound out;
  auto it = img.strings.find(channels::kAttrParams);
  if (it != img.strings.end()) {
    const nlohmann::json p = nlohmann::json::parse(it->second, nullptr, false);
    const nlohmann::json tol = p.is_object()
                                   ? p.value("gather", nlohmann::json::object()).value("tolerance", nlohmann::json())
                                   : nlohmann::json();
    if (tol.is_number()) out.tolerance = tol.get<double>();
  }
  std::vector<double> relative;
  const int nc = img.channelCount();
  for (size_t i = 0; i < valid.size(); ++i) {
    if (!valid[i]) continue;
    double worst = 0.0;
    for (int c = 0; c < 3; ++c) {
      const double bound = img.pixels[i * nc + b[c]], value = img.pixels[i * nc + e[c]];
      out.maxBound = std::max(out.maxBound, bound);
      if (bound > 0.0) worst = std::max(worst, value > 0.0 ? bound / value : INFINITY);
    }
    relative.push_back(worst);
  }
  out.pixels = relative.size();
  if (!relative.empty()) {
    out.maxRelative = *std::max_element(relative.begin(), relative.end());
    out.p50Relative = percentile(relative, 50.0);
    out.p90Relative = percentile(relative, 90.0);
  }
  return out;
}

CompareResult runComparison(const Image& test, const std::string& testPath, const Image& ref,
                            const std::string& refPath, const Image* testNoVis, const CompareOptions& options,
                            const Image* window, const std::string& windowPath) {
  CompareResult r;
  auto t0 = Clock::now();
  const ComparedChannels sets = checkComparable(test, testPath, ref, refPath, options.channels);
  r.set = sets.ref;
  r.testSet = sets.test;
  r.sameness = checkSameInputs(test, r.testSet, ref, r.set);
  if (window) {
    for (const auto& d : checkSameInputs(*window, r.set, ref, r.set).mismatches)
      r.sameness.mismatches.push_back(
          {"window " + d.what, d.test + " (the window reference " + windowPath + ")", d.ref});
  }
  const Image& windowImage = window ? *window : ref;
  r.windowRmax = headerRmax(windowImage, true);
  const double testRmax = headerRmax(test, false);
  if (std::isfinite(r.windowRmax) && std::isfinite(testRmax) && std::fabs(r.windowRmax - testRmax) > 1e-6) {
    char a[64], b[64];
    std::snprintf(a, sizeof a, "r_max %.4g", testRmax);
    std::snprintf(b, sizeof b, "a window of r_max %.4g", r.windowRmax);
    r.sameness.mismatches.push_back({"window", a, b});
  }
  if (options.strict && !r.sameness.mismatches.empty()) {
    std::string lines;
    for (const auto& d : r.sameness.mismatches) lines += "; " + differenceLine(d, testPath, refPath);
    throw MismatchError(testPath + " and " + refPath + " are not of the same inputs (--strict)" + lines);
  }
  for (const auto& d : r.sameness.mismatches) r.warnings.push_back(differenceLine(d, testPath, refPath));
  if (options.maskChannelRequired && !options.maskChannel.empty() && !test.hasChannel(options.maskChannel) &&
      !ref.hasChannel(options.maskChannel))
    throw MismatchError(testPath + " and " + refPath + ": neither has the mask channel '" + options.maskChannel +
                        "' (--mask-channel)");
  r.valid = validityMask(test, ref, options.maskChannel);
  if (std::none_of(r.valid.begin(), r.valid.end(), [](uint8_t v) { return v != 0; }))
    throw NoValidPixelsError(testPath + " and " + refPath + ": no pixel is valid in both (mask channel '" +
                             options.maskChannel + "'), so there is nothing to compare");
  r.scaleFitted = options.fitScale;
  if (options.fitScale) {
    r.scaleFit = fitTestScale(test, r.testSet, ref, r.set, r.valid);
    r.scale = r.scaleFit.k;
  } else {
    r.scale = options.scale;
  }
  // Everything below measures K · test (and K · its without-visibility estimate): one units factor for the image.
  Image scaledTest, scaledNoVis;
  const Image* t = &test;
  if (r.scale != 1.0) {
    r.metricsBeforeScale = computeMetrics(test, r.testSet, ref, r.set, r.valid);
    scaledTest = scaledImage(test, r.scale, options.maskChannel);
    t = &scaledTest;
    if (testNoVis) {
      scaledNoVis = scaledImage(*testNoVis, r.scale, options.maskChannel);
      testNoVis = &scaledNoVis;
    }
  }
  r.metrics = computeMetrics(*t, r.testSet, ref, r.set, r.valid);
  const double energy = r.metrics.sumRef != 0 ? r.metrics.sumTest / r.metrics.sumRef : NAN;
  if (r.scale == 1.0 && !r.scaleFitted && std::isfinite(energy) && energy > 0 &&
      (energy < kEnergyRatioLow || energy > kEnergyRatioHigh))
    r.warnings.push_back(energyWarning(energy, test));
  if (r.scaleFitted) r.warnings.push_back("scale: " + scaleAdvice(r.scale));
  r.orientation = checkOrientation(*t, r.testSet, ref, r.set, options.maskChannel);
  if (!r.orientation.better.empty()) {
    const bool rows = r.orientation.better == "--flip-rows";
    char buf[320];
    std::snprintf(buf, sizeof buf,
                  "orientation: the test mirrored %s matches the reference much better (RMSE %.4g against %.4g as "
                  "compared): %s; compare with %s",
                  rows ? "top-bottom" : "left-right", rows ? r.orientation.rmseFlipRows : r.orientation.rmseFlipCols,
                  r.orientation.rmseAsGiven,
                  rows ? "its rows are probably stored bottom-up (OpenGL's glReadPixels order)"
                       : "its columns are probably stored right to left",
                  r.orientation.better.c_str());
    r.warnings.push_back(buf);
  }
  r.refBound = certifiedBoundOf(ref, r.valid);
  r.testBound = certifiedBoundOf(test, r.valid);
  r.timingsMs["metrics"] = msSince(t0);

  r.flipMode = resolveFlipMode(options.flip, test, ref);
  if (r.flipMode != FlipMode::Off) {
    t0 = Clock::now();
    const bool ldr = r.flipMode == FlipMode::Ldr;
    const auto refRgb = flipInput(ref, r.set, ldr), testRgb = flipInput(*t, r.testSet, ldr);
    if (ldr) {
      r.flipMap = ldrFlipLinear(refRgb, testRgb, ref.width, ref.height, options.pixelsPerDegree);
    } else {
      r.flipExposures = hdrExposureRange(refRgb, ref.width, ref.height, r.valid);
      r.flipMap = hdrFlip(refRgb, testRgb, ref.width, ref.height, options.pixelsPerDegree, r.flipExposures);
    }
    r.flip = flipStats(r.flipMap, r.valid);
    r.hasFlip = true;
    r.timingsMs["flip"] = msSince(t0);
  }

  t0 = Clock::now();
  // The leak measures and the error split follow the compared layer (E_ind, or a light's E_ind) and its twins.
  const std::string refBase = channelSetBase(r.set);
  NoVisSource noVis;
  if (!r.set.rgbTriplet) {
    r.leakUnavailable = "the compared channels are not a colour triplet";
  } else if (!isIndirectLayer(refBase)) {
    r.leakUnavailable = "they are defined on indirect irradiance with and without visibility, and " + refPath + "'s " +
                        (refBase.empty() ? std::string("R,G,B") : refBase) +
                        " has no without-visibility twin (compare E_ind or a light's E_ind: --channels E_ind)";
  } else if (!hasRgb(ref, noVisLayer(refBase))) {
    r.leakUnavailable = refPath + " lacks " + noVisLayer(refBase);
  } else {
    noVis = findTestNoVis(*t, r.testSet, testNoVis, noVisLayer(refBase));
    if (noVis.image && (noVis.image->width != ref.width || noVis.image->height != ref.height))
      throw MismatchError("the without-visibility test image (" + sizeText(*noVis.image) + ") and " + refPath + " (" +
                          sizeText(ref) + ") differ in size");
    const LeakChannels names{namesOf(r.testSet), namesOf(r.set), rgbNames(noVisLayer(refBase)), noVis.names};
    r.leak = computeLeakMeasures(*t, ref, noVis.image, names, r.valid, options.shadowThreshold);
    r.leakChannels = refBase + ", " + noVisLayer(refBase) + " (test: " + OIIO::Strutil::join(r.testSet.names, ",") +
                     (noVis.image ? ", " + OIIO::Strutil::join(noVis.names, ",") : std::string()) + ")";
  }
  if (!r.leak) {
    r.truncationSplitUnavailable = "no leak measures: " + r.leakUnavailable;
  } else if (!noVis.image) {
    r.truncationSplitUnavailable =
        "no estimate of the test without visibility (its " + noVisLayer(refBase) + ", or --test-novis FILE)";
  } else if (!hasRgb(windowImage, windowLayer(refBase)) || !hasRgb(windowImage, windowNoVisLayer(refBase))) {
    r.truncationSplitUnavailable = "no reference over the estimator's window: " + (window ? windowPath : refPath) +
                                   " lacks " + windowLayer(refBase) + " and " + windowNoVisLayer(refBase) +
                                   " (render them with `rsmref reference --window-of TEST.exr` and pass that file "
                                   "with --window)";
  } else {
    const SplitChannels names{namesOf(r.testSet), noVis.names, namesOf(r.set), rgbNames(windowLayer(refBase)),
                              rgbNames(windowNoVisLayer(refBase))};
    r.truncationSplit = computeTruncationSplit(*t, *noVis.image, ref, windowImage, names, r.valid);
  }
  r.timingsMs["leak"] = msSince(t0);

  if (options.maps) {
    t0 = Clock::now();
    const int W = ref.width, H = ref.height;
    r.fields = errorFields(*t, r.testSet, ref, r.set);
    const ErrorFields& f = r.fields;
    std::vector<double> absSigned(f.signedDiff.size());
    for (size_t p = 0; p < absSigned.size(); ++p) absSigned[p] = std::fabs(f.signedDiff[p]);
    const MapRange rs = mapRange(absSigned, r.valid, options.mapRange),
                   ra = mapRange(f.absError, r.valid, options.mapRange),
                   rr = mapRange(f.relError, r.valid, relativeMapRange(options.mapRange));
    r.mapRanges["diff_signed.png"] = rs;
    r.mapRanges["error_abs.png"] = ra;
    r.mapRanges["error_rel.png"] = rr;
    const std::string what = r.set.rgbTriplet ? "lum. " : "";
    const std::string testName = r.scale != 1.0 ? "K test" : "test";
    r.pictures["diff_signed.png"] =
        renderErrorMap(f.signedDiff, W, H, r.valid, MapKind::Diverging,
                       {what + testName + " - ref, red: brighter", -rs.hi, rs.hi, rangeNote(rs), true});
    r.pictures["error_abs.png"] = renderErrorMap(f.absError, W, H, r.valid, MapKind::Magma,
                                                 {what + "|" + testName + " - ref|", 0.0, ra.hi, rangeNote(ra), true});
    r.pictures["error_rel.png"] =
        renderErrorMap(f.relError, W, H, r.valid, MapKind::Magma,
                       {"relative error sqrt(d2/(r2+0.01))", 0.0, rr.hi, rangeNote(rr), true});
    r.errorHistogram = histogram(f.absError, r.valid, 0.0, ra.max, kHistogramBins);
    if (r.hasFlip) {
      std::vector<double> fm(r.flipMap.begin(), r.flipMap.end());
      char note[96];
      std::snprintf(note, sizeof note, "mean %.4f, weighted median %.4f", r.flip.mean, r.flip.weightedMedian);
      r.pictures["flip.png"] = renderErrorMap(fm, W, H, r.valid, MapKind::Magma,
                                              {r.flipMode == FlipMode::Hdr ? "HDR-FLIP" : "LDR-FLIP", 0.0, 1.0, note});
      r.flipHistogram = histogram(fm, r.valid, 0.0, 1.0, kHistogramBins);
    }
    r.displayScale = displayScale(ref, r.set, r.valid);
    char cap[96];
    // The scale (the reference's 99th percentile luminance shown as white) also in the EV steps of the page's slider.
    std::snprintf(cap, sizeof cap, "x%.3g (EV %+.2f), sRGB", r.displayScale, std::log2(r.displayScale));
    char scaleCap[64] = "";
    if (r.scale != 1.0) std::snprintf(scaleCap, sizeof scaleCap, " (K = %.4g)", r.scale);
    r.pictures["test.png"] = toneMapForDisplay(*t, r.testSet, r.displayScale, testName + " " + cap + scaleCap);
    r.pictures["reference.png"] = toneMapForDisplay(ref, r.set, r.displayScale, std::string("reference ") + cap);
    r.timingsMs["maps"] = msSince(t0);
  }
  return r;
}

Image errorFieldsImage(const CompareResult& r, int width, int height) {
  const size_t n = static_cast<size_t>(width) * height;
  if (r.fields.absError.size() != n || r.valid.size() != n)
    throw Error("errorFieldsImage: the comparison has no error fields of " + std::to_string(width) + "x" +
                std::to_string(height) + " pixels (it ran without maps)");
  std::vector<std::string> names = {"error.signed", "error.abs", "error.rel", "valid"};
  if (r.hasFlip) names.push_back("flip");
  Image out(width, height, names);
  const size_t nc = names.size();
  for (size_t p = 0; p < n; ++p) {
    float* px = &out.pixels[p * nc];
    px[0] = static_cast<float>(r.fields.signedDiff[p]);
    px[1] = static_cast<float>(r.fields.absError[p]);
    px[2] = static_cast<float>(r.fields.relError[p]);
    px[3] = r.valid[p] ? 1.0f : 0.0f;
    if (r.hasFlip) px[4] = r.flipMap[p];
  }
  // What the fields are of, so that a script reading the file alone knows (docs/compare.md, "The error maps").
  const nlohmann::json about = {{"test", r.testSet.names},
                                {"reference", r.set.names},
                                {"scale", r.scale},
                                {"weights", r.set.rgbTriplet ? "luminance" : "mean"},
                                {"flip", flipModeName(r.flipMode)}};
  out.strings["rsmref:errorFields"] = about.dump();
  return out;
}

nlohmann::json reportJson(const CompareResult& r, const ReportInputs& in) {
  using nlohmann::json;
  json j;
  j["tool"] = versionString();
  j["commit"] = gitCommit();
  auto imageInfo = [](const std::string& path, const Image& img) {
    json o;
    o["path"] = path;
    o["width"] = img.width;
    o["height"] = img.height;
    o["channels"] = img.channels;
    o["encoding"] = {{"format", img.encoding.format},
                     {"dataType", img.encoding.dataType},
                     {"displayReferred", img.encoding.displayReferred},
                     {"parts", img.encoding.parts},
                     {"transfer", img.encoding.transfer}};
    for (const auto* key : {&channels::kAttrVersion, &channels::kAttrCommand, &channels::kAttrScene}) {
      auto it = img.strings.find(*key);
      if (it != img.strings.end()) o[*key] = it->second;
    }
    auto it = img.strings.find(channels::kAttrParams);
    if (it != img.strings.end()) {
      json p = json::parse(it->second, nullptr, false);
      o["params"] = p.is_discarded() ? json(it->second) : p;
    }
    it = img.strings.find(channels::kAttrStats);
    if (it != img.strings.end()) {
      json p = json::parse(it->second, nullptr, false);
      o["stats"] = p.is_discarded() ? json(it->second) : p;
    }
    return o;
  };
  j["test"] = imageInfo(in.testPath, *in.test);
  j["reference"] = imageInfo(in.refPath, *in.ref);
  if (!in.testNoVisPath.empty()) j["testNoVis"] = in.testNoVisPath;
  const CompareOptions& o = *in.options;
  j["parameters"] = {
      {"channels", r.set.names},
      {"testChannels", r.testSet.names},
      {"channelSpec", o.channels},
      {"maskChannel", o.maskChannel},
      {"shadowThreshold", o.shadowThreshold},
      {"pixelsPerDegree", o.pixelsPerDegree},
      {"flip", flipModeName(r.flipMode)},
      {"flipRequested", flipModeName(o.flip)},
      {"scale", o.fitScale ? json("auto") : json(o.scale)},
      {"mapRange", mapRangeName(o.mapRange)},
      {"relMseEpsilon", kRelMseEpsilon},
      {"ssim",
       {{"window", 2 * kSsimRadius + 1},
        {"sigma", kSsimSigma},
        {"K1", kSsimK1},
        {"K2", kSsimK2},
        {"dynamicRange", "max of the reference's luminance"}}},
      {"pixelScalar", r.set.rgbTriplet ? "luminance 0.2126 R + 0.7152 G + 0.0722 B" : "mean of the channels"}};
  auto metricsJson = [&](const ErrorMetrics& m) {
    json pct = json::object();
    for (size_t i = 0; i < kErrorPercentiles.size(); ++i) {
      char key[16];
      std::snprintf(key, sizeof key, "p%g", kErrorPercentiles[i]);
      pct[key] = num(m.percentiles[i]);
    }
    return json{
        {"validPixels", m.validPixels},
        {"totalPixels", static_cast<int64_t>(r.valid.size())},
        {"mae", num(m.mae)},
        {"mse", num(m.mse)},
        {"rmse", num(m.rmse)},
        {"relMse", num(m.relMse)},
        {"psnr", num(m.psnr)},
        {"psnrPeak", num(m.peak)},
        {"ssim", num(m.ssim)},
        {"ssimDynamicRange", num(m.ssimDynamicRange)},
        {"meanSignedError", num(m.meanSignedError)},
        {"maxAbsError", {{"value", num(m.maxAbsError)}, {"x", m.maxX}, {"y", m.maxY}, {"channel", m.maxChannel}}},
        {"errorPercentiles", pct},
        {"sumTest", num(m.sumTest)},
        {"sumRef", num(m.sumRef)},
        {"energyRatio", num(m.sumRef != 0 ? m.sumTest / m.sumRef : NAN)},
        {"nonFiniteTest", m.nonFiniteTest},
        {"nonFiniteRef", m.nonFiniteRef}};
  };
  j["metrics"] = metricsJson(r.metrics);
  j["scale"] = {{"k", num(r.scale)},
                {"inverse", num(1.0 / r.scale)},
                {"fitted", r.scaleFitted},
                {"how", r.scaleFitted ? "ratio of sums over the valid pixels and compared channels: K = sum(r) / sum(t)"
                                      : "given (--scale)"},
                {"metricsBeforeScale", r.metricsBeforeScale ? metricsJson(*r.metricsBeforeScale) : json(nullptr)}};
  if (r.scaleFitted) {
    j["scale"]["leastSquares"] = num(r.scaleFit.leastSquares);
    const FactorMatch& m = r.scaleFit.nearest;
    j["scale"]["nearestCommonFactor"] = {{"name", m.factor ? m.factor->name : ""},
                                         {"value", m.factor ? m.factor->value : NAN},
                                         {"off", num(m.off)},
                                         {"within", m.within()},
                                         {"tolerance", kCommonFactorTolerance},
                                         {"cause", m.factor && m.within() ? m.factor->cause : ""}};
    j["scale"]["advice"] = scaleAdvice(r.scale);
  }
  j["sameness"] = samenessJson(r.sameness, in.testPath, in.refPath);
  j["warnings"] = r.warnings;
  j["orientation"] = {{"rmseAsCompared", num(r.orientation.rmseAsGiven)},
                      {"rmseFlipRows", num(r.orientation.rmseFlipRows)},
                      {"rmseFlipCols", num(r.orientation.rmseFlipCols)},
                      {"flipRows", o.flipRows},
                      {"flipCols", o.flipCols},
                      {"suggestion", r.orientation.better}};
  if (r.hasFlip) {
    j["flip"] = {{"mode", flipModeName(r.flipMode)},
                 {"mean", num(r.flip.mean)},
                 {"weightedMedian", num(r.flip.weightedMedian)},
                 {"weightedQuartile1", num(r.flip.weightedQuartile1)},
                 {"weightedQuartile3", num(r.flip.weightedQuartile3)},
                 {"min", num(r.flip.min)},
                 {"max", num(r.flip.max)},
                 {"pixelsPerDegree", o.pixelsPerDegree}};
    if (r.flipMode == FlipMode::Hdr)
      j["flip"]["exposures"] = {{"start", num(r.flipExposures.start)},
                                {"stop", num(r.flipExposures.stop)},
                                {"count", r.flipExposures.count},
                                {"toneMapper", "ACES (Narkowicz fit)"}};
  }
  if (r.leak) {
    const LeakMeasures& l = *r.leak;
    json lj = {{"threshold", l.threshold},
               {"shadowPixels", l.shadowPixels},
               {"litPixels", l.litPixels},
               {"leakEnergy", num(l.leakEnergy)},
               {"leakFractionOfTest", num(l.leakFractionOfTest)},
               {"leakFractionOfDarkening", num(l.leakFractionOfDarkening)},
               {"overOcclusionEnergy", num(l.overOcclusionEnergy)},
               {"overOcclusionFraction", num(l.overOcclusionFraction)},
               {"hasTestNoVis", l.hasTestNoVis}};
    if (l.hasTestNoVis) {
      lj["shadowRecovery"] = num(l.shadowRecovery);
      lj["split"] = {
          {"rmseTotal", num(l.rmseTotal)},           {"rmseSampling", num(l.rmseSampling)},
          {"rmseVisibility", num(l.rmseVisibility)}, {"meanTotal", num(l.meanTotal)},
          {"meanSampling", num(l.meanSampling)},     {"meanVisibility", num(l.meanVisibility)},
          {"crossTerm", num(l.crossTerm)},           {"decompositionResidual", num(l.decompositionResidual)}};
    }
    lj["channels"] = r.leakChannels;
    j["leak"] = lj;
  } else {
    j["leak"] = {{"unavailable", r.leakUnavailable}};
  }
  if (r.truncationSplit) {
    const TruncationSplit& t = *r.truncationSplit;
    auto part = [&](const SplitPart& p) {
      return json{{"sum", num(p.sum)},
                  {"mean", num(p.mean)},
                  {"rmse", num(p.rmse)},
                  {"fractionOfReference", num(t.sumRef != 0 ? p.sum / t.sumRef : NAN)}};
    };
    j["errorSplit"] = {{"total", part(t.total)},
                       {"truncation", part(t.truncation)},
                       {"sampling", part(t.sampling)},
                       {"visibility", part(t.visibility)},
                       {"sumRef", num(t.sumRef)},
                       {"crossTerms", num(t.crossTerms)},
                       {"residual", num(t.residual)},
                       {"values", t.count},
                       {"windowRmax", num(r.windowRmax)},
                       {"window", in.windowPath.empty() ? in.refPath : in.windowPath},
                       {"definition",
                        "total = t - r, truncation = w - r, sampling = t_novis - w_novis, visibility = (t - t_novis) - "
                        "(w - w_novis); sums and means add up, mse(total) = sum of rmse^2 + crossTerms"}};
  } else {
    j["errorSplit"] = {{"unavailable", r.truncationSplitUnavailable}};
  }
  if (!r.pictures.empty()) {
    j["maps"] = json::object();
    const int mag = mapMagnification(in.ref->width, in.ref->height);
    for (const auto& [name, img] : r.pictures) {
      j["maps"][name] = {{"width", img.width}, {"height", img.height}, {"magnification", mag}};
      auto range = r.mapRanges.find(name);
      if (range != r.mapRanges.end()) j["maps"][name]["range"] = mapRangeJson(range->second);
    }
    j["displayScale"] = r.displayScale;
    auto histogramJson = [](const Histogram& h) { return json{{"lo", h.lo}, {"hi", h.hi}, {"counts", h.counts}}; };
    j["histograms"] = {{"absError", histogramJson(r.errorHistogram)}};
    if (r.hasFlip) j["histograms"]["flip"] = histogramJson(r.flipHistogram);
  }
  auto boundJson = [&](const CertifiedBound& b) {
    return json{{"tolerance", num(b.tolerance)},
                {"maxBound", num(b.maxBound)},
                {"maxRelative", num(b.maxRelative)},
                {"p50Relative", num(b.p50Relative)},
                {"p90Relative", num(b.p90Relative)},
                {"pixels", b.pixels},
                {"definition",
                 "E_ind_bound / E_ind per pixel (its worst channel): a proven bound of that input's own error against "
                 "the exact sum (rsmref reference --tolerance)"}};
  };
  if (r.refBound || r.testBound) {
    j["certifiedBound"] = json::object();
    if (r.refBound) j["certifiedBound"]["reference"] = boundJson(*r.refBound);
    if (r.testBound) j["certifiedBound"]["test"] = boundJson(*r.testBound);
  }
  j["timingMs"] = r.timingsMs;
  return j;
}

std::string summaryText(const CompareResult& r) {
  const ErrorMetrics& m = r.metrics;
  std::ostringstream s;
  char buf[160];
  auto line = [&](const char* k, double v) {
    std::snprintf(buf, sizeof buf, "  %-26s %14.6g\n", k, v);
    s << buf;
  };
  s << "channels " << OIIO::Strutil::join(r.set.names, ",");
  if (r.testSet.names != r.set.names) s << " (test: " << OIIO::Strutil::join(r.testSet.names, ",") << ")";
  s << ", " << m.validPixels << " valid pixels of " << r.valid.size() << "\n";
  if (r.scale != 1.0 || r.scaleFitted) {
    std::snprintf(buf, sizeof buf, "  %-26s %14.6g  (%s; numbers below are of K * test)\n", "scale K", r.scale,
                  r.scaleFitted ? "ratio of sums" : "--scale");
    s << buf;
    line("1/K", 1.0 / r.scale);
    if (r.scaleFitted) line("K least squares", r.scaleFit.leastSquares);
    if (r.metricsBeforeScale) {
      line("RMSE before scaling", r.metricsBeforeScale->rmse);
      line("relMSE before scaling", r.metricsBeforeScale->relMse);
    }
  }
  if (m.nonFiniteTest || m.nonFiniteRef)
    s << "  warning: " << m.nonFiniteTest << " non-finite test values, " << m.nonFiniteRef
      << " non-finite reference values among the compared ones\n";
  for (const auto& w : r.warnings) s << "  warning: " << w << "\n";
  for (const auto& n : r.sameness.notes) s << "  note: " << n << "\n";
  line("MAE", m.mae);
  line("RMSE", m.rmse);
  line("relMSE", m.relMse);
  line("PSNR (dB)", m.psnr);
  line("SSIM", m.ssim);
  std::snprintf(buf, sizeof buf, "  %-26s %14.6g  at (%d, %d) %s\n", "max |error|", m.maxAbsError, m.maxX, m.maxY,
                m.maxChannel.c_str());
  s << buf;
  line("p99 error", m.percentiles[3]);
  line("energy test/ref", m.sumRef != 0 ? m.sumTest / m.sumRef : NAN);
  if (r.hasFlip) {
    line(r.flipMode == FlipMode::Ldr ? "LDR-FLIP mean" : "HDR-FLIP mean", r.flip.mean);
    line("FLIP weighted median", r.flip.weightedMedian);
  }
  if (r.leak) {
    line("leak (of darkening)", r.leak->leakFractionOfDarkening);
    line("over-occlusion (of lit)", r.leak->overOcclusionFraction);
    if (r.leak->hasTestNoVis) {
      line("shadow recovery", r.leak->shadowRecovery);
      line("RMSE sampling", r.leak->rmseSampling);
      line("RMSE visibility", r.leak->rmseVisibility);
    }
  } else {
    s << "  leak measures: unavailable: " << r.leakUnavailable << "\n";
  }
  if (r.truncationSplit) {
    const TruncationSplit& t = *r.truncationSplit;
    s << "  error split (share of the reference's energy; parts add to the total):\n";
    for (const auto& [name, p] : {std::pair<const char*, const SplitPart*>{"total", &t.total},
                                  {"truncation", &t.truncation},
                                  {"sampling", &t.sampling},
                                  {"visibility", &t.visibility}}) {
      std::snprintf(buf, sizeof buf, "    %-24s %+14.4f  RMSE %.6g\n", name, t.sumRef != 0 ? p->sum / t.sumRef : NAN,
                    p->rmse);
      s << buf;
    }
  } else {
    s << "  error split: unavailable: " << r.truncationSplitUnavailable << "\n";
  }
  for (const auto& [who, b] :
       {std::pair<const char*, const std::optional<CertifiedBound>*>{"reference", &r.refBound}, {"test", &r.testBound}})
    if (*b) {
      char text[320];
      std::snprintf(text, sizeof text,
                    "  %s is certified (tolerance %g): its own error <= E_ind_bound, bound / value max %.4g, p50 "
                    "%.4g, p90 %.4g\n",
                    who, (*b)->tolerance, (*b)->maxRelative, (*b)->p50Relative, (*b)->p90Relative);
      s << text;
    }
  return s.str();
}

}  // namespace rsmref::analysis
