#pragma once
// The error of an estimate split into where it comes from, with the estimator's window (docs/compare.md, "Error
// split with truncation"). With t, t_nv the test with and without visibility, r the full reference (every pixel
// light), and w, w_nv the reference gathered over the estimator's window only (`rsmref reference --window-of`:
// the pixel lights within r_max of the shading point's RSM projection, estimatorWindowContains), per pixel and
// channel:
//
//   total       = t − r
//   truncation  = w − r                           light the window cannot reach (≤ 0)
//   sampling    = t_nv − w_nv                     the estimator's error on what it can reach, visibility aside
//   visibility  = total − truncation − sampling   = (t − t_nv) − (w − w_nv): its visibility approximation's error
//
// The three add up to the total pixel by pixel, so their sums (the energy each moves) and means add exactly;
// their MSEs add with the cross terms (mseTotal = Σ mse + 2 Σ cross).
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "common/analysis/leak.h"
#include "common/core/image.h"

namespace rsmref::analysis {

struct SplitPart {
  double sum = 0;   // Σ over valid pixels and channels (energy; adds up)
  double mean = 0;  // sum / N (adds up)
  double rmse = 0;  // √(Σ part² / N)
};

struct TruncationSplit {
  SplitPart total, truncation, sampling, visibility;
  double sumRef = 0;  // Σ r, for the parts as fractions of the reference's energy
  // MSE cross terms: mean of 2 · a · b over the pairs (truncation·sampling, truncation·visibility,
  // sampling·visibility); mse(total) = Σ rmse² + crossTerms.
  double crossTerms = 0;
  // max |total − (truncation + sampling + visibility)| with each evaluated separately (0 up to rounding).
  double residual = 0;
  int64_t count = 0;  // N = valid pixels × 3
};

// The inputs' channel triplets: test, testNoVis (in testNoVis' image), ref (full), window and windowNoVis (in
// the window's image, which may be ref). Throws Error naming a missing channel or a size that differs.
struct SplitChannels {
  RgbNames test, testNoVis, ref, window, windowNoVis;
};
TruncationSplit computeTruncationSplit(const Image& test, const Image& testNoVis, const Image& ref, const Image& window,
                                       const SplitChannels& names, const std::vector<uint8_t>& valid);

}  // namespace rsmref::analysis
