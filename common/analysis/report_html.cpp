#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <OpenImageIO/half.h>
#include <OpenImageIO/strutil.h>  // base64_encode (RFC 4648)

#include "common/analysis/report.h"
#include "common/analysis/report_viewer.h"
#include "common/core/error.h"
#include "common/core/files.h"
#include "common/core/image.h"

namespace rsmref::analysis {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string fmt(const json& v) {
  if (v.is_null()) return "n/a";
  if (v.is_number_float()) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.6g", v.get<double>());
    return buf;
  }
  if (v.is_string()) return v.get<std::string>();
  return dumpJson(v, -1);
}

// The value at a path of keys, or null.
json dig(const json& j, const std::vector<std::string>& path) {
  const json* at = &j;
  for (const auto& k : path) {
    if (!at->is_object() || !at->contains(k)) return nullptr;
    at = &(*at)[k];
  }
  return *at;
}

// JSON text safe inside <script>: no '<' at all, so that neither "</script" ends the element nor "<!--" puts the
// HTML tokenizer into its script-data-escaped states (issue 35: a layer named "<!--<script>" hid every canvas).
// '<' occurs only inside JSON strings, where \u003c is the same character.
std::string scriptJson(const json& j) {
  std::string s = dumpJson(j, -1), o;
  for (const char c : s) o += c == '<' ? std::string("\\u003c") : std::string(1, c);
  return o;
}

std::string pngUri(const std::string& bytes) { return "data:image/png;base64," + OIIO::Strutil::base64_encode(bytes); }

// The planes as little-endian float32, plane after plane.
std::string planeBytes(const std::vector<PixelPlane>& planes) {
  std::string bytes;
  size_t n = 0;
  for (const auto& p : planes) n += p.values.size();
  bytes.reserve(4 * n);
  for (const auto& p : planes)
    for (float v : p.values) {
      uint32_t u;
      std::memcpy(&u, &v, sizeof u);
      for (int k = 0; k < 4; ++k) bytes += static_cast<char>((u >> (8 * k)) & 0xff);
    }
  return bytes;
}

// The same as half floats (the layer picker's pictures need no more; half the page's bytes).
std::string halfPlaneBytes(const std::vector<PixelPlane>& planes) {
  std::string bytes;
  for (const auto& p : planes)
    for (float v : p.values) {
      const uint16_t u = half(v).bits();
      bytes += static_cast<char>(u & 0xff);
      bytes += static_cast<char>(u >> 8);
    }
  return bytes;
}

// The views' box (CSS pixels): two views and the readout fill the page's 1248-pixel column.
constexpr int kReportViewBox = 480;
// viewerPageHtml's: three views and the readout fill the frame beside validate's verdict rows (~930 pixels).
constexpr int kStageViewBox = 216;

const char* kStyle =
    "body{font-family:sans-serif;background:#181818;color:#ddd;margin:16px;max-width:1248px}"
    "a{color:#8cf}table{border-collapse:collapse;margin:8px 0}"
    "td,th{border:1px solid #444;padding:2px 8px;text-align:left}td.n{text-align:right;font-family:monospace}"
    "td.best{background:#23402a;font-weight:bold}"
    ".views{display:flex;flex-wrap:wrap;gap:10px 12px}"
    "figure.view{margin:0}figure.view canvas{display:block;cursor:crosshair;image-rendering:pixelated}"
    "canvas.legend{display:block;margin-top:2px}figcaption{font-size:13px;margin-top:2px}"
    ".toolbar{margin:6px 0;font-size:13px}.toolbar button{margin-right:4px}"
    ".viewer-row{display:flex;gap:16px;align-items:flex-start}.viewer-row.wrap{flex-wrap:wrap}"
    "#viewer{flex:1 1 auto;min-width:0}"
    "#readout{flex:0 0 220px;width:220px;font-size:12px;position:sticky;top:4px}"
    "#readout th{font-weight:normal;overflow-wrap:anywhere}"
    "#readout td{font-family:monospace;text-align:right;min-width:80px}code{overflow-wrap:anywhere}"
    ".tablebox{max-height:70vh;overflow:auto}.tablebox tr:first-child th{position:sticky;top:0;background:#181818}"
    ".hists{display:flex;flex-wrap:wrap;gap:12px;align-items:flex-start}.scroll{overflow-x:auto;max-width:100%}"
    "pre{background:#222;padding:8px;overflow:auto;font-size:12px;max-width:100%}"
    ".warnings{background:#402a10;border:1px solid #a60;padding:4px 10px;margin:8px 0;overflow-wrap:anywhere}"
    "#notes{font-size:13px;color:#aaa;overflow-wrap:anywhere}";

const char* kToolbar =
    "<div class=\"toolbar\">zoom <b id=\"zoom-text\">1&times;</b> <button id=\"zoom-in\">+</button>"
    "<button id=\"zoom-out\">&minus;</button><button id=\"zoom-reset\">1:1</button>"
    "<button id=\"zoom-fit\">fit</button> <label><input type=\"checkbox\" id=\"grid-toggle\" checked> pixel "
    "grid</label> &nbsp; Click: zoom in at the point; shift-click or right-click: zoom out; wheel: zoom; drag: "
    "pan. Every view follows.</div>\n";

struct ViewSpec {
  std::string id, captionHtml, image, alt;
  bool legend = true;
};

