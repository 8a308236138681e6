#pragma once
// One comparison of a test image against a reference: every metric, FLIP, the light-leak measures, the error
// maps, and the report (report.json, report.html). `rsmref compare` is a thin layer over this; tests and
// `rsmref sweep` call it directly.
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/analysis/error_maps.h"
#include "common/analysis/flip.h"
#include "common/analysis/leak.h"
#include "common/analysis/metrics.h"
#include "common/analysis/plot.h"
#include "common/core/error.h"
#include "common/core/image.h"

namespace rsmref::analysis {

// The two images cannot be compared (size or channels differ). `rsmref compare` exits 3 on it, like idiff.
class MismatchError : public Error {
 public:
  using Error::Error;
};

// No pixel is valid in both images (a mask of 0 everywhere, every value non-finite): nothing to measure, and no
// score (a blank image must not read as a perfect one).
class NoValidPixelsError : public Error {
 public:
  using Error::Error;
};

// The pictures runComparison renders (file names under the output folder).
inline constexpr const char* kPictureNames[] = {"test.png",      "reference.png", "diff_signed.png",
                                                "error_abs.png", "error_rel.png", "flip.png"};

// Auto: LDR-FLIP when both inputs are display-referred (integer files: PNG, JPEG, TIFF), else HDR-FLIP.
// Hdr: linear inputs. Ldr: values are display-linear in [0, 1] (clamped).
enum class FlipMode { Auto, Hdr, Ldr, Off };
// --input-transfer. Auto: sRGB-decode display-referred (integer) inputs, take float inputs as linear.
enum class InputTransfer { Auto, Srgb, Linear };

struct CompareOptions {
  std::string channels = kAutoChannels;  // --channels: auto, a base name or a comma-separated list (resolveChannels)
  std::string maskChannel = "mask";      // "" = every pixel valid
  // The mask channel was named by the user: one of the images must have it (else MismatchError), where the
  // default "mask" absent from both means every pixel (images rsmref did not write).
  bool maskChannelRequired = false;
  double shadowThreshold = kDefaultShadowThreshold;
  double pixelsPerDegree = defaultPixelsPerDegree();
  FlipMode flip = FlipMode::Auto;
  bool maps = true;       // compute the error-map pictures
  MapRangeSpec mapRange;  // --map-range: the top of the signed, absolute and relative maps' bars
  // --scale: compare K · test with the reference; fitScale: K is the least-squares fit (fitTestScale).
  bool fitScale = false;
  double scale = 1.0;
};

// Parses --flip (auto, hdr, ldr, off), --input-transfer (auto, srgb, linear) and --scale (auto or a positive
// number, into options.fitScale / options.scale); throws Error naming the option and the value.
FlipMode parseFlipMode(const std::string& value);
InputTransfer parseInputTransfer(const std::string& value);
void parseScale(const std::string& value, CompareOptions& options);
const char* flipModeName(FlipMode mode);

// The FLIP variant a comparison of these two images runs: Auto becomes Ldr when both are display-referred
// (Image::encoding), else Hdr; other modes are kept.
FlipMode resolveFlipMode(FlipMode mode, const Image& test, const Image& ref);

// Applies the input transfer function: Srgb (or Auto on a display-referred image) replaces every value v of
// every channel but alpha and maskChannel by the sRGB EOTF of v (8- and 16-bit values by their exact code
// value), and sets encoding.transfer = "srgb". Linear leaves the image as it is.
void decodeInputTransfer(Image& image, InputTransfer transfer, const std::string& maskChannel);

// A comparison input: readAnyImage (every format compare reads, the hardened readers), then decodeInputTransfer.
// Throws InputError naming the file.
Image readComparisonInput(const std::string& path, InputTransfer transfer, const std::string& maskChannel,
                          int64_t maxPixels = int64_t(1) << 28);

// The channels compared in each image: the same names in both for a named set, each image's own for "auto"
// (a capture's R,G,B against a reference's E_ind).
struct ComparedChannels {
  ChannelSet test, ref;
};

// The least-squares scale K = Σ t·r / Σ t² over the valid pixels and the compared channels (the K that
// minimises Σ (K t − r)²; pairs with a non-finite value are skipped). Throws Error when the test is 0 there or K
// is not positive.
double fitTestScale(const Image& test, const ChannelSet& testSet, const Image& ref, const ChannelSet& refSet,
                    const std::vector<uint8_t>& valid);

// A copy of image with every channel multiplied by k except maskChannel and alpha.
Image scaledImage(const Image& image, double k, const std::string& maskChannel);

struct CompareResult {
  ChannelSet set;      // the reference's compared channels
  ChannelSet testSet;  // the test's (the same names unless options.channels is auto)
  std::vector<uint8_t> valid;
  double scale = 1;  // K; the metrics, FLIP, leak measures and maps are of K · test
  bool scaleFitted = false;
  std::optional<ErrorMetrics> metricsBeforeScale;  // of the test itself, when K ≠ 1
  ErrorMetrics metrics;
  FlipMode flipMode = FlipMode::Off;  // the variant run (never Auto)
  bool hasFlip = false;
  FlipStats flip;
  FlipExposures flipExposures;
  std::vector<float> flipMap;
  std::optional<LeakMeasures> leak;
  std::string leakUnavailable;  // why leak is absent
  // The pictures, by file name ("diff_signed.png"), when options.maps, with the range of each error map, the
  // per-pixel fields they show, and the histograms of |error| (0 .. its max) and of FLIP (0 .. 1).
  std::map<std::string, Rgb8Image> pictures;
  std::map<std::string, MapRange> mapRanges;
  ErrorFields fields;
  Histogram errorHistogram, flipHistogram;
  double displayScale = 1;
  std::map<std::string, double> timingsMs;
};

// Checks that the images can be compared over options.channels: the same size, and every channel of the set
// present in both (for auto: each image's set found, of the same kind and size). Throws MismatchError naming
// both files and the mismatch.
ComparedChannels checkComparable(const Image& test, const std::string& testPath, const Image& ref,
                                 const std::string& refPath, const std::string& channelSpec);

// Runs every measure. testNoVis: an image holding the test's without-visibility estimate (E_ind_novis, or
// E_ind of a run without visibility), or nullptr (then the test's own E_ind_novis is used when present).
CompareResult runComparison(const Image& test, const std::string& testPath, const Image& ref,
                            const std::string& refPath, const Image* testNoVis, const CompareOptions& options);

// Bins of the report's histograms.
inline constexpr int kHistogramBins = 64;

// The range of the relative-error map for a --map-range: a fixed value is in the image's units, which mean
// nothing for a ratio, so the relative map then keeps the default (p99).
MapRangeSpec relativeMapRange(const MapRangeSpec& spec);
// The legend line of a map's range ("top = p99, max 2.69, 655 px (1%) above") and its report.json object.
std::string rangeNote(const MapRange& range);
nlohmann::json mapRangeJson(const MapRange& range);

struct ReportInputs {
  std::string testPath, refPath, testNoVisPath;
  const Image* test = nullptr;
  const Image* ref = nullptr;
  const CompareOptions* options = nullptr;
};

// report.json's content (docs/compare.md lists every key). Non-finite numbers are written as null.
nlohmann::json reportJson(const CompareResult& result, const ReportInputs& inputs);

// JSON text of a report: strings that are not UTF-8 (a channel name, a header string or a path taken from a
// stranger's file) are written with U+FFFD in place of each bad byte instead of throwing (found by fuzz_image).
std::string dumpJson(const nlohmann::json& j, int indent = 2);

// A short plain-text summary table for stdout.
std::string summaryText(const CompareResult& result);

}  // namespace rsmref::analysis
