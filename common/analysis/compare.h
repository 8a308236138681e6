#pragma once
// One comparison of a test image against a reference: every metric, FLIP, the light-leak measures, the error
// maps, and the report (report.json, report.html). `rsmref compare` is a thin layer over this; tests and
// `rsmref sweep` call it directly.
#include <cmath>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/analysis/error_maps.h"
#include "common/analysis/error_split.h"
#include "common/analysis/flip.h"
#include "common/analysis/leak.h"
#include "common/analysis/metrics.h"
#include "common/analysis/plot.h"
#include "common/analysis/sameness.h"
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
  // --scale: compare K · test with the reference; fitScale: K is fitted (fitTestScale).
  bool fitScale = false;
  double scale = 1.0;
  // --strict: a difference between the inputs' headers (checkSameInputs) is a MismatchError, not a warning.
  bool strict = false;
  // --flip-rows / --flip-cols: the caller compares the test (and its without-visibility twin) mirrored
  // top-bottom / left-right (flippedImage; a capture read bottom-up, as glReadPixels gives it). For the report.
  bool flipRows = false, flipCols = false;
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

// A factor by which images of the same light commonly differ, and why.
struct CommonFactor {
  std::string name;  // "1/π"
  double value;
  std::string cause;  // of a test that needs K = value
};
// 1, π, 1/π, 2π, 1/(2π), 4π, 1/(4π), 2, 1/2, 4, 1/4 and 10^k (k = ±1 .. ±6).
const std::vector<CommonFactor>& commonFactors();
// Suggested only within this relative distance: 1/3 and 1/π are 4.5 % apart, so a capture three times too bright
// is not mistaken for one π times too bright.
inline constexpr double kCommonFactorTolerance = 0.02;
struct FactorMatch {
  const CommonFactor* factor = nullptr;  // the nearest in log scale
  double off = 0;                        // |K / value − 1|
  bool within() const { return factor && off <= kCommonFactorTolerance; }
};
FactorMatch nearestCommonFactor(double k);

// The fitted scale of the test. k (the one applied) is the ratio of sums Σ r / Σ t over the valid pixels and the
// compared channels (pairs with a non-finite value skipped): the K that makes the energies equal, which bright
// outliers do not pull as they pull the least-squares K = Σ t·r / Σ t² (reported beside it). Throws Error when the
// test is 0 there or K is not positive.
struct ScaleFit {
  double k = 1, leastSquares = 1;
  FactorMatch nearest;
};
ScaleFit fitTestScale(const Image& test, const ChannelSet& testSet, const Image& ref, const ChannelSet& refSet,
                      const std::vector<uint8_t>& valid);
// One line: "K = 0.3183 (1/K = 3.142): 1/π within 0.01 %: <cause>", or "... no common factor within 2 % (nearest
// 1/π, 4.7 % off)".
std::string scaleAdvice(double k);
// A default run's energy ratio outside this range gets a warning that suggests --scale auto.
inline constexpr double kEnergyRatioLow = 0.8, kEnergyRatioHigh = 1.25;

// The image mirrored top-bottom (rows) and/or left-right (cols), headers kept.
Image flippedImage(const Image& image, bool rows, bool cols);

// How well the test matches the reference as given and mirrored (RMSE over the compared channels and the pixels
// valid in both), and the option that would compare it the better way round ("" when none is much better: an
// RMSE under half of the one as given).
struct OrientationCheck {
  double rmseAsGiven = 0, rmseFlipRows = 0, rmseFlipCols = 0;
  std::string better;  // "--flip-rows", "--flip-cols" or ""
};
OrientationCheck checkOrientation(const Image& test, const ChannelSet& testSet, const Image& ref,
                                  const ChannelSet& refSet, const std::string& maskChannel);

// A copy of image with every channel multiplied by k except maskChannel and alpha.
Image scaledImage(const Image& image, double k, const std::string& maskChannel);