// The viewer: its toolbar, the views and the readout table, the hidden pictures, the config, the pixel data.
// maxBox: the largest view (CSS pixels); legendMax: the widest legend (0: max(view, 320)); readoutBelow: the
// readout table under the views instead of beside them.
std::string viewerHtml(int width, int height, int base, int columns, const std::vector<ViewSpec>& views,
                       const std::map<std::string, std::string>& images, const std::vector<PixelPlane>& planes,
                       int validPlane, const std::string& extraToolbar, int maxBox, int legendMax, bool readoutBelow,
                       const json& display = json(), const std::vector<PixelPlane>& layerPlanes = {},
                       bool fill = false) {
  std::ostringstream h;
  // fill: every view is maxBox on its long side and opens zoomed to fit it (the report page: views sized to the
  // page); else a view is the picture's size up to maxBox and opens at 1:1.
  const int longSide = std::max(width, height);
  const int boxW = fill ? maxBox * width / longSide : std::min(width * base, maxBox),
            boxH = fill ? maxBox * height / longSide : std::min(height * base, maxBox);
  h << kToolbar;
  if (!extraToolbar.empty()) h << "<div class=\"toolbar\">" << extraToolbar << "</div>\n";
  h << "<div class=\"viewer-row" << (readoutBelow ? " wrap" : "") << "\"><div id=\"viewer\"></div>\n";
  if (!planes.empty()) {
    h << "<table id=\"readout\"><tr><th colspan=\"2\" id=\"readout-pixel\">move the cursor over an image</th></tr>\n";
    for (size_t i = 0; i < planes.size(); ++i)
      h << "<tr><th>" << htmlEscape(planes[i].label)
        << (planes[i].unit.empty() ? "" : " <small>" + htmlEscape(planes[i].unit) + "</small>")
        << "</th><td data-plane=\"" << i << "\" data-label=\"" << htmlEscape(planes[i].label) << "\"></td></tr>\n";
    if (!layerPlanes.empty())
      h << "<tr><th id=\"readout-layer-test\">test (layer)</th><td data-layer=\"0\"></td></tr>\n"
        << "<tr><th id=\"readout-layer-ref\">reference (layer)</th><td data-layer=\"3\"></td></tr>\n";
    h << "</table>\n";
  } else {
    h << "<p id=\"readout-none\">No pixel values embedded (the image has more than " << kMaxReadoutPixels
      << " pixels, or none were given).</p>\n";
  }
  h << "</div>\n<div hidden>\n";
  for (const auto& [id, bytes] : images)
    h << "<img id=\"" << htmlEscape(id) << "\" alt=\"\" src=\"" << pngUri(bytes) << "\">\n";
  h << "</div>\n";
  json cfg = {{"width", width},
              {"height", height},
              {"base", base},
              {"box", {boxW, boxH}},
              {"columns", columns},
              {"legendMax", legendMax},
              {"views", json::array()},
              {"planes", json::array()},
              {"validPlane", validPlane},
              {"fill", fill}};
  for (const auto& v : views)
    cfg["views"].push_back(
        {{"id", v.id}, {"captionHtml", v.captionHtml}, {"image", v.image}, {"legend", v.legend}, {"alt", v.alt}});
  for (const auto& p : planes) cfg["planes"].push_back({{"label", p.label}});
  if (!planes.empty()) cfg["data"] = "pixel-data";
  if (!display.is_null() && !layerPlanes.empty()) {
    cfg["display"] = display;
    cfg["display"]["data"] = "layer-data";
  }
  h << "<script type=\"application/json\" id=\"viewer-config\">" << scriptJson(cfg) << "</script>\n";
  if (!planes.empty())
    h << "<script type=\"application/octet-stream\" id=\"pixel-data\">"
      << OIIO::Strutil::base64_encode(planeBytes(planes)) << "</script>\n";
  if (!display.is_null() && !layerPlanes.empty())
    h << "<script type=\"application/octet-stream\" id=\"layer-data\">"
      << OIIO::Strutil::base64_encode(halfPlaneBytes(layerPlanes)) << "</script>\n";
  h << "<script>" << kReportViewerJs << "</script>\n";
  return h.str();
}

// Records in the DOM how many images decoded, so a headless browser's --dump-dom shows whether they render.
const char* kLoadCheck =
    "<script>window.addEventListener('load',function(){var n=0,a=document.images;for(var i=0;i<a.length;i++)"
    "if(a[i].complete&&a[i].naturalWidth>0)n++;document.body.setAttribute('data-images-loaded',n+'/'+a.length);"
    "});</script>\n";

Histogram histogramFromJson(const json& j) {
  Histogram h;
  h.lo = j.value("lo", 0.0);
  h.hi = j.value("hi", 1.0);
  if (j.contains("counts") && j["counts"].is_array())
    for (const auto& c : j["counts"]) h.counts.push_back(c.is_number() ? c.get<int64_t>() : 0);
  return h;
}

double numberAt(const json& j, const std::vector<std::string>& path) {
  const json v = dig(j, path);
  return v.is_number() ? v.get<double>() : NAN;
}

