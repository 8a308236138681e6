#include "common/contract/validate_page.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <sstream>

#include "common/analysis/error_maps.h"
#include "common/analysis/report.h"
#include "common/contract/statistical.h"
#include "common/contract/validate.h"
#include "common/core/error.h"
#include "common/core/files.h"

namespace rsmref {

namespace fs = std::filesystem;
using namespace rsmref::analysis;

namespace {

const MetricResult* findMetric(const StageResult& s, const std::string& name, const std::string& against) {
  for (const MetricResult& m : s.metrics)
    if (m.name == name && m.against == against) return &m;
  return nullptr;
}

// The metric whose channels the stage's pictures show: its first RGB quantity (flux, albedo, irradiance,
// radiance), else its first metric of three channels, else its first.
const MetricSpec& shownMetric(const ContractStage& spec) {
  for (MetricKind kind : {MetricKind::Relative, MetricKind::Abs})
    for (const MetricSpec& m : spec.metrics)
      if (m.kind == kind && m.channels.size() == 3) return m;
  for (const MetricSpec& m : spec.metrics)
    if (m.channels.size() == 3) return m;
  return spec.metrics.front();
}

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

// The stage's verdict rows (validate's table, as HTML).
std::string verdictRowsHtml(const StageResult& s) {
  std::ostringstream h;
  h << "<p>stage <b>" << htmlEscape(s.name) << "</b>: <b class=\"verdict\">" << verdictName(s.verdict) << "</b>"
    << (s.downstreamOf.empty() ? "" : " (downstream of " + htmlEscape(s.downstreamOf) + ")") << "</p>\n";
  if (!s.note.empty()) h << "<p><small>" << htmlEscape(s.note) << "</small></p>\n";
  if (s.metrics.empty()) return h.str();
  h << "<table class=\"verdict-rows\"><tr><th>metric</th><th>vs</th><th>worst</th><th>unit</th><th>at pixel</th>"
       "<th>warn px</th><th>fail px</th><th>excused</th><th>of px</th><th>verdict</th></tr>\n";
  for (const MetricResult& m : s.metrics) {
    const int64_t excused = m.upstreamWarnPixels + m.edgeWarnPixels;
    h << "<tr><td>" << htmlEscape(m.name) << "</td><td>" << htmlEscape(m.against) << "</td><td class=\"n\">"
      << fmt(m.worst) << "</td><td>" << htmlEscape(m.unit) << "</td><td>"
      << (m.worstX >= 0 ? "(" + std::to_string(m.worstX) + "," + std::to_string(m.worstY) + ")" : "-")
      << "</td><td class=\"n\">" << m.warnPixels << "</td><td class=\"n\">" << m.failPixels << "</td><td class=\"n\">"
      << excused << "</td><td class=\"n\">" << m.pixels << "</td><td"
      << (m.verdict == Verdict::Fail ? " style=\"background:#5a2020;font-weight:bold\"" : "") << ">"
      << verdictName(m.verdict) << "</td></tr>\n";
  }
  h << "</table>\n";
  return h.str();
}

std::string suggestionsHtml(const ValidateReport& rep) {
  std::ostringstream h;
  if (!rep.firstFailingStage.empty())
    h << "<p>first failing stage: <b>" << htmlEscape(rep.firstFailingStage)
      << "</b> (later stages are downstream of it)</p>\n";
  for (const FaultSuggestion& f : rep.suggestions)
    h << "<p class=\"looks-like\">looks like: <b>" << htmlEscape(f.fault) << "</b> (" << htmlEscape(f.section)
      << "): " << htmlEscape(f.what) << " &mdash; " << htmlEscape(f.evidence) << " <small>(match " << fmt(f.match)
      << ")</small></p>\n";
  return h.str();
}

const Image* imageOf(const std::map<StageId, Image>* images, StageId id) {
  if (!images) return nullptr;
  auto it = images->find(id);
  return it == images->end() ? nullptr : &it->second;
}

// The difference of port and `other` in the shown metric (its per-pixel error, validate.h), as validate's error
// maps draw it: on a robust range, the fail threshold in the legend.
Rgb8Image differencePicture(const MetricResult& m, int width, int height, const std::string& title) {
  const MapRange range = mapRange(m.error, m.compared, MapRangeSpec{});
  MapLegend legend;
  legend.title = title + ", " + m.unit + " (" + range.how + ")";
  legend.hi = std::max(range.hi, 1e-30);
  char note[160];
  std::snprintf(note, sizeof note, "fail at %.3g; %lld of %lld px fail", m.thresholds.fail,
                static_cast<long long>(m.failPixels), static_cast<long long>(m.pixels));
  legend.note = note;
  return renderErrorMap(m.error, width, height, m.compared, MapKind::Magma, legend);
}

void addPlanes(std::vector<PixelPlane>& planes, const std::string& who, const Image& img, const MetricSpec& shown) {
  for (const std::string& c : shown.channels) planes.push_back({who + " " + c, img.plane(c), unitOfChannel(c)});
}

// One stage's page: port, golden, replay and their differences in the shown metric.
std::string stagePageHtml(const ValidateReport& rep, const StageResult& s, const ContractStage& spec,
                          const ValidatePageImages& images) {
  const Image* port = imageOf(images.port, spec.id);
  const Image* golden = imageOf(images.golden, spec.id);
  const Image* replay = imageOf(images.replay, spec.id);
  const MetricSpec& shown = shownMetric(spec);
  const MetricResult* stated = findMetric(s, shown.name, "golden");
  const Thresholds th = stated ? stated->thresholds : shown.defaults;
  const bool halfStorage = false;  // the pictures show the plain difference; the verdict rows say how it was judged
  const MetricResult vsGolden = evaluateMetric(*port, *golden, shown, th, halfStorage);
  ChannelSet set{shown.channels,
                 shown.channels.size() == 3 && shown.kind != MetricKind::Euclid && shown.kind != MetricKind::Angle};
  const double scale = displayScale(*golden, set, vsGolden.compared);
  // The caption font is ASCII: "irradiance (E_ind RGB)".
  const std::string first = shown.channels.front();
  const std::string what =
      shown.name + " (" + (shown.channels.size() == 3 ? first.substr(0, first.rfind('.')) + " RGB" : first) + ")";
  std::vector<ViewerPicture> pictures = {
      {"port", "port", toneMapForDisplay(*port, set, scale, "port " + what)},
      {"golden", "golden", toneMapForDisplay(*golden, set, scale, "golden " + what)}};
  std::vector<PixelPlane> planes;
  addPlanes(planes, "port", *port, shown);
  addPlanes(planes, "golden", *golden, shown);
  std::optional<MetricResult> vsReplay;
  if (replay) {
    const MetricResult* r = findMetric(s, shown.name, "replay");
    vsReplay = evaluateMetric(*port, *replay, shown, r ? r->thresholds : th, halfStorage);
    pictures.push_back({"replay", "replay <small>(rsmref's stage from the port's own earlier stages)</small>",
                        toneMapForDisplay(*replay, set, scale, "replay " + what)});
    addPlanes(planes, "replay", *replay, shown);
  }
  pictures.push_back(
      {"diff-golden", "port vs golden: " + htmlEscape(shown.name) + " error",
       differencePicture(vsGolden, port->width, port->height, s.name + " " + shown.name + " vs golden")});
  planes.push_back({"error vs golden", std::vector<float>(vsGolden.error.begin(), vsGolden.error.end()), shown.unit});
  if (vsReplay) {
    pictures.push_back(
        {"diff-replay", "port vs replay: " + htmlEscape(shown.name) + " error",
         differencePicture(*vsReplay, port->width, port->height, s.name + " " + shown.name + " vs replay")});
    planes.push_back(
        {"error vs replay", std::vector<float>(vsReplay->error.begin(), vsReplay->error.end()), shown.unit});
  }
  std::vector<float> mask(vsGolden.compared.begin(), vsGolden.compared.end());
  planes.push_back({"compared", mask, ""});
  // Inside index.html's frame (#embedded) the frame's neighbour shows the title and the rows.
  std::ostringstream intro;
  intro << "<div id=\"intro\"><script>if(location.hash==='#embedded')document.currentScript.parentNode.hidden=true;"
           "</script><h1>rsmref validate: "
        << htmlEscape(s.name) << "</h1>\n<p>port <code>" << htmlEscape(rep.port) << "</code> vs golden <code>"
        << htmlEscape(rep.goldenSource) << "</code>; <a href=\"index.html\">all stages</a></p>\n"
        << verdictRowsHtml(s) << "</div>\n";
  return viewerPageHtml("rsmref validate: " + s.name, intro.str(), port->width, port->height, pictures, planes,
                        static_cast<int>(planes.size()) - 1, "");
}

std::string indexHtml(const ValidateReport& rep, const std::vector<std::string>& pages) {
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>rsmref validate: "
    << htmlEscape(rep.port) << "</title>\n<style>"
    << "body{font-family:sans-serif;background:#181818;color:#ddd;margin:16px}a{color:#8cf}"
       "table{border-collapse:collapse;margin:8px 0}td,th{border:1px solid #444;padding:2px 8px;text-align:left}"
       "td.n{text-align:right;font-family:monospace}"
       ".stage{display:flex;flex-wrap:wrap;gap:16px;align-items:flex-start;margin:12px 0;border-top:1px solid #444;"
       "padding-top:8px}.rows{flex:0 0 460px;font-size:12px}iframe{flex:1 1 "
       "1100px;height:600px;border:0;background:#181818}"
       "pre{background:#222;padding:8px;overflow:auto;font-size:12px}.looks-like{background:#402a10;padding:4px 8px}"
    << "</style></head><body>\n<h1>rsmref validate</h1>\n<p>port <code>" << htmlEscape(rep.port)
    << "</code> against <code>" << htmlEscape(rep.goldenSource) << "</code>"
    << (rep.statistical ? " (statistical)" : "") << "</p>\n<p>verdict: <b id=\"verdict\">" << verdictWord(rep.exitCode)
    << "</b></p>\n"
    << suggestionsHtml(rep) << "<ul>\n";
  for (const std::string& n : rep.notes) h << "<li><small>" << htmlEscape(n) << "</small></li>\n";
  h << "</ul>\n<p><small>Legend: <i>vs golden</i> compares the port's stage with the golden's; <i>vs replay</i> "
       "with rsmref's stage recomputed from the port's own earlier stages, which only a bug in this stage makes "
       "differ. <i>excused</i>: warning pixels where the port matches its replay (upstream) or on a geometric "
       "edge; they count toward the failure allowance, not toward a warning (docs/port-contract.md §17).</small></p>\n";
  for (const StageResult& s : rep.stages) {
    const std::string page = s.name + ".html";
    const bool hasPage = std::find(pages.begin(), pages.end(), page) != pages.end();
    h << "<div class=\"stage\" id=\"stage-" << htmlEscape(s.name) << "\"><div class=\"rows\">" << verdictRowsHtml(s)
      << (hasPage ? "<p><a href=\"" + page + "\">" + page + "</a> (the viewer on a page of its own)</p>" : "")
      << "</div>";
    if (hasPage) h << "<iframe src=\"" << page << "#embedded\" title=\"" << htmlEscape(s.name) << "\"></iframe>";
    h << "</div>\n";
  }
  if (rep.statisticalTest)
    h << "<h2>Statistical tests</h2>\n<pre>" << htmlEscape(statisticalReportText(*rep.statisticalTest)) << "</pre>\n";
  h << "<h2>The table as printed</h2>\n<pre>" << htmlEscape(validateTable(rep.stages)) << "</pre>\n</body></html>\n";
  return h.str();
}

}  // namespace

std::vector<std::string> validatePageFiles() {
  std::vector<std::string> files = {"index.html"};
  for (const ContractStage& s : contractStages()) files.push_back(s.name + ".html");
  return files;
}

void writeValidatePage(const std::string& dir, const ValidateReport& rep, const ValidatePageImages& images) {
  std::vector<std::pair<std::string, std::string>> pages;
  std::vector<std::string> names;
  for (const StageResult& s : rep.stages) {
    const ContractStage* spec = findStage(s.name);
    if (!spec || s.verdict == Verdict::Absent || !imageOf(images.port, spec->id) || !imageOf(images.golden, spec->id))
      continue;
    pages.emplace_back(s.name + ".html", stagePageHtml(rep, s, *spec, images));
    names.push_back(pages.back().first);
  }
  const std::string index = indexHtml(rep, names);
  std::error_code ec;
  const fs::path parent = fs::absolute(dir).lexically_normal().parent_path();
  fs::create_directories(parent, ec);
  if (ec || !fs::is_directory(parent)) throw Error(dir + ": cannot create the report folder");
  writeFolderAtomic(dir, [&](const std::string& stage) {
    for (const auto& [name, html] : pages) writeTextFileAtomic((fs::path(stage) / name).string(), html);
    writeTextFileAtomic((fs::path(stage) / "index.html").string(), index);
  });
}

}  // namespace rsmref
