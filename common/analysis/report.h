#pragma once
// The HTML pages of a comparison: report.html of one `rsmref compare` (the pictures at native resolution in a
// viewer with synchronized zoom and pan and the values under the cursor, the metric table, the histograms),
// and the one-page summary of several comparisons against one reference (`rsmref sweep`, `scripts/run`): a
// metric table with the best of each column marked and every comparison's maps in one grid at one shared
// colour scale. Every page is one self-contained file: images as data: URIs, the pixel values as base64
// float32, plain JavaScript (report_viewer.cpp), no network. docs/compare.md describes both.
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/analysis/compare.h"

namespace rsmref::analysis {

// Text for HTML (& < > " escaped).
std::string htmlEscape(const std::string& s);

// The unit of a channel's values by its name (a per-light prefix "light<i>." ignored), as docs/conventions.md gives
// them: "W/m²" for irradiance, "W/(m²·sr)" for radiance, "m" for positions and depths, "" for a fraction or mask.
std::string unitOfChannel(const std::string& channel);

// One per-pixel quantity the viewer's readout shows: width × height values, row 0 on top.
struct PixelPlane {
  std::string label;
  std::vector<float> values;
  std::string unit;  // of the values ("W/m²"; "" for a ratio or a mask), shown beside the label
};

// The layers both files share (every <base>.R/G/B triplet, and every other channel as grey), for the page's
// exposure slider (EV) and layer picker: the compared layer first. planes holds per layer three planes of the
// test, then three of the reference (a single channel repeated), stored in the page as half floats.
struct ReportLayers {
  struct Layer {
    std::string name, unit;
  };
  double displayScale = 1;  // the pictures' exposure (EV 0): the reference's 99th percentile to white
  std::vector<Layer> layers;
  std::vector<PixelPlane> planes;
};
// Empty when the result has no maps or the image has more than kMaxReadoutPixels pixels; at most kMaxReportLayers.
inline constexpr int kMaxReportLayers = 16;
ReportLayers reportLayers(const CompareResult& result, const Image& test, const Image& ref);

// Images with more pixels than this carry no per-pixel values in report.html (about 44 bytes a pixel): the
// viewer then shows the pictures without the readout.
inline constexpr int64_t kMaxReadoutPixels = int64_t(1) << 20;

// The readout planes of a comparison: the test's compared channels as read (and K · test when K ≠ 1), the
// reference's, the signed, absolute and relative error (ErrorFields), FLIP, and the validity mask (1 / 0).
// Empty when the result has no maps or the image has more than kMaxReadoutPixels pixels.
std::vector<PixelPlane> reportPlanes(const CompareResult& result, const Image& test, const Image& ref);

// A self-contained HTML page: pngFiles maps picture names to their PNG bytes (embedded as data: URIs), planes
// are the readout's values (may be empty).
std::string reportHtml(const nlohmann::json& report, const std::map<std::string, std::string>& pngFiles,
                       const std::vector<PixelPlane>& planes = {}, const ReportLayers& layers = {});

// Writes DIR/<picture>.png for every picture, DIR/report.json (report, with keys added by the caller), and
// DIR/report.html unless jsonOnly, DIR/errors.exr where errorExr; each file atomically. The folder must exist.
void writeReportFiles(const std::string& dir, const CompareResult& result, const Image& test, const Image& ref,
                      const nlohmann::json& report, bool jsonOnly, bool errorExr = false);

// A page with one viewer of its own (validate's stage pages, contract/validate_page.h): the pictures of one
// width × height image (each made by renderErrorMap or toneMapForDisplay, so magnified alike) side by side with
// synchronized zoom and pan, and the readout of planes under the cursor (validPlane: the mask's index or −1).
// introHtml comes above the viewer, afterHtml below it.
struct ViewerPicture {
  std::string id, captionHtml;
  Rgb8Image picture;
};
std::string viewerPageHtml(const std::string& title, const std::string& introHtml, int width, int height,
                           const std::vector<ViewerPicture>& pictures, const std::vector<PixelPlane>& planes,
                           int validPlane, const std::string& afterHtml);

// One comparison on the summary page.
struct SummaryEntry {
  std::string name;       // "method=mlb"
  std::string link;       // the full report, relative to the page ("runs/run_0002/report.html"); may be empty
  nlohmann::json report;  // its report.json (reportJson)
  const CompareResult* result = nullptr;  // with maps (fields, pictures), or without: then no map row
};

// Columns of the summary's metric table: label, path into report.json, and which value is best.
enum class Best { Lowest, Highest, ClosestToOne, None };
struct SummaryColumn {
  std::string label;
  std::vector<std::string> path;
  Best best;
};
const std::vector<SummaryColumn>& summaryColumns();

// The indices of the best entries for a column (every one of a tie), none when no entry has a number there.
std::vector<int> bestEntries(const std::vector<SummaryEntry>& entries, const SummaryColumn& column);

// The summary page: title and intro (HTML) at the top, then the table (one row per entry, the best value of each
// column marked), then a grid of maps, one row per entry with maps (the first kSummaryGridRows): the tone-mapped
// test (A/B: the reference), the signed difference and the absolute error at one range over the valid pixels of
// all of them together (spec, as --map-range; one colour bar under each column), and FLIP (0 .. 1); then
// extraHtml (plots). Each row links to its full report.
inline constexpr int kSummaryGridRows = 12;
std::string summaryHtml(const std::string& title, const std::string& introHtml,
                        const std::vector<SummaryEntry>& entries, const MapRangeSpec& spec,
                        const std::string& extraHtml);

}  // namespace rsmref::analysis