// The error histogram and the FLIP histogram with FLIP's pooled values beside it.
std::string histogramsHtml(const json& j) {
  if (!j.contains("histograms")) return "";
  std::ostringstream h;
  h << "<h2>Error distribution</h2>\n<div class=\"hists\">\n";
  const json& hs = j["histograms"];
  if (hs.contains("absError")) {
    std::vector<HistogramMarker> m;
    for (const char* p : {"p50", "p99"}) {
      const double v = numberAt(j, {"metrics", "errorPercentiles", p});
      if (std::isfinite(v)) m.push_back({v, p});
    }
    const double top = numberAt(j, {"maps", "error_abs.png", "range", "top"});
    if (std::isfinite(top)) m.push_back({top, "map top"});
    h << svgHistogram(histogramFromJson(hs["absError"]), "per-pixel |error| (luminance-weighted), all valid pixels",
                      "|error|", m);
  }
  if (hs.contains("flip") && j.contains("flip")) {
    std::vector<HistogramMarker> m;
    for (const auto& [key, label] : std::vector<std::pair<std::string, std::string>>{{"weightedQuartile1", "Q1w"},
                                                                                     {"weightedMedian", "medianw"},
                                                                                     {"weightedQuartile3", "Q3w"},
                                                                                     {"mean", "mean"}}) {
      const double v = numberAt(j, {"flip", key});
      if (std::isfinite(v)) m.push_back({v, label});
    }
    h << svgHistogram(histogramFromJson(hs["flip"]), std::string(fmt(j["flip"]["mode"])) + "-FLIP per pixel", "FLIP",
                      m);
    h << "<table id=\"flip-pooled\"><tr><th colspan=\"2\">FLIP (pooled, weighted as the FLIP tool)</th></tr>\n";
    for (const auto& [key, label] :
         std::vector<std::pair<std::string, std::string>>{{"mean", "mean"},
                                                          {"weightedQuartile1", "weighted 1st quartile"},
                                                          {"weightedMedian", "weighted median"},
                                                          {"weightedQuartile3", "weighted 3rd quartile"},
                                                          {"min", "min"},
                                                          {"max", "max"}})
      h << "<tr><td>" << label << "</td><td class=\"n\">" << htmlEscape(fmt(dig(j, {"flip", key}))) << "</td></tr>\n";
    h << "</table>\n";
  }
  h << "</div>\n";
  return h.str();
}

// What makes the numbers below untrustworthy (report.json's warnings), what was not checked (sameness notes), and
// the error split into truncation, sampling and visibility, or why it is unavailable.
std::string trustHtml(const json& j) {
  std::ostringstream h;
  const json warnings = dig(j, {"warnings"}), notes = dig(j, {"sameness", "notes"});
  if (warnings.is_array() && !warnings.empty()) {
    h << "<div class=\"warnings\" id=\"warnings\"><b>Warnings</b><ul>\n";
    for (const auto& w : warnings) h << "<li>" << htmlEscape(fmt(w)) << "</li>\n";
    h << "</ul></div>\n";
  }
  if (notes.is_array() && !notes.empty()) {
    h << "<div id=\"notes\"><b>Not checked</b><ul>\n";
    for (const auto& n : notes) h << "<li>" << htmlEscape(fmt(n)) << "</li>\n";
    h << "</ul></div>\n";
  }
  const json bound = dig(j, {"certifiedBound"});
  if (bound.is_object())
    for (const char* who : {"reference", "test"})
      if (bound.contains(who))
        h << "<p id=\"certified-bound-" << who << "\">The " << who << " is certified (tolerance "
          << htmlEscape(fmt(dig(bound, {who, "tolerance"}))) << "): its own error against the exact sum is at most its "
          << "E_ind_bound, which is at most " << htmlEscape(fmt(dig(bound, {who, "maxRelative"})))
          << " of its value (p50 " << htmlEscape(fmt(dig(bound, {who, "p50Relative"}))) << ", p90 "
          << htmlEscape(fmt(dig(bound, {who, "p90Relative"}))) << ").</p>\n";
  const json split = dig(j, {"errorSplit"});
  h << "<h2>Error split</h2>\n";
  if (!split.is_object() || split.contains("unavailable")) {
    h << "<p id=\"error-split\">Unavailable: " << htmlEscape(fmt(dig(split, {"unavailable"}))) << "</p>\n";
    return h.str();
  }
  h << "<table id=\"error-split\"><tr><th>part</th><th>share of the reference's energy</th><th>mean</th>"
       "<th>RMSE</th></tr>\n";
  for (const char* part : {"truncation", "sampling", "visibility", "total"})
    h << "<tr><td>" << part << "</td><td class=\"n\">" << htmlEscape(fmt(dig(split, {part, "fractionOfReference"})))
      << "</td><td class=\"n\">" << htmlEscape(fmt(dig(split, {part, "mean"}))) << "</td><td class=\"n\">"
      << htmlEscape(fmt(dig(split, {part, "rmse"}))) << "</td></tr>\n";
  h << "</table>\n<p>" << htmlEscape(fmt(dig(split, {"definition"}))) << "; window r_max "
    << htmlEscape(fmt(dig(split, {"windowRmax"}))) << " from " << htmlEscape(fmt(dig(split, {"window"}))) << ".</p>\n";
  return h.str();
}

// The unit of the compared channels (report.json parameters.channels), "" when mixed or unknown.
std::string comparedUnit(const json& j) {
  const json ch = dig(j, {"parameters", "channels"});
  if (!ch.is_array() || ch.empty() || !ch[0].is_string()) return "";
  const std::string u = unitOfChannel(ch[0].get<std::string>());
  for (const auto& c : ch)
    if (!c.is_string() || unitOfChannel(c.get<std::string>()) != u) return "";
  return u;
}

