#pragma once
// FLIP, the perceptual difference evaluator for alternating images, implemented from
//   [A20] P. Andersson, J. Nilsson, T. Akenine-Möller, M. Oskarsson, K. Åström, M. D. Fairchild,
//         "FLIP: A Difference Evaluator for Alternating Images", HPG 2020 (LDR-FLIP), and
//   [A21] P. Andersson, J. Nilsson, P. Shirley, T. Akenine-Möller, "Visualizing Errors in Rendered High Dynamic
//         Range Images", EG 2021 / "Visualizing and Communicating Errors in Rendered Images", Ray Tracing Gems II,
//         ch. 19 (HDR-FLIP),
// with the constants of the authors' reference implementation (github.com/NVlabs/flip, python/flip_api.py,
// BSD-3-Clause), each cited where it is used in flip.cpp. docs/compare.md lists them.
//
// Pipeline (LDR): sRGB → linear RGB → YCxCz; per-channel CSF filter (a sum of Gaussians, [A20] colour
// pipeline); back to linear RGB, clamped to [0,1]; L*a*b* with the Hunt adjustment; HyAB distance raised to
// q_c = 0.7 and remapped with p_c = 0.4, p_t = 0.95 against c_max = HyAB(green, blue)^q_c.
// Features: edges and points of the normalised luminance with Gaussian first/second derivative filters
// (σ = ½ · 0.082° · ppd), ΔE_f = (max(|‖e_r‖ − ‖e_t‖|, |‖p_r‖ − ‖p_t‖|) / √2)^q_f, q_f = 0.5
// ([A20] feature pipeline).
// Final ΔE = ΔE_c^(1 − ΔE_f). Borders: replicate (clamp to edge), as the reference implementation.
// HDR: ACES-fit tone mapping at exposures from start to stop ([A21]), LDR-FLIP at each, per-pixel max.
#include <cstdint>
#include <vector>

namespace rsmref::analysis {

// Pixels per degree of visual angle for a 0.7 m wide 3840-pixel monitor seen from 0.7 m (the reference
// implementation's default): 0.7 · 3840 / 0.7 · π / 180 ≈ 67.02.
double defaultPixelsPerDegree();

// The pixels-per-degree range FLIP accepts: its filters' radii grow linearly with ppd (3 √(b_max / 2π²) ppd =
// 0.135 ppd pixels for the CSF), so 1000 ppd, a display far finer than the eye resolves (about 60 ppd), is
// already a 271-tap kernel; beyond it the work grows without meaning, and past 1.6e10 the radius overflows.
inline constexpr double kMaxPixelsPerDegree = 1000.0;
// Throws Error("--ppd ...") unless 0 < ppd <= kMaxPixelsPerDegree (NaN refused).
void requireValidPixelsPerDegree(double ppd);

struct FlipExposures {
  double start = 0, stop = 0;
  int count = 1;
};

struct FlipStats {
  double mean = 0, weightedMedian = 0, weightedQuartile1 = 0, weightedQuartile3 = 0, min = 0, max = 0;
};

// LDR-FLIP of two sRGB-encoded images (interleaved RGB, values in [0, 1], row-major, width × height).
// Returns the per-pixel error in [0, 1].
std::vector<float> ldrFlip(const std::vector<float>& referenceSrgb, const std::vector<float>& testSrgb, int width,
                           int height, double pixelsPerDegree);

// LDR-FLIP core on linear-RGB inputs in [0, 1] (HDR-FLIP's tone-mapped images are linear).
std::vector<float> ldrFlipLinear(const std::vector<float>& referenceLinear, const std::vector<float>& testLinear,
                                 int width, int height, double pixelsPerDegree);

// The reference implementation's ACES fit with its pre-exposure factor 0.6 folded in (flip_api.py `tone_map`):
// T(x) = clamp((k0 x² + k1 x) / (k3 x² + k4 x + k5), 0, 1), x = 2^exposure · max(v, 0).
double acesToneMap(double value, double exposure);

// Exposure range from the reference's luminance over the valid pixels (flip_api.py
// `compute_exposure_params`, t = 0.85 at both ends):
// start = log2(x_0.85 / Y_max), stop = log2(x_0.85 / Y_median), count = max(2, ⌈stop − start⌉) (1 when
// start = stop). A zero median (more than half of the valid pixels black) uses the median of the positive
// luminances instead, where the reference implementation would divide by zero; an all-black reference gives
// start = stop = 0.
FlipExposures hdrExposureRange(const std::vector<float>& referenceLinear, int width, int height,
                               const std::vector<uint8_t>& valid);

// HDR-FLIP of two linear images (interleaved RGB): the per-pixel maximum of LDR-FLIP over the exposures.
std::vector<float> hdrFlip(const std::vector<float>& referenceLinear, const std::vector<float>& testLinear, int width,
                           int height, double pixelsPerDegree, const FlipExposures& exposures);

// The FLIP tool's weighted percentile (python/flip.py `weighted_percentile`): with values sorted ascending and
// S their cumulative sums, i = the first index with S_i ≥ q/100 · ΣV, the result is ½ (v_i + v_{i+1})
// (v_i alone at the last index). It weights each error by itself, the "weighted histogram" of [A21].
double flipWeightedPercentile(std::vector<double> values, double q);

// Mean, weighted median and quartiles, min and max of a FLIP map over the valid pixels.
FlipStats flipStats(const std::vector<float>& map, const std::vector<uint8_t>& valid);

}  // namespace rsmref::analysis
