#pragma once
// Light-leak measures for indirect light: where the test puts light that the reference's visibility removes,
// where it removes light that the reference keeps, and how much of the true visibility darkening it
// reproduces. They read the reference's E_ind (with visibility) and E_ind_novis (without) RGB channels and the
// test's E_ind (and, for recovery and the error split, a without-visibility estimate of the test).
// docs/compare.md defines every quantity; sums run over valid pixels and the three channels, in row-major
// order with double accumulators.
#include <array>
#include <cstdint>
#include <string>
#include <optional>
#include <vector>

#include "common/core/image.h"

namespace rsmref::analysis {

// Default threshold on the reference's indirect visibility ratio V_ind = Y(E_ind) / Y(E_ind_novis).
inline constexpr double kDefaultShadowThreshold = 0.5;

struct LeakMeasures {
  double threshold = kDefaultShadowThreshold;
  int64_t shadowPixels = 0;  // valid pixels with Y(r_novis) > 0 and V_ind < threshold ("in indirect shadow")
  int64_t litPixels = 0;     // the other valid pixels
  // leak = Σ_shadow Σ_c max(0, t_c − r_c): energy the test adds where the reference is in indirect shadow.
  double leakEnergy = 0;
  double leakFractionOfTest = 0;       // leak / Σ_shadow Σ_c t_c (0 when the denominator is 0)
  double leakFractionOfDarkening = 0;  // leak / Σ_shadow Σ_c (r_novis,c − r_c): 1 = the shadow is fully lit
  // overOcclusion = Σ_lit Σ_c max(0, r_c − t_c): energy the test removes where the reference is lit.
  double overOcclusionEnergy = 0;
  double overOcclusionFraction = 0;  // overOcclusion / Σ_lit Σ_c r_c
  // With a without-visibility estimate of the test:
  bool hasTestNoVis = false;
  // shadowRecovery = Σ (t_novis − t) / Σ (r_novis − r) over valid pixels and channels (NaN when the reference
  // has no darkening): 1 = the test darkens exactly as much as the reference, 0 = not at all.
  double shadowRecovery = 0;
  // Error split, per pixel and channel: total = t − r, sampling = t_novis − r_novis,
  // visibility = total − sampling = (t − t_novis) − (r − r_novis).
  double rmseTotal = 0, rmseSampling = 0, rmseVisibility = 0;
  double meanTotal = 0, meanSampling = 0, meanVisibility = 0;
  // MSE_total = MSE_sampling + MSE_visibility + 2 · cross, cross = mean(sampling · visibility).
  double crossTerm = 0;
  // max over pixels and channels of |total − (sampling + visibility)| with each term evaluated separately in
  // double: the split is exact up to rounding.
  double decompositionResidual = 0;
};

// The colour triplets the measures read (red, green, blue names): the test's compared channels, the reference's
// with and without visibility, and the test's without visibility (in testNoVis' image; empty names: none).
using RgbNames = std::array<std::string, 3>;
struct LeakChannels {
  RgbNames test, ref, refNoVis, testNoVis;
};

// The measures over the given channels: test's `test` triplet against ref's `ref` and `refNoVis`; testNoVis (may
// be the test itself, or nullptr) holds the `testNoVis` triplet. Throws Error naming a missing channel.
LeakMeasures computeLeakMeasures(const Image& test, const Image& ref, const Image* testNoVis, const LeakChannels& names,
                                 const std::vector<uint8_t>& valid, double threshold = kDefaultShadowThreshold);

// The same over E_ind: test: image with E_ind; ref: image with E_ind and E_ind_novis; testNoVis: an image whose
// E_ind_novis (if it has one) or else E_ind is the test's estimate without visibility, or nullptr.
LeakMeasures computeLeakMeasures(const Image& test, const Image& ref, const Image* testNoVis,
                                 const std::vector<uint8_t>& valid, double threshold = kDefaultShadowThreshold);

}  // namespace rsmref::analysis