// The metrics that answer "how wrong, where, and of what kind", grouped, each with its unit and one line of
// meaning; the full report.json list stays below, folded.
std::string summaryMetricsHtml(const json& j) {
  const std::string u = comparedUnit(j);
  struct Row {
    const char* group;
    std::vector<std::string> path;
    std::string label, unit, meaning;
  };
  const std::vector<Row> rows = {
      {"error", {"metrics", "rmse"}, "RMSE", u, "root mean square of test − reference over the valid pixels"},
      {"error", {"metrics", "mae"}, "mean |error|", u, "mean absolute difference (luminance-weighted)"},
      {"error", {"metrics", "meanSignedError"}, "bias", u, "mean of test − reference: below 0, the test is darker"},
      {"error", {"metrics", "relMse"}, "relative MSE", "", "mean of (t − r)² / (r² + ε): error relative to the signal"},
      {"error", {"metrics", "errorPercentiles", "p99"}, "99th percentile |error|", u, "1 % of the pixels are worse"},
      {"error", {"metrics", "maxAbsError", "value"}, "max |error|", u, "the worst channel of the worst pixel"},
      {"energy", {"metrics", "energyRatio"}, "energy ratio", "", "Σ test / Σ reference: 1 is energy-conserving"},
      {"perceptual", {"flip", "mean"}, "FLIP mean", "", "perceived difference per pixel, 0 (none) … 1"},
      {"perceptual", {"metrics", "ssim"}, "SSIM", "", "structural similarity, 1 identical"},
      {"perceptual", {"metrics", "psnr"}, "PSNR", "dB", "peak signal-to-noise ratio; higher is closer"},
      {"visibility",
       {"leak", "leakFractionOfDarkening"},
       "light leak",
       "",
       "energy the test adds in the reference's indirect shadow, per unit of that shadow's darkening (1: fully lit)"},
      {"visibility",
       {"leak", "overOcclusionFraction"},
       "over-occlusion",
       "",
       "energy the test removes where the reference is lit, as a share of the reference there"},
      {"coverage", {"metrics", "validPixels"}, "valid pixels", "px", "pixels compared (mask and finite in both)"},
  };
  std::ostringstream h;
  h << "<h2>Summary</h2>\n<table id=\"summary-metrics\"><tr><th>group</th><th>metric</th><th>value</th><th>unit</th>"
       "<th>meaning</th></tr>\n";
  std::string group;
  for (const Row& r : rows) {
    const json v = dig(j, r.path);
    if (v.is_null()) continue;
    h << "<tr><td>" << (r.group == group ? "" : htmlEscape(r.group)) << "</td><td>" << htmlEscape(r.label)
      << "</td><td class=\"n\">" << htmlEscape(fmt(v)) << "</td><td>" << htmlEscape(r.unit) << "</td><td>"
      << htmlEscape(r.meaning) << "</td></tr>\n";
    group = r.group;
  }
  h << "</table>\n";
  return h.str();
}

// The metric table, with the numbers before scaling when K ≠ 1.
std::string metricTableHtml(const json& j) {
  std::ostringstream h;
  const json scale = j.contains("scale") && j["scale"].is_object() ? j["scale"] : json::object();
  const bool scaled = scale.contains("k") && scale["k"].is_number() && scale["k"].get<double>() != 1.0 &&
                      scale.contains("metricsBeforeScale") && scale["metricsBeforeScale"].is_object();
  const json before = scaled ? scale["metricsBeforeScale"] : json();
  auto beforeOf = [&](const std::string& k, const std::string& k2) -> const json* {
    if (!scaled || !before.contains(k)) return nullptr;
    if (k2.empty()) return &before[k];
    return before[k].is_object() && before[k].contains(k2) ? &before[k][k2] : nullptr;
  };
  if (scaled || scale.value("fitted", false)) {  // the default K = 1 needs no section
    h << "<h2>Scale</h2>\n<p id=\"scale\">test &times; K, K = <b>" << htmlEscape(fmt(scale["k"]))
      << "</b>, 1/K = " << htmlEscape(fmt(scale.value("inverse", json()))) << " ("
      << (scale.value("fitted", false)
              ? "ratio of sums over the valid pixels: K = &Sigma; r / &Sigma; t; least squares &Sigma; t r / &Sigma; "
                "t&sup2; = " +
                    htmlEscape(fmt(scale.value("leastSquares", json())))
              : std::string("given with --scale"))
      << ")." << (scale.contains("advice") ? " " + htmlEscape(fmt(scale["advice"])) + "." : std::string())
      << (scaled ? " Every number and map below is of K &middot; test; the metric table also shows the "
                   "numbers before scaling."
                 : "")
      << "</p>\n";
  }
  h << "<details id=\"all-metrics\"><summary>Every metric of report.json</summary>\n<table><tr><th>metric</th>"
       "<th>value</th>"
    << (scaled ? "<th>before scaling</th>" : "") << "</tr>\n";
  auto row = [&](const std::string& k, const json& v, const json* b = nullptr) {
    h << "<tr><td>" << htmlEscape(k) << "</td><td class=\"n\">" << htmlEscape(fmt(v)) << "</td>";
    if (scaled) h << "<td class=\"n\">" << (b ? htmlEscape(fmt(*b)) : "") << "</td>";
    h << "</tr>\n";
  };
  for (const auto& [k, v] : j["metrics"].items()) {
    if (v.is_object()) {
      for (const auto& [k2, v2] : v.items()) row(k + "." + k2, v2, beforeOf(k, k2));
    } else {
      row(k, v, beforeOf(k, ""));
    }
  }
  for (const char* section : {"flip", "leak"}) {
    if (!j.contains(section)) continue;
    for (const auto& [k, v] : j[section].items()) {
      if (v.is_object()) {
        for (const auto& [k2, v2] : v.items()) row(std::string(section) + "." + k + "." + k2, v2);
      } else {
        row(std::string(section) + "." + k, v);
      }
    }
  }
  h << "</table></details>\n";
  return h.str();
}

