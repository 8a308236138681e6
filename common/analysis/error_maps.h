#pragma once
// Error images for people: signed difference (diverging map), absolute and relative error (magma), the FLIP
// map (magma, as the FLIP tool), and tone-mapped test/reference views, each as an 8-bit RGB picture with a
// colour bar and its numbers drawn underneath (font.h), written as PNG.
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

struct MapLegend {
  std::string title;  // what the colours show ("|test - ref|, W/m2")
  double lo = 0, hi = 1;  // value at the left and right end of the colour bar
  std::string note;   // a second line (e.g. which colour means what)
};

// Colours values (row-major, width × height) mapping [lo, hi] onto the colour bar (Diverging: lo = −hi,
// t = v / hi), invalid pixels dark grey, and appends the legend strip. Images narrower than 320 pixels are
// magnified by an integer factor (nearest neighbour) so the legend fits under them.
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
