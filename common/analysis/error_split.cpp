#include "common/analysis/error_split.h"

#include <algorithm>
#include <cmath>

#include "common/core/error.h"

namespace rsmref::analysis {

namespace {

std::array<int, 3> indicesOf(const Image& img, const RgbNames& names) {
  return {img.requireChannel(names[0]), img.requireChannel(names[1]), img.requireChannel(names[2])};
}

void finish(SplitPart& p, double squares, double n) {
  p.mean = p.sum / n;
  p.rmse = std::sqrt(squares / n);
}

}  // namespace

TruncationSplit computeTruncationSplit(const Image& test, const Image& testNoVis, const Image& ref, const Image& window,
                                       const SplitChannels& names, const std::vector<uint8_t>& valid) {
  for (const Image* img : {&test, &testNoVis, &window})
    if (img->width != ref.width || img->height != ref.height) throw Error("error split: the images differ in size");
  const auto ti = indicesOf(test, names.test), tni = indicesOf(testNoVis, names.testNoVis);
  const auto ri = indicesOf(ref, names.ref), wi = indicesOf(window, names.window),
             wni = indicesOf(window, names.windowNoVis);
  const size_t nt = test.channels.size(), ntn = testNoVis.channels.size(), nr = ref.channels.size(),
               nw = window.channels.size();
  TruncationSplit s;
  double sqTotal = 0, sqTrunc = 0, sqSampling = 0, sqVis = 0, cross = 0;
  const size_t n = static_cast<size_t>(ref.width) * ref.height;
  for (size_t p = 0; p < n; ++p) {
    if (!valid[p]) continue;
    for (int c = 0; c < 3; ++c) {
      const double t = test.pixels[p * nt + ti[c]], tn = testNoVis.pixels[p * ntn + tni[c]];
      const double r = ref.pixels[p * nr + ri[c]];
      const double w = window.pixels[p * nw + wi[c]], wn = window.pixels[p * nw + wni[c]];
      const double total = t - r, truncation = w - r, sampling = tn - wn, visibility = (t - tn) - (w - wn);
      s.total.sum += total;
      s.truncation.sum += truncation;
      s.sampling.sum += sampling;
      s.visibility.sum += visibility;
      s.sumRef += r;
      sqTotal += total * total;
      sqTrunc += truncation * truncation;
      sqSampling += sampling * sampling;
      sqVis += visibility * visibility;
      cross += 2.0 * (truncation * sampling + truncation * visibility + sampling * visibility);
      s.residual = std::max(s.residual, std::fabs(total - (truncation + sampling + visibility)));
      ++s.count;
    }
  }
  if (s.count == 0) return s;
  const double k = static_cast<double>(s.count);
  finish(s.total, sqTotal, k);
  finish(s.truncation, sqTrunc, k);
  finish(s.sampling, sqSampling, k);
  finish(s.visibility, sqVis, k);
  s.crossTerms = cross / k;
  return s;
}

}  // namespace rsmref::analysis
