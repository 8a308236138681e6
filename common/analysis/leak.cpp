#include "common/analysis/leak.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/analysis/metrics.h"
#include "common/core/channels.h"
#include "common/core/error.h"

namespace rsmref::analysis {

namespace {
std::array<int, 3> rgbIndices(const Image& img, const RgbNames& names) {
  return {img.requireChannel(names[0]), img.requireChannel(names[1]), img.requireChannel(names[2])};
}
}  // namespace

LeakMeasures computeLeakMeasures(const Image& test, const Image& ref, const Image* testNoVis,
                                 const std::vector<uint8_t>& valid, double threshold) {
  LeakChannels names{channels::rgb(channels::kIndirect),
                     channels::rgb(channels::kIndirect),
                     channels::rgb(channels::kIndirectNoVis),
                     {}};
  if (testNoVis) {
    const bool hasNoVis = testNoVis->hasChannel(channels::rgb(channels::kIndirectNoVis)[0]);
    names.testNoVis = channels::rgb(hasNoVis ? channels::kIndirectNoVis : channels::kIndirect);
  }
  return computeLeakMeasures(test, ref, testNoVis, names, valid, threshold);
}

LeakMeasures computeLeakMeasures(const Image& test, const Image& ref, const Image* testNoVis, const LeakChannels& names,
                                 const std::vector<uint8_t>& valid, double threshold) {
  LeakMeasures m;
  m.threshold = threshold;
  if (test.width != ref.width || test.height != ref.height) throw Error("images differ in size");
  const auto ti = rgbIndices(test, names.test);
  const auto ri = rgbIndices(ref, names.ref);
  const auto rni = rgbIndices(ref, names.refNoVis);
  std::array<int, 3> tni{};
  if (testNoVis) {
    if (testNoVis->width != ref.width || testNoVis->height != ref.height)
      throw Error("without-visibility test image differs in size");
    tni = rgbIndices(*testNoVis, names.testNoVis);
    m.hasTestNoVis = true;
  }
  const size_t n = static_cast<size_t>(ref.width) * ref.height;
  const size_t ntc = test.channels.size(), nrc = ref.channels.size();
  const size_t nnc = testNoVis ? testNoVis->channels.size() : 0;
  const double w[3] = {kLumR, kLumG, kLumB};
  double shadowTest = 0, shadowDarkening = 0, litRef = 0;
  double recNum = 0, recDen = 0;
  double sqT = 0, sqS = 0, sqV = 0, sumT = 0, sumS = 0, sumV = 0, cross = 0;
  int64_t count = 0;
  for (size_t p = 0; p < n; ++p) {
    if (!valid[p]) continue;
    double t[3], r[3], rn[3], yr = 0, yrn = 0;
    for (int c = 0; c < 3; ++c) {
      t[c] = test.pixels[p * ntc + ti[c]];
      r[c] = ref.pixels[p * nrc + ri[c]];
      rn[c] = ref.pixels[p * nrc + rni[c]];
      yr += w[c] * r[c];
      yrn += w[c] * rn[c];
    }
    const bool shadow = yrn > 0 && yr / yrn < threshold;
    if (shadow) {
      ++m.shadowPixels;
      for (int c = 0; c < 3; ++c) {
        m.leakEnergy += std::max(0.0, t[c] - r[c]);
        shadowTest += t[c];
        shadowDarkening += rn[c] - r[c];
      }
    } else {
      ++m.litPixels;
      for (int c = 0; c < 3; ++c) {
        m.overOcclusionEnergy += std::max(0.0, r[c] - t[c]);
        litRef += r[c];
      }
    }
    if (testNoVis) {
      for (int c = 0; c < 3; ++c) {
        const double tn = testNoVis->pixels[p * nnc + tni[c]];
        recNum += tn - t[c];
        recDen += rn[c] - r[c];
        const double total = t[c] - r[c], sampling = tn - rn[c], visibility = (t[c] - tn) - (r[c] - rn[c]);
        sqT += total * total;
        sqS += sampling * sampling;
        sqV += visibility * visibility;
        sumT += total;
        sumS += sampling;
        sumV += visibility;
        cross += sampling * visibility;
        m.decompositionResidual = std::max(m.decompositionResidual, std::fabs(total - (sampling + visibility)));
        ++count;
      }
    }
  }
  m.leakFractionOfTest = shadowTest > 0 ? m.leakEnergy / shadowTest : 0.0;
  m.leakFractionOfDarkening = shadowDarkening > 0 ? m.leakEnergy / shadowDarkening : 0.0;
  m.overOcclusionFraction = litRef > 0 ? m.overOcclusionEnergy / litRef : 0.0;
  if (testNoVis && count > 0) {
    const double k = static_cast<double>(count);
    m.shadowRecovery = recDen != 0 ? recNum / recDen : std::numeric_limits<double>::quiet_NaN();
    m.rmseTotal = std::sqrt(sqT / k);
    m.rmseSampling = std::sqrt(sqS / k);
    m.rmseVisibility = std::sqrt(sqV / k);
    m.meanTotal = sumT / k;
    m.meanSampling = sumS / k;
    m.meanVisibility = sumV / k;
    m.crossTerm = cross / k;
  }
  return m;
}

}  // namespace rsmref::analysis
