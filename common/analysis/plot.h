#pragma once
// Minimal SVG line/scatter plots for `rsmref sweep` (error vs time, error vs parameter), self-contained text
// that embeds in HTML without any library or external resource.
#include <cstdint>
#include <string>
#include <vector>

namespace rsmref::analysis {

struct PlotSeries {
  std::string label;
  std::vector<double> x, y;
  std::vector<std::string> pointLabels;  // optional, one per point (drawn as <title> tooltips)
  std::vector<double> xLo, xHi;          // optional, one per point: a horizontal error bar from xLo to xHi
};

struct PlotSpec {
  std::string title, xLabel, yLabel;
  std::vector<PlotSeries> series;
  bool logX = false, logY = false;       // log10 axes (non-positive values are dropped from a log axis)
  std::vector<std::string> xCategories;  // non-empty: x values are indices 0..n−1 into these labels
  bool lines = true;                     // connect each series' points in x order
  int width = 560, height = 360;
};

// Counts of the valid, finite values in [lo, hi] in `bins` equal bins (a value equal to hi falls in the last).
struct Histogram {
  double lo = 0, hi = 1;
  std::vector<int64_t> counts;
};
Histogram histogram(const std::vector<double>& values, const std::vector<uint8_t>& valid, double lo, double hi,
                    int bins);

// An <svg> bar chart of a histogram with a log10 count axis (empty bins drawn as nothing), and vertical marker
// lines at the given values with their labels.
struct HistogramMarker {
  double value;
  std::string label;
};
std::string svgHistogram(const Histogram& h, const std::string& title, const std::string& xLabel,
                         const std::vector<HistogramMarker>& markers, int width = 420, int height = 220);

// An <svg> element (no XML prolog) with axes, ticks, a legend, one <circle> per point and one <polyline> per
// series (when lines). Values that are not finite are dropped.
std::string svgPlot(const PlotSpec& spec);

}  // namespace rsmref::analysis