// A certified reference's per-pixel error bound (`rsmref reference --tolerance ε` writes it as E_ind_bound): over the
// compared pixels, the bound relative to E_ind (per pixel its worst channel).
struct CertifiedBound {
  double tolerance = NAN;  // the ε of its rsmref:params (gather.tolerance), NaN where absent
  double maxBound = 0.0, maxRelative = 0.0, p50Relative = 0.0, p90Relative = 0.0;
  size_t pixels = 0;
};
// The bound of img's E_ind_bound channels over the valid pixels; none when it has no such channels.
std::optional<CertifiedBound> certifiedBoundOf(const Image& img, const std::vector<uint8_t>& valid);

struct CompareResult {
  ChannelSet set;      // the reference's compared channels
  ChannelSet testSet;  // the test's (the same names unless options.channels is auto)
  std::vector<uint8_t> valid;
  double scale = 1;  // K; the metrics, FLIP, leak measures and maps are of K · test
  bool scaleFitted = false;
  ScaleFit scaleFit;  // when scaleFitted
  SamenessCheck sameness;
  OrientationCheck orientation;
  // One line each: what makes a number here untrustworthy and what to do (differences between the inputs, an
  // energy ratio far from 1, a mirrored test, non-finite values).
  std::vector<std::string> warnings;
  std::optional<ErrorMetrics> metricsBeforeScale;  // of the test itself, when K ≠ 1
  ErrorMetrics metrics;
  FlipMode flipMode = FlipMode::Off;  // the variant run (never Auto)
  bool hasFlip = false;
  FlipStats flip;
  FlipExposures flipExposures;
  std::vector<float> flipMap;
  std::optional<LeakMeasures> leak;
  std::string leakUnavailable;  // why leak is absent
  std::string leakChannels;     // the reference's channels the measures read ("E_ind, E_ind_novis")
  std::optional<TruncationSplit> truncationSplit;
  std::string truncationSplitUnavailable;             // why it is absent
  double windowRmax = NAN;                            // the window's r_max (its header), when known
  std::optional<CertifiedBound> refBound, testBound;  // where an input is a certified reference
  // The pictures, by file name ("diff_signed.png"), when options.maps, with the range of each error map, the
  // per-pixel fields they show, and the histograms of |error| (0 .. its max) and of FLIP (0 .. 1).
  std::map<std::string, Rgb8Image> pictures;
  std::map<std::string, MapRange> mapRanges;
  ErrorFields fields;
  Histogram errorHistogram, flipHistogram;
  double displayScale = 1;
  std::map<std::string, double> timingsMs;
};

// --error-exr: the maps' per-pixel fields in float, for a viewer or a script (the PNGs are colour-mapped and
// clipped at their bar's top): the signed, absolute and relative error of docs/compare.md's table, FLIP where it
// ran, and the valid mask (1 = compared). Needs result.fields (options.maps).
inline constexpr const char* kErrorExrName = "errors.exr";
Image errorFieldsImage(const CompareResult& result, int width, int height);

// Checks that the images can be compared over options.channels: the same size, and every channel of the set
// present in both (for auto: each image's set found, of the same kind and size). Throws MismatchError naming
// both files and the mismatch.
ComparedChannels checkComparable(const Image& test, const std::string& testPath, const Image& ref,
                                 const std::string& refPath, const std::string& channelSpec);

// Runs every measure. testNoVis: an image holding the test's without-visibility estimate (E_ind_novis, or
// E_ind of a run without visibility), or nullptr (then the test's own E_ind_novis is used when present).
// window: the reference over the estimator's window (E_ind_window, E_ind_window_novis; `rsmref reference
// --window-of`), or nullptr (then the reference's own window channels are used when present).
CompareResult runComparison(const Image& test, const std::string& testPath, const Image& ref,
                            const std::string& refPath, const Image* testNoVis, const CompareOptions& options,
                            const Image* window = nullptr, const std::string& windowPath = "");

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
  std::string windowPath;
};

// report.json's content (docs/compare.md lists every key). Non-finite numbers are written as null.
nlohmann::json reportJson(const CompareResult& result, const ReportInputs& inputs);

// JSON text of a report: strings that are not UTF-8 (a channel name, a header string or a path taken from a
// stranger's file) are written with U+FFFD in place of each bad byte instead of throwing (found by fuzz_image).
std::string dumpJson(const nlohmann::json& j, int indent = 2);

// A short plain-text summary table for stdout.
std::string summaryText(const CompareResult& result);

}  // namespace rsmref::analysis