std::string pageHead(const std::string& title) {
  return "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<meta name=\"viewport\" "
         "content=\"width=device-width\">\n<title>" +
         htmlEscape(title) + "</title>\n<style>" + kStyle + "</style></head><body>\n";
}

std::string readBytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  if (!f) throw Error(path + ": cannot read back");
  return s.str();
}

// PNG bytes of a picture, through a scratch file in the system's temporary folder.
std::string encodePng(const Rgb8Image& img) {
  const std::string path = temporarySibling((fs::temp_directory_path() / "rsmref-summary.png").string());
  writeRgbPng(path, img);
  std::string bytes = readBytes(path);
  std::error_code ec;
  fs::remove(path, ec);
  return bytes;
}

int magnificationOf(const json& j) {
  const json m = dig(j, {"maps", "error_abs.png", "magnification"});
  return m.is_number_integer() ? m.get<int>() : 1;
}

}  // namespace

std::string htmlEscape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&':
        o += "&amp;";
        break;
      case '<':
        o += "&lt;";
        break;
      case '>':
        o += "&gt;";
        break;
      case '"':
        o += "&quot;";
        break;
      default:
        o += c;
    }
  }
  return o;
}

std::vector<PixelPlane> reportPlanes(const CompareResult& r, const Image& test, const Image& ref) {
  std::vector<PixelPlane> planes;
  const size_t n = static_cast<size_t>(ref.width) * ref.height;
  if (r.fields.absError.size() != n || static_cast<int64_t>(n) > kMaxReadoutPixels) return planes;
  auto channelPlane = [&](const std::string& label, const Image& img, const std::string& name, double k) {
    PixelPlane p{label, std::vector<float>(n), unitOfChannel(name)};
    const int c = img.requireChannel(name);
    const size_t nc = img.channels.size();
    for (size_t i = 0; i < n; ++i) p.values[i] = static_cast<float>(k * img.pixels[i * nc + c]);
    planes.push_back(std::move(p));
  };
  for (const auto& name : r.testSet.names) channelPlane("test " + name, test, name, 1.0);
  if (r.scale != 1.0)
    for (const auto& name : r.testSet.names) channelPlane("K test " + name, test, name, r.scale);
  for (const auto& name : r.set.names) channelPlane("reference " + name, ref, name, 1.0);
  auto fieldPlane = [&](const std::string& label, const auto& values, const std::string& unit) {
    PixelPlane p{label, std::vector<float>(n), unit};
    for (size_t i = 0; i < n; ++i) p.values[i] = static_cast<float>(values[i]);
    planes.push_back(std::move(p));
  };
  const std::string w = r.set.rgbTriplet ? " (lum.)" : "";
  const std::string unit = r.set.names.empty() ? "" : unitOfChannel(r.set.names[0]);
  fieldPlane("signed difference" + w, r.fields.signedDiff, unit);
  fieldPlane("|error|" + w, r.fields.absError, unit);
  fieldPlane("relative error", r.fields.relError, "");
  if (r.hasFlip) fieldPlane("FLIP", r.flipMap, "");
  fieldPlane("valid", r.valid, "");
  return planes;
}

ReportLayers reportLayers(const CompareResult& r, const Image& test, const Image& ref) {
  ReportLayers out;
  const size_t n = static_cast<size_t>(ref.width) * ref.height;
  if (r.fields.absError.size() != n || static_cast<int64_t>(n) > kMaxReadoutPixels || test.width != ref.width ||
      test.height != ref.height)
    return out;
  out.displayScale = r.displayScale;
  // Layers as name → its channels (three for a triplet), the compared one first, then in the reference's order.
  std::vector<std::pair<std::string, std::vector<std::string>>> found;
  auto add = [&](const std::string& name, const std::vector<std::string>& chans) {
    for (const auto& f : found)
      if (f.first == name) return;
    for (const auto& c : chans)
      if (!test.hasChannel(c) || !ref.hasChannel(c)) return;
    found.push_back({name, chans});
  };
  const auto baseOf = [](const std::string& c) { return c.substr(0, c.rfind('.')); };
  if (!r.set.names.empty()) add(r.set.rgbTriplet ? baseOf(r.set.names[0]) : r.set.names[0], r.set.names);
  for (const std::string& c : ref.channels) {
    const std::string base = baseOf(c);
    const bool triplet = c.size() > 2 && c.compare(c.size() - 2, 2, ".R") == 0 && ref.hasChannel(base + ".G") &&
                         ref.hasChannel(base + ".B") && test.hasChannel(base + ".G") && test.hasChannel(base + ".B");
    if (triplet) add(base, {base + ".R", base + ".G", base + ".B"});
  }
  for (const std::string& c : ref.channels) {  // the rest, one channel each (not a part of a triplet)
    const std::string base = baseOf(c);
    bool inTriplet = false;
    for (const auto& f : found)
      if (f.second.size() == 3 && f.first == base && c != base) inTriplet = true;
    if (!inTriplet) add(c, {c});
  }
  if (found.size() > static_cast<size_t>(kMaxReportLayers)) found.resize(kMaxReportLayers);
  for (const auto& [name, chans] : found) {
    out.layers.push_back({name, unitOfChannel(chans[0])});
    for (const Image* img : {&test, &ref})
      for (int k = 0; k < 3; ++k) {
        PixelPlane p{name, std::vector<float>(n), unitOfChannel(chans[0])};
        const int c = img->requireChannel(chans[std::min<size_t>(k, chans.size() - 1)]);
        const size_t nc = img->channels.size();
        for (size_t i = 0; i < n; ++i) p.values[i] = img->pixels[i * nc + c];
        out.planes.push_back(std::move(p));
      }
  }
  return out;
}

