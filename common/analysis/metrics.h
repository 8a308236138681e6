#pragma once
// Per-pixel error metrics between a test image and a reference image over a chosen channel set and the valid
// pixels only. Every reduction runs in a fixed order with double accumulators, so results do not depend on the
// thread count. docs/compare.md gives each formula; the constants below are the ones stated there.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "common/core/image.h"

namespace rsmref::analysis {

// Rec. 709 / sRGB luminance weights (the Y row of the linear sRGB → XYZ matrix, D65).
inline constexpr double kLumR = 0.2126, kLumG = 0.7152, kLumB = 0.0722;
// Relative MSE: mean of (t − r)² / (r² + ε) with ε = 0.01 (as pbrt-v4's `imgtool diff --metric MRSE`).
inline constexpr double kRelMseEpsilon = 0.01;
// SSIM constants (Wang et al. 2004, "Image Quality Assessment: From Error Visibility to Structural Similarity").
inline constexpr int kSsimRadius = 5;      // 11 × 11 window
inline constexpr double kSsimSigma = 1.5;  // circular-symmetric Gaussian weights
inline constexpr double kSsimK1 = 0.01, kSsimK2 = 0.03;
// The error percentiles reported (of the per-pixel error e, see PixelError).
inline constexpr std::array<double, 5> kErrorPercentiles = {50.0, 90.0, 95.0, 99.0, 99.9};

// The channels compared in one image, by name. When they are one RGB triplet (names in the order red, green,
// blue) the per-pixel scalar is luminance-weighted; otherwise it is the channel mean.
struct ChannelSet {
  std::vector<std::string> names;
  bool rgbTriplet = false;
};

// The colour a channel name stands for: 0, 1, 2 for red, green, blue, -1 otherwise. The name's last component
// (after the last '.') is R, G, B or red, green, blue, in any case ("R", "diffuse.g", "beauty.Blue").
int colourComponent(const std::string& name);
// An alpha channel: last component A or alpha, any case ("A", "diffuse.a", "Alpha").
bool isAlphaChannel(const std::string& name);

// Resolves a --channels spec against an image (docs/compare.md, "Channel set"):
//  - "auto": E_ind's triplet when the image has it, else its plain R, G, B, else the RGB layer whose base comes
//    first in byte order ("albedo.R/G/B" before "diffuse.R/G/B"), else the one channel of a grey image (one
//    channel, or one and alpha); otherwise throws Error listing the channels found. Alpha is never taken.
//  - a base name ("E_ind", "final", "L_ind") becomes its red, green, blue triplet when the image has it, else the
//    channel of that exact name;
//  - a comma-separated list names channels exactly ("E_ind.R,depth"); three whose names are red, green and blue
//    after one common base ("R,G,B", "r,g,b", "X.R,X.G,X.B") are a colour triplet, put in red-green-blue order.
// Throws Error naming the missing channel.
inline const std::string kAutoChannels = "auto";
ChannelSet resolveChannels(const Image& image, const std::string& spec);

// The layer a colour triplet belongs to: the part of its names before the last '.' ("E_ind", "light1.E_ind"),
// "" for the plain R, G, B and for a set that is not one triplet.
std::string channelSetBase(const ChannelSet& set);

// Per-pixel validity: 1 where both images' mask channel is 1 (≥ 0.5), or where an image has no mask channel
// (an absent mask counts as all valid). maskChannel "" disables masking.
std::vector<uint8_t> validityMask(const Image& test, const Image& ref, const std::string& maskChannel);

// The per-pixel weights that turn the channel set into one scalar: luminance weights for an RGB triplet,
// 1/n for n other channels.
std::vector<double> pixelWeights(const ChannelSet& set);

struct ErrorMetrics {
  int64_t validPixels = 0;
  int channelCount = 0;
  double mae = 0, mse = 0, rmse = 0;
  double relMse = 0;            // mean over valid pixels and channels of (t − r)² / (r² + kRelMseEpsilon)
  double psnr = 0;              // 10 log10(peak² / mse) dB; +inf when mse = 0
  double peak = 0;              // max of the reference over valid pixels and the channel set
  double ssim = 1;              // mean SSIM of the luminance (or channel-mean) images over valid pixels
  double ssimDynamicRange = 0;  // L: max of the reference's luminance over valid pixels
  double maxAbsError = 0;       // max |t − r| over valid pixels and channels
  int maxX = -1, maxY = -1;     // its pixel (first in row-major order on ties)
  std::string maxChannel;       // and channel
  std::array<double, kErrorPercentiles.size()> percentiles{};  // of the per-pixel error e = Σ_c w_c |t_c − r_c|
  double sumTest = 0, sumRef = 0;  // Σ over valid pixels and channels (total "energy" of each image)
  double meanSignedError = 0;      // mean of t − r (bias)
  // Values that are NaN or ±inf among the valid pixels' compared channels. They are not skipped: any of them
  // makes the sums (and so MAE, MSE, …) non-finite, which report.json writes as null.
  int64_t nonFiniteTest = 0, nonFiniteRef = 0;
};

// Computes every metric, the test's channels testSet against the reference's refSet (the same count; the c-th of
// one against the c-th of the other). The images must have the same size; throws Error otherwise.
ErrorMetrics computeMetrics(const Image& test, const ChannelSet& testSet, const Image& ref, const ChannelSet& refSet,
                            const std::vector<uint8_t>& valid);
// The same channel names in both images.
ErrorMetrics computeMetrics(const Image& test, const Image& ref, const ChannelSet& set,
                            const std::vector<uint8_t>& valid);

// The q-th percentile (0..100) of values, linear interpolation between order statistics at rank
// q/100 · (n − 1) (NumPy's default). Returns 0 for no values.
double percentile(std::vector<double> values, double q);

// Mean SSIM of two single-channel images over the valid pixels (Wang et al. 2004, Eq. 13, with C1 = (K1 L)²,
// C2 = (K2 L)²). The Gaussian window is renormalised over the neighbours that lie inside the image and are
// valid, which equals Wang's definition wherever the whole window is inside and valid.
double meanSsim(const std::vector<double>& x, const std::vector<double>& y, int width, int height,
                const std::vector<uint8_t>& valid, double dynamicRange);

// Per-pixel scalar of the channel set: Σ_c w_c · v_c, for each pixel (row-major).
std::vector<double> pixelScalar(const Image& image, const ChannelSet& set);

}  // namespace rsmref::analysis
