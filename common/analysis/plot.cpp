#include "common/analysis/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <sstream>

namespace rsmref::analysis {

namespace {

const char* kColours[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf"};

std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '&')
      o += "&amp;";
    else if (c == '<')
      o += "&lt;";
    else if (c == '>')
      o += "&gt;";
    else if (c == '"')
      o += "&quot;";
    else
      o += c;
  }
  return o;
}

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}

// "Nice" ticks covering [lo, hi].
std::vector<double> linearTicks(double lo, double hi) {
  const double span = hi - lo;
  const double raw = span / 5.0;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  std::vector<double> t;
  for (double v = std::ceil(lo / step) * step; v <= hi + 1e-9 * span; v += step)
    t.push_back(std::fabs(v) < 1e-9 * step ? 0.0 : v);  // no "-0" label from accumulated rounding
  return t;
}

}  // namespace

std::string svgPlot(const PlotSpec& spec) {
  const int W = spec.width, H = spec.height, left = 70, right = 20, top = 30, bottom = 50;
  const int legendRows = static_cast<int>(spec.series.size());
  const int plotH = H - top - bottom - 14 * legendRows;
  auto tx = [&](double v) { return spec.logX ? std::log10(v) : v; };
  auto ty = [&](double v) { return spec.logY ? std::log10(v) : v; };
  auto usable = [&](double x, double y) {
    return std::isfinite(x) && std::isfinite(y) && (!spec.logX || x > 0) && (!spec.logY || y > 0);
  };
  double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
  for (const auto& s : spec.series)
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!usable(s.x[i], s.y[i])) continue;
      x0 = std::min(x0, tx(s.x[i]));
      x1 = std::max(x1, tx(s.x[i]));
      if (i < s.xLo.size() && i < s.xHi.size() && usable(s.xLo[i], s.y[i]) && usable(s.xHi[i], s.y[i])) {
        x0 = std::min(x0, tx(s.xLo[i]));  // the error bars inside the frame
        x1 = std::max(x1, tx(s.xHi[i]));
      }
      y0 = std::min(y0, ty(s.y[i]));
      y1 = std::max(y1, ty(s.y[i]));
    }
  if (!spec.xCategories.empty()) {
    x0 = -0.5;
    x1 = static_cast<double>(spec.xCategories.size()) - 0.5;
  }
  if (!(x0 <= x1)) x0 = 0, x1 = 1;
  if (!(y0 <= y1)) y0 = 0, y1 = 1;
  if (x1 - x0 < 1e-12 * std::max(1.0, std::fabs(x0))) x0 -= 0.5, x1 += 0.5;
  if (y1 - y0 < 1e-12 * std::max(1.0, std::fabs(y0)))
    y0 -= 0.5 * std::max(std::fabs(y0), 1e-6), y1 += 0.5 * std::max(std::fabs(y1), 1e-6);
  const double padY = 0.05 * (y1 - y0);
  y0 -= padY;
  y1 += padY;
  if (spec.xCategories.empty()) {  // keep the end points' circles inside the frame
    const double padX = 0.03 * (x1 - x0);
    x0 -= padX;
    x1 += padX;
  }
  const int plotW = W - left - right;
  auto px = [&](double v) { return left + (v - x0) / (x1 - x0) * plotW; };
  auto py = [&](double v) { return top + plotH - (v - y0) / (y1 - y0) * plotH; };

  std::ostringstream o;
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << W << "\" height=\"" << H << "\" viewBox=\"0 0 " << W
    << " " << H << "\" font-family=\"sans-serif\" font-size=\"11\">\n";
  o << "<rect width=\"100%\" height=\"100%\" fill=\"#ffffff\"/>\n";
  o << "<text x=\"" << W / 2 << "\" y=\"18\" text-anchor=\"middle\" font-size=\"13\">" << esc(spec.title)
    << "</text>\n";
  o << "<rect x=\"" << left << "\" y=\"" << top << "\" width=\"" << plotW << "\" height=\"" << plotH
    << "\" fill=\"none\" stroke=\"#444\"/>\n";
  // y ticks
  std::vector<double> yt = spec.logY ? std::vector<double>() : linearTicks(y0, y1);
  if (spec.logY)
    for (double e = std::ceil(y0); e <= y1; e += 1) yt.push_back(e);
  if (spec.logY && yt.size() < 2) yt = linearTicks(y0, y1);
  for (double v : yt) {
    const double y = py(v);
    o << "<line x1=\"" << left - 4 << "\" x2=\"" << left + plotW << "\" y1=\"" << y << "\" y2=\"" << y
      << "\" stroke=\"#ddd\"/>\n<text x=\"" << left - 6 << "\" y=\"" << y + 4 << "\" text-anchor=\"end\">"
      << num(spec.logY ? std::pow(10.0, v) : v) << "</text>\n";
  }
  // x ticks
  if (!spec.xCategories.empty()) {
    for (size_t i = 0; i < spec.xCategories.size(); ++i) {
      const double x = px(static_cast<double>(i));
      o << "<line x1=\"" << x << "\" x2=\"" << x << "\" y1=\"" << top + plotH << "\" y2=\"" << top + plotH + 4
        << "\" stroke=\"#444\"/>\n<text x=\"" << x << "\" y=\"" << top + plotH + 16 << "\" text-anchor=\"middle\">"
        << esc(spec.xCategories[i]) << "</text>\n";
    }
  } else {
    std::vector<double> xt = spec.logX ? std::vector<double>() : linearTicks(x0, x1);
    if (spec.logX)
      for (double e = std::ceil(x0); e <= x1; e += 1) xt.push_back(e);
    if (spec.logX && xt.size() < 2) xt = linearTicks(x0, x1);
    for (double v : xt) {
      const double x = px(v);
      o << "<line x1=\"" << x << "\" x2=\"" << x << "\" y1=\"" << top << "\" y2=\"" << top + plotH + 4
        << "\" stroke=\"#ddd\"/>\n<text x=\"" << x << "\" y=\"" << top + plotH + 16 << "\" text-anchor=\"middle\">"
        << num(spec.logX ? std::pow(10.0, v) : v) << "</text>\n";
    }
  }
  o << "<text x=\"" << left + plotW / 2 << "\" y=\"" << top + plotH + 34 << "\" text-anchor=\"middle\">"
    << esc(spec.xLabel) << (spec.logX ? " (log)" : "") << "</text>\n";
  o << "<text transform=\"translate(14," << top + plotH / 2 << ") rotate(-90)\" text-anchor=\"middle\">"
    << esc(spec.yLabel) << (spec.logY ? " (log)" : "") << "</text>\n";
  for (size_t si = 0; si < spec.series.size(); ++si) {
    const auto& s = spec.series[si];
    const char* colour = kColours[si % (sizeof kColours / sizeof kColours[0])];
    std::vector<size_t> idx;
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i)
      if (usable(s.x[i], s.y[i])) idx.push_back(i);
    std::stable_sort(idx.begin(), idx.end(), [&](size_t a, size_t b) { return s.x[a] < s.x[b]; });
    if (spec.lines && idx.size() > 1) {
      o << "<polyline fill=\"none\" stroke=\"" << colour << "\" stroke-width=\"1.5\" points=\"";
      for (size_t i : idx) o << px(tx(s.x[i])) << "," << py(ty(s.y[i])) << " ";
      o << "\"/>\n";
    }
    for (size_t i : idx)
      if (i < s.xLo.size() && i < s.xHi.size() && usable(s.xLo[i], s.y[i]) && usable(s.xHi[i], s.y[i]))
        o << "<line class=\"errorbar\" x1=\"" << px(tx(s.xLo[i])) << "\" x2=\"" << px(tx(s.xHi[i])) << "\" y1=\""
          << py(ty(s.y[i])) << "\" y2=\"" << py(ty(s.y[i])) << "\" stroke=\"" << colour
          << "\" stroke-width=\"1.5\"/>\n";
    for (size_t i : idx) {
      o << "<circle cx=\"" << px(tx(s.x[i])) << "\" cy=\"" << py(ty(s.y[i])) << "\" r=\"3.5\" fill=\"" << colour
        << "\">";
      if (i < s.pointLabels.size()) o << "<title>" << esc(s.pointLabels[i]) << "</title>";
      o << "</circle>\n";
    }
    const int ly = top + plotH + 46 + 14 * static_cast<int>(si);
    o << "<rect x=\"" << left << "\" y=\"" << ly - 8 << "\" width=\"10\" height=\"10\" fill=\"" << colour
      << "\"/><text x=\"" << left + 14 << "\" y=\"" << ly + 1 << "\">" << esc(s.label) << "</text>\n";
  }
  o << "</svg>\n";
  return o.str();
}

}  // namespace rsmref::analysis