std::string reportHtml(const json& j, const std::map<std::string, std::string>& png,
                       const std::vector<PixelPlane>& planes, const ReportLayers& layers) {
  std::ostringstream h;
  const std::string testPath = j["test"]["path"].get<std::string>(),
                    refPath = j["reference"]["path"].get<std::string>();
  h << pageHead("rsmref compare: " + testPath + " vs " + refPath);
  h << "<h1>rsmref compare</h1>\n<p>test <code>" << htmlEscape(testPath) << "</code> vs reference <code>"
    << htmlEscape(refPath) << "</code>; " << htmlEscape(j["tool"].get<std::string>()) << "</p>\n";
  h << trustHtml(j);
  h << summaryMetricsHtml(j);  // the numbers that matter before the pictures; every key below, folded
  if (!png.empty() && j.contains("maps")) {
    const int W = j["reference"]["width"].get<int>(), H = j["reference"]["height"].get<int>();
    h << "<h2>Images and error maps</h2>\n";
    const std::pair<const char*, const char*> order[] = {
        {"test.png", "test (tone-mapped)"},       {"reference.png", "reference (tone-mapped)"},
        {"diff_signed.png", "signed difference"}, {"error_abs.png", "absolute error"},
        {"error_rel.png", "relative error"},      {"flip.png", "FLIP"}};
    std::vector<ViewSpec> views;
    std::map<std::string, std::string> images;
    for (const auto& [name, caption] : order) {
      auto it = png.find(name);
      if (it == png.end()) continue;
      images["png-" + std::string(name)] = it->second;
      ViewSpec v{name, std::string(caption) + " <small>(" + name + ")</small>", "png-" + std::string(name), "", true};
      if (std::string(name) == "test.png" && png.count("reference.png")) {
        v.alt = "png-reference.png";
        v.captionHtml =
            "A/B: <b id=\"ab-text\">test</b> <small>(space or the A/B button flips to the reference)</small>";
      }
      views.push_back(v);
    }
    const std::string ab = png.count("reference.png") ? "<button id=\"ab-flip\">A/B</button> flips the first view "
                                                        "between test and reference (or space, a, b)."
                                                      : "";
    const int validPlane = planes.empty() ? -1 : static_cast<int>(planes.size()) - 1;
    json display;
    std::string tools = ab;
    if (!layers.layers.empty()) {
      display = {{"scale", layers.displayScale},
                 {"views", {{"test.png", "test"}, {"reference.png", "reference"}}},
                 {"layers", json::array()}};
      tools +=
          " &nbsp; <label>exposure <input type=\"range\" id=\"ev\" min=\"-10\" max=\"10\" step=\"0.25\" "
          "value=\"0\"></label> <b id=\"ev-text\">EV +0</b> <button id=\"ev-reset\">EV 0</button> &nbsp; "
          "<label>layer <select id=\"layer\">";
      for (size_t i = 0; i < layers.layers.size(); ++i) {
        const auto& l = layers.layers[i];
        display["layers"].push_back({{"name", l.name}, {"unit", l.unit}});
        tools += "<option value=\"" + std::to_string(i) + "\">" + htmlEscape(l.name) +
                 (l.unit.empty() ? "" : " (" + htmlEscape(l.unit) + ")") + (i == 0 ? " - compared" : "") + "</option>";
      }
      tools +=
          "</select></label> <small>(the first two views; EV 0 = the reference's 99th percentile as white)</small>";
    }
    h << viewerHtml(W, H, magnificationOf(j), 0, views, images, planes, validPlane, tools, kReportViewBox, 0, false,
                    display, layers.planes, true);
  }
  h << histogramsHtml(j);
  h << metricTableHtml(j);
  h << "<h2>Parameters</h2>\n<pre>" << htmlEscape(dumpJson(j["parameters"])) << "</pre>\n";
  h << "<h3>Test image</h3>\n<pre>" << htmlEscape(dumpJson(j["test"])) << "</pre>\n";
  h << "<h3>Reference image</h3>\n<pre>" << htmlEscape(dumpJson(j["reference"])) << "</pre>\n";
  h << kLoadCheck << "</body></html>\n";
  return h.str();
}

std::string viewerPageHtml(const std::string& title, const std::string& introHtml, int width, int height,
                           const std::vector<ViewerPicture>& pictures, const std::vector<PixelPlane>& planes,
                           int validPlane, const std::string& afterHtml) {
  std::vector<ViewSpec> views;
  std::map<std::string, std::string> images;
  for (const ViewerPicture& p : pictures) {
    images["png-" + p.id] = encodePng(p.picture);
    views.push_back({p.id, p.captionHtml, "png-" + p.id, "", true});
  }
  std::ostringstream h;
  h << pageHead(title) << introHtml;
  h << viewerHtml(width, height, mapMagnification(width, height), 0, views, images, planes, validPlane, "",
                  kStageViewBox, 0, false, json(), {}, true);
  h << afterHtml << kLoadCheck << "</body></html>\n";
  return h.str();
}

