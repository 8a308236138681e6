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

std::string joinNames(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ",") + n;
  return s;
}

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

double fitTestScale(const Image& test, const ChannelSet& testSet, const Image& ref, const ChannelSet& refSet,
                    const std::vector<uint8_t>& valid) {
  std::vector<int> ti, ri;
  for (size_t c = 0; c < refSet.names.size(); ++c) {
    ti.push_back(test.requireChannel(testSet.names[c]));
    ri.push_back(ref.requireChannel(refSet.names[c]));
  }
  const size_t n = static_cast<size_t>(ref.width) * ref.height, ntc = test.channels.size(), nrc = ref.channels.size();
  double tr = 0, tt = 0;
  for (size_t p = 0; p < n; ++p) {
    if (!valid[p]) continue;
    for (size_t c = 0; c < ti.size(); ++c) {
      const double t = test.pixels[p * ntc + ti[c]], r = ref.pixels[p * nrc + ri[c]];
      if (!std::isfinite(t) || !std::isfinite(r)) continue;
      tr += t * r;
      tt += t * t;
    }
  }
  if (!(tt > 0)) throw Error("--scale auto: the test is 0 over the valid pixels, so no scale fits");
  const double k = tr / tt;
  if (!std::isfinite(k) || !(k > 0)) {
    char buf[160];
    std::snprintf(buf, sizeof buf,
                  "--scale auto: the least-squares scale is %g, not positive (the test and the "
                  "reference are not alike up to a scale)",
                  k);
    throw Error(buf);
  }
  return k;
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
      throw MismatchError(testPath + "'s channels " + joinNames(sets.test.names) + " and " + refPath + "'s channels " +
                          joinNames(sets.ref.names) +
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

CompareResult runComparison(const Image& test, const std::string& testPath, const Image& ref,
                            const std::string& refPath, const Image* testNoVis, const CompareOptions& options) {
  CompareResult r;
  auto t0 = Clock::now();
  const ComparedChannels sets = checkComparable(test, testPath, ref, refPath, options.channels);
  r.set = sets.ref;
  r.testSet = sets.test;
  if (options.maskChannelRequired && !options.maskChannel.empty() && !test.hasChannel(options.maskChannel) &&
      !ref.hasChannel(options.maskChannel))
    throw MismatchError(testPath + " and " + refPath + ": neither has the mask channel '" + options.maskChannel +
                        "' (--mask-channel)");
  r.valid = validityMask(test, ref, options.maskChannel);
  if (std::none_of(r.valid.begin(), r.valid.end(), [](uint8_t v) { return v != 0; }))
    throw NoValidPixelsError(testPath + " and " + refPath + ": no pixel is valid in both (mask channel '" +
                             options.maskChannel + "'), so there is nothing to compare");
  r.scaleFitted = options.fitScale;
  r.scale = options.fitScale ? fitTestScale(test, r.testSet, ref, r.set, r.valid) : options.scale;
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
  if (!hasRgb(ref, channels::kIndirect) || !hasRgb(ref, channels::kIndirectNoVis)) {
    r.leakUnavailable = refPath + " lacks E_ind or E_ind_novis";
  } else if (!hasRgb(*t, channels::kIndirect)) {
    r.leakUnavailable = testPath + " lacks E_ind";
  } else {
    const Image* noVis = testNoVis;
    if (!noVis && hasRgb(*t, channels::kIndirectNoVis)) noVis = t;
    if (noVis && !hasRgb(*noVis, channels::kIndirectNoVis) && !hasRgb(*noVis, channels::kIndirect))
      throw MismatchError("the without-visibility test image has neither E_ind_novis nor E_ind");
    if (noVis && (noVis->width != ref.width || noVis->height != ref.height))
      throw MismatchError("the without-visibility test image (" + sizeText(*noVis) + ") and " + refPath + " (" +
                          sizeText(ref) + ") differ in size");
    r.leak = computeLeakMeasures(*t, ref, noVis, r.valid, options.shadowThreshold);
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
    std::snprintf(cap, sizeof cap, "x %.3g, sRGB", r.displayScale);
    char scaleCap[64] = "";
    if (r.scale != 1.0) std::snprintf(scaleCap, sizeof scaleCap, " (K = %.4g)", r.scale);
    r.pictures["test.png"] = toneMapForDisplay(*t, r.testSet, r.displayScale, testName + " " + cap + scaleCap);
    r.pictures["reference.png"] = toneMapForDisplay(ref, r.set, r.displayScale, std::string("reference ") + cap);
    r.timingsMs["maps"] = msSince(t0);
  }
  return r;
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
  j["scale"] = {
      {"k", num(r.scale)},
      {"fitted", r.scaleFitted},
      {"how", r.scaleFitted ? "least squares over the valid pixels and compared channels: K = sum(t r) / sum(t^2)"
                            : "given (--scale)"},
      {"metricsBeforeScale", r.metricsBeforeScale ? metricsJson(*r.metricsBeforeScale) : json(nullptr)}};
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
    j["leak"] = lj;
  } else {
    j["leak"] = {{"unavailable", r.leakUnavailable}};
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
  s << "channels " << joinNames(r.set.names);
  if (r.testSet.names != r.set.names) s << " (test: " << joinNames(r.testSet.names) << ")";
  s << ", " << m.validPixels << " valid pixels of " << r.valid.size() << "\n";
  if (r.scale != 1.0 || r.scaleFitted) {
    std::snprintf(buf, sizeof buf, "  %-26s %14.6g  (%s; numbers below are of K * test)\n", "scale K", r.scale,
                  r.scaleFitted ? "least squares" : "--scale");
    s << buf;
    if (r.metricsBeforeScale) {
      line("RMSE before scaling", r.metricsBeforeScale->rmse);
      line("relMSE before scaling", r.metricsBeforeScale->relMse);
    }
  }
  if (m.nonFiniteTest || m.nonFiniteRef)
    s << "  warning: " << m.nonFiniteTest << " non-finite test values, " << m.nonFiniteRef
      << " non-finite reference values among the compared ones\n";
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
    s << "  leak measures: " << r.leakUnavailable << "\n";
  }
  return s.str();
}

}  // namespace rsmref::analysis
