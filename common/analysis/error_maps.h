#pragma once
// Error images for people: signed difference (diverging map), absolute and relative error (magma), the FLIP
// map (magma, as the FLIP tool), and tone-mapped test/reference views, each as an 8-bit RGB picture with a
// colour bar and its numbers drawn underneath (font.h), written as PNG.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "common/analysis/metrics.h"
#include "common/core/image.h"

namespace rsmref::analysis {

struct Rgb8Image {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;  // interleaved, row 0 on top
};

// Per-pixel scalar fields of the channel set with weights w_c (pixelWeights):
//   signedDiff = Σ_c w_c (t_c − r_c)          (> 0: test brighter)
//   absError   = Σ_c w_c |t_c − r_c|          (the e of the error percentiles)
//   relError   = √( (1/n) Σ_c (t_c − r_c)² / (r_c² + kRelMseEpsilon) )   (mean of relError² = relative MSE)
struct ErrorFields {
  std::vector<double> signedDiff, absError, relError;
};
ErrorFields errorFields(const Image& test, const ChannelSet& testSet, const Image& ref, const ChannelSet& refSet);
ErrorFields errorFields(const Image& test, const Image& ref, const ChannelSet& set);  // the same names in both

enum class MapKind { Magma, Diverging };

// --map-range: where the top of an error map's colour bar lies. Percentile (the default, p99): the q-th
// percentile of the map's magnitudes (|v| for a signed map) over the valid pixels, so that a few outliers do
// not turn the rest black; Max: the largest magnitude; Value: a fixed number in the map's units.
struct MapRangeSpec {
  enum class Kind { Percentile, Max, Value } kind = Kind::Percentile;
  double value = 99;  // the percentile q (0 < q < 100), or the fixed top (> 0)
};
// Parses "max", "pNN" (0 < NN < 100, e.g. p99, p99.9) or a positive number; throws Error naming the value.
MapRangeSpec parseMapRange(const std::string& text);
// "p99", "max" or the number, as parsed.
std::string mapRangeName(const MapRangeSpec& spec);

// The range a map is drawn with: values of magnitude above hi are clipped (drawn in the clip colour).
struct MapRange {
  double hi = 0;        // top of the colour bar (a signed map runs −hi .. hi)
  double max = 0;       // the largest magnitude over the valid pixels
  int64_t clipped = 0;  // valid pixels with magnitude > hi
  int64_t validPixels = 0;
  std::string how;  // "p99", "max", "value", or "max (p99 is 0)"
};
// The range of magnitudes (non-negative; pass |v| for a signed map) over the valid pixels. A percentile that is
// 0 while the max is positive (more than q % of the pixels exact) gives the max instead, with how saying so.
MapRange mapRange(const std::vector<double>& magnitudes, const std::vector<uint8_t>& valid, const MapRangeSpec& spec);

// Colours of pixels beyond the colour bar's ends: magma above hi; diverging above +hi and below −hi. None of
// them occurs in the map it marks.
inline constexpr std::array<uint8_t, 3> kClipMagma = {0, 255, 0};
inline constexpr std::array<uint8_t, 3> kClipDivergingHigh = {255, 220, 0};
inline constexpr std::array<uint8_t, 3> kClipDivergingLow = {0, 220, 255};
inline constexpr std::array<uint8_t, 3> kInvalidPixel = {48, 48, 48};

struct MapLegend {
  std::string title;      // what the colours show ("|test - ref|, W/m2")
  double lo = 0, hi = 1;  // value at the left and right end of the colour bar
  std::string note;       // a second line (e.g. which colour means what)
  bool clip = false;      // values beyond [lo, hi] are drawn in the clip colours (swatches at the bar's ends)
  int minWidth = 320;     // narrowest picture: the legend's lines need about 40 characters of 6 pixels
};

// The 8-bit colour of value v on a map (kind, legend): the colour bar's, or a clip colour beyond its ends when
// legend.clip.
std::array<uint8_t, 3> mapColour(double v, MapKind kind, const MapLegend& legend);

// Colours values (row-major, width × height) mapping [lo, hi] onto the colour bar (Diverging: lo = −hi,
// t = v / hi), invalid pixels dark grey, and appends the legend strip. Images under 256 pixels are magnified
// by an integer factor (nearest neighbour); the picture is at least legend.minWidth wide, for the legend.
Rgb8Image renderErrorMap(const std::vector<double>& values, int width, int height, const std::vector<uint8_t>& valid,
                         MapKind kind, const MapLegend& legend);

// Height in pixels of the legend strip under an image canvasWidth pixels wide (the text is drawn at twice the
// font size from 480 pixels up).
int legendHeight(int canvasWidth);
// Magnification renderErrorMap applies to a width × height image.
int mapMagnification(int width, int height);

// Display exposure: the scale that maps the 99th percentile of the reference's per-pixel scalar over valid
// pixels to 1 (1 when that percentile is 0).
double displayScale(const Image& ref, const ChannelSet& set, const std::vector<uint8_t>& valid);
// sRGB encoding of clamp(v · scale, 0, 1) of the channel set (a single channel or a non-RGB set shows the
// per-pixel scalar as grey), with a one-line caption strip.
Rgb8Image toneMapForDisplay(const Image& image, const ChannelSet& set, double scale, const std::string& caption);

// Writes an Rgb8Image as PNG (atomic, writePng8).
void writeRgbPng(const std::string& path, const Rgb8Image& image);

}  // namespace rsmref::analysis