void writeReportFiles(const std::string& dir, const CompareResult& result, const Image& test, const Image& ref,
                      const json& report, bool jsonOnly, bool errorExr) {
  if (errorExr) writeExr((fs::path(dir) / kErrorExrName).string(), errorFieldsImage(result, ref.width, ref.height));
  std::map<std::string, std::string> pngBytes;
  for (const auto& [name, img] : result.pictures) {
    const std::string path = (fs::path(dir) / name).string();
    writeRgbPng(path, img);
    pngBytes[name] = readBytes(path);
  }
  writeTextFileAtomic((fs::path(dir) / "report.json").string(), dumpJson(report) + "\n");
  if (!jsonOnly)
    writeTextFileAtomic((fs::path(dir) / "report.html").string(),
                        reportHtml(report, pngBytes, reportPlanes(result, test, ref), reportLayers(result, test, ref)));
}

const std::vector<SummaryColumn>& summaryColumns() {
  static const std::vector<SummaryColumn> columns = {
      {"RMSE", {"metrics", "rmse"}, Best::Lowest},
      {"MAE", {"metrics", "mae"}, Best::Lowest},
      {"relMSE", {"metrics", "relMse"}, Best::Lowest},
      {"PSNR dB", {"metrics", "psnr"}, Best::Highest},
      {"SSIM", {"metrics", "ssim"}, Best::Highest},
      {"FLIP mean", {"flip", "mean"}, Best::Lowest},
      {"|error| p99", {"metrics", "errorPercentiles", "p99"}, Best::Lowest},
      {"max |error|", {"metrics", "maxAbsError", "value"}, Best::Lowest},
      {"energy test/ref", {"metrics", "energyRatio"}, Best::ClosestToOne},
      {"leak (of darkening)", {"leak", "leakFractionOfDarkening"}, Best::Lowest},
      {"over-occlusion", {"leak", "overOcclusionFraction"}, Best::Lowest},
      {"shadow recovery", {"leak", "shadowRecovery"}, Best::ClosestToOne},
      {"RMSE sampling", {"leak", "split", "rmseSampling"}, Best::Lowest},
      {"RMSE visibility", {"leak", "split", "rmseVisibility"}, Best::Lowest},
      {"time s", {"run", "seconds"}, Best::Lowest},
  };
  return columns;
}

std::vector<int> bestEntries(const std::vector<SummaryEntry>& entries, const SummaryColumn& column) {
  std::vector<int> best;
  double bestScore = 0;
  for (size_t i = 0; i < entries.size(); ++i) {
    const double v = numberAt(entries[i].report, column.path);
    if (!std::isfinite(v) || column.best == Best::None) continue;
    const double score = column.best == Best::Lowest ? v : column.best == Best::Highest ? -v : std::fabs(v - 1.0);
    if (best.empty() || score < bestScore) {
      best = {static_cast<int>(i)};
      bestScore = score;
    } else if (score == bestScore) {
      best.push_back(static_cast<int>(i));  // a tie: every one of them is the best
    }
  }
  return best;
}

namespace {

// The views of the summary's grid: four columns of at most this many CSS pixels fit a 1280-pixel window.
constexpr int kSummaryBox = 288;

std::string summaryTableHtml(const std::vector<SummaryEntry>& entries) {
  std::vector<const SummaryColumn*> shown;  // columns that some entry has a number in
  for (const auto& c : summaryColumns())
    for (const auto& e : entries)
      if (std::isfinite(numberAt(e.report, c.path))) {
        shown.push_back(&c);
        break;
      }
  std::ostringstream h;
  // The table scrolls in its own box (both ways, the header row kept in view), never the page.
  h << "<div class=\"scroll tablebox\"><table id=\"summary\"><tr><th>run</th>";
  for (const auto* c : shown) h << "<th>" << htmlEscape(c->label) << "</th>";
  h << "</tr>\n";
  std::vector<std::vector<int>> best;
  for (const auto* c : shown) best.push_back(bestEntries(entries, *c));
  for (size_t i = 0; i < entries.size(); ++i) {
    const auto& e = entries[i];
    h << "<tr><th>"
      << (e.link.empty() ? htmlEscape(e.name) : "<a href=\"" + htmlEscape(e.link) + "\">" + htmlEscape(e.name) + "</a>")
      << "</th>";
    for (size_t k = 0; k < shown.size(); ++k) {
      const bool isBest = entries.size() > 1 && std::count(best[k].begin(), best[k].end(), static_cast<int>(i)) > 0;
      h << "<td class=\"n" << (isBest ? " best" : "") << "\"" << (isBest ? " title=\"best\"" : "") << ">"
        << htmlEscape(fmt(dig(e.report, shown[k]->path))) << (isBest ? " &#9733;" : "") << "</td>";
    }
    h << "</tr>\n";
  }
  h << "</table></div>\n<p><small>&#9733; best of the column, every one of them when several tie (lowest; highest for "
       "PSNR and SSIM; closest to 1 for "
       "the energy ratio and shadow recovery). Each run's name links to its full report.</small></p>\n";
  return h.str();
}

// Concatenates a field of every result (|v| when magnitude) and their masks, for one range over all of them.
MapRange sharedRange(const std::vector<const CompareResult*>& results, bool signedField, const MapRangeSpec& spec) {
  std::vector<double> values;
  std::vector<uint8_t> valid;
  for (const auto* r : results) {
    const auto& f = signedField ? r->fields.signedDiff : r->fields.absError;
    for (double v : f) values.push_back(std::fabs(v));
    valid.insert(valid.end(), r->valid.begin(), r->valid.end());
  }
  return mapRange(values, valid, spec);
}

}  // namespace