namespace rsmref::analysis {

Histogram histogram(const std::vector<double>& values, const std::vector<uint8_t>& valid, double lo, double hi,
                    int bins) {
  Histogram h;
  h.lo = lo;
  h.hi = hi > lo ? hi : lo + 1.0;  // an all-equal field still gets a bar
  h.counts.assign(static_cast<size_t>(std::max(bins, 1)), 0);
  const double width = (h.hi - h.lo) / static_cast<double>(h.counts.size());
  for (size_t p = 0; p < values.size(); ++p) {
    const double v = values[p];
    if (!valid[p] || !std::isfinite(v) || v < h.lo || v > h.hi) continue;
    const size_t b = std::min(static_cast<size_t>((v - h.lo) / width), h.counts.size() - 1);
    ++h.counts[b];
  }
  return h;
}

std::string svgHistogram(const Histogram& h, const std::string& title, const std::string& xLabel,
                         const std::vector<HistogramMarker>& markers, int width, int height) {
  const int left = 48, right = 12, top = 24, bottom = 40;
  const double plotW = width - left - right, plotH = height - top - bottom;
  int64_t maxCount = 1;
  for (int64_t c : h.counts) maxCount = std::max(maxCount, c);
  const double decades = std::max(1.0, std::ceil(std::log10(static_cast<double>(maxCount)) + 1e-12));
  auto yOf = [&](double count) { return top + plotH * (1.0 - std::log10(count) / decades); };
  auto xOf = [&](double v) { return left + plotW * (v - h.lo) / (h.hi - h.lo); };
  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"hist\" width=\"" << width << "\" height=\"" << height
    << "\" viewBox=\"0 0 " << width << " " << height << "\" font-family=\"sans-serif\" font-size=\"11\">"
    << "<rect width=\"100%\" height=\"100%\" fill=\"#222\"/>"
    << "<text x=\"" << left << "\" y=\"15\" fill=\"#ddd\" font-size=\"12\">" << esc(title) << "</text>";
  // Bars: a bin of count c rises from count 1 (the axis) to c on the log axis; a count of 1 shows as a sliver.
  const double bw = plotW / static_cast<double>(h.counts.size());
  for (size_t b = 0; b < h.counts.size(); ++b) {
    if (h.counts[b] == 0) continue;
    const double y = std::min(yOf(static_cast<double>(h.counts[b])), top + plotH - 1.5);
    s << "<rect x=\"" << num(left + b * bw) << "\" y=\"" << num(y) << "\" width=\"" << num(std::max(bw - 0.5, 0.5))
      << "\" height=\"" << num(top + plotH - y) << "\" fill=\"#c0588a\"><title>"
      << num(h.lo + b * (h.hi - h.lo) / h.counts.size()) << " .. "
      << num(h.lo + (b + 1) * (h.hi - h.lo) / h.counts.size()) << ": " << h.counts[b] << "</title></rect>";
  }
  for (int d = 0; d <= static_cast<int>(decades); ++d) {
    const double y = yOf(std::pow(10.0, d));
    s << "<line x1=\"" << left << "\" x2=\"" << left + plotW << "\" y1=\"" << num(y) << "\" y2=\"" << num(y)
      << "\" stroke=\"#444\"/><text x=\"" << left - 4 << "\" y=\"" << num(y + 4)
      << "\" fill=\"#bbb\" text-anchor=\"end\">1e" << d << "</text>";
  }
  for (double v : linearTicks(h.lo, h.hi))
    s << "<text x=\"" << num(xOf(v)) << "\" y=\"" << num(top + plotH + 14) << "\" fill=\"#bbb\" text-anchor=\"middle\">"
      << num(v) << "</text>";
  s << "<text x=\"" << num(left + plotW / 2) << "\" y=\"" << height - 6 << "\" fill=\"#ddd\" text-anchor=\"middle\">"
    << esc(xLabel) << "; count, log scale</text>";
  // Markers often lie within a few pixels of each other (p50 and p99 of a mostly exact image both near 0), so
  // their labels go into a legend box at the top right, one row each with the value, never beside the lines.
  for (size_t i = 0; i < markers.size(); ++i) {
    const double x = xOf(std::clamp(markers[i].value, h.lo, h.hi));
    s << "<line x1=\"" << num(x) << "\" x2=\"" << num(x) << "\" y1=\"" << top << "\" y2=\"" << num(top + plotH)
      << "\" stroke=\"" << kColours[(i + 2) % 8] << "\" stroke-dasharray=\"3,2\"/>";
  }
  if (!markers.empty()) {
    const double boxW = 130, rowH = 12, boxX = left + plotW - boxW - 2;
    s << "<rect class=\"marker-legend\" x=\"" << num(boxX) << "\" y=\"" << top + 2 << "\" width=\"" << num(boxW)
      << "\" height=\"" << num(rowH * markers.size() + 4) << "\" fill=\"#222\" fill-opacity=\"0.85\" stroke=\"#555\"/>";
    for (size_t i = 0; i < markers.size(); ++i) {
      const double y = top + 2 + rowH * (i + 1);
      s << "<line x1=\"" << num(boxX + 4) << "\" x2=\"" << num(boxX + 16) << "\" y1=\"" << num(y - 4) << "\" y2=\""
        << num(y - 4) << "\" stroke=\"" << kColours[(i + 2) % 8] << "\" stroke-dasharray=\"3,2\"/><text x=\""
        << num(boxX + 20) << "\" y=\"" << num(y) << "\" fill=\"" << kColours[(i + 2) % 8] << "\">"
        << esc(markers[i].label) << " " << num(markers[i].value) << "</text>";
    }
  }
  s << "</svg>";
  return s.str();
}

}  // namespace rsmref::analysis