std::string summaryHtml(const std::string& title, const std::string& introHtml,
                        const std::vector<SummaryEntry>& entries, const MapRangeSpec& spec,
                        const std::string& extraHtml) {
  std::ostringstream h;
  h << pageHead(title) << "<h1>" << htmlEscape(title) << "</h1>\n"
    << introHtml << "\n<h2>Metrics</h2>\n"
    << summaryTableHtml(entries);
  std::vector<const SummaryEntry*> grid;
  for (const auto& e : entries)
    if (e.result && !e.result->fields.absError.empty() && grid.size() < static_cast<size_t>(kSummaryGridRows))
      grid.push_back(&e);
  if (!grid.empty()) {
    std::vector<const CompareResult*> results;
    for (const auto* e : grid) results.push_back(e->result);
    const json& rep0 = grid[0]->report;
    const int W = rep0["reference"]["width"].get<int>(), H = rep0["reference"]["height"].get<int>();
    for (const auto* r : results)
      if (r->fields.absError.size() != static_cast<size_t>(W) * H)
        throw Error("summary: the comparisons differ in size");
    const MapRange rs = sharedRange(results, true, spec), ra = sharedRange(results, false, spec);
    const std::string what = results[0]->set.rgbTriplet ? "lum. " : "";
    const MapLegend ls{what + "test - ref, all runs, red: brighter", -rs.hi, rs.hi, rangeNote(rs), true, kSummaryBox},
        la{what + "|test - ref|, all runs", 0.0, ra.hi, rangeNote(ra), true, kSummaryBox},
        lf{"FLIP", 0.0, 1.0, "", false, kSummaryBox};
    h << "<h2>Maps of every run at one scale</h2>\n<p>Signed difference and absolute error at one range over the "
         "valid pixels of all "
      << grid.size() << " runs shown (top = " << htmlEscape(ra.how)
      << "; clipped pixels "
         "in the clip colour at the bar's end), FLIP at 0 .. 1; the colour bars are under the last row."
      << (grid.size() < entries.size() ? " Only the first " + std::to_string(grid.size()) + " of " +
                                             std::to_string(entries.size()) + " runs are shown."
                                       : "")
      << "</p>\n";
    std::vector<ViewSpec> views;
    std::map<std::string, std::string> images;
    std::vector<PixelPlane> planes;
    const size_t n = static_cast<size_t>(W) * H;
    const bool readout = static_cast<int64_t>(n * grid.size()) <= kMaxReadoutPixels * 2;
    auto refPicture = results[0]->pictures.find("reference.png");
    if (refPicture != results[0]->pictures.end()) images["png-reference"] = encodePng(refPicture->second);
    for (size_t i = 0; i < grid.size(); ++i) {
      const CompareResult& r = *results[i];
      const bool last = i + 1 == grid.size();
      const std::string id = "r" + std::to_string(i);
      const std::string name = htmlEscape(grid[i]->name);
      const std::string link =
          grid[i]->link.empty() ? name : "<a href=\"" + htmlEscape(grid[i]->link) + "\">" + name + "</a>";
      auto testPicture = r.pictures.find("test.png");
      if (testPicture != r.pictures.end()) {
        images["png-" + id + "-test"] = encodePng(testPicture->second);
        views.push_back({id + "-test", link + ": test <small>(A/B: reference)</small>", "png-" + id + "-test",
                         images.count("png-reference") ? "png-reference" : "", last});
      }
      images["png-" + id + "-signed"] =
          encodePng(renderErrorMap(r.fields.signedDiff, W, H, r.valid, MapKind::Diverging, ls));
      views.push_back({id + "-signed", link + ": signed difference", "png-" + id + "-signed", "", last});
      images["png-" + id + "-abs"] = encodePng(renderErrorMap(r.fields.absError, W, H, r.valid, MapKind::Magma, la));
      views.push_back({id + "-abs", link + ": absolute error", "png-" + id + "-abs", "", last});
      if (r.hasFlip) {
        const std::vector<double> fm(r.flipMap.begin(), r.flipMap.end());
        images["png-" + id + "-flip"] = encodePng(renderErrorMap(fm, W, H, r.valid, MapKind::Magma, lf));
        views.push_back({id + "-flip", link + ": FLIP", "png-" + id + "-flip", "", last});
      }
      if (readout) {
        const std::string unit = r.set.names.empty() ? "" : unitOfChannel(r.set.names[0]);
        planes.push_back(
            {grid[i]->name + " |error|", std::vector<float>(r.fields.absError.begin(), r.fields.absError.end()), unit});
        if (r.hasFlip) planes.push_back({grid[i]->name + " FLIP", r.flipMap, ""});
      }
    }
    const int columns = results[0]->hasFlip ? 4 : 3;
    h << viewerHtml(W, H, mapMagnification(W, H), columns, views, images, planes, -1,
                    "<button id=\"ab-flip\">A/B</button> flips the test column to the reference (or space, a, b).",
                    kSummaryBox, kSummaryBox, true);
  }
  h << extraHtml << kLoadCheck << "</body></html>\n";
  return h.str();
}

std::string unitOfChannel(const std::string& channel) {
  std::string base = channel;
  if (base.rfind("light", 0) == 0 && base.find('.') != std::string::npos) base = base.substr(base.find('.') + 1);
  base = base.substr(0, base.find('.'));
  if (base == "E_ind" || base == "E_ind_novis" || base == "E_ind_raw" || base == "E_dir") return "W/m²";
  if (base == "L_ind" || base == "L_dir" || base == "final") return "W/(m²·sr)";
  if (base == "P" || base == "depth") return "m";
  return "";
}

}  // namespace rsmref::analysis
