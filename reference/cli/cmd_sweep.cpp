// rsmref sweep [SCENE] --reference REF.exr --param NAME=v1,v2,… -o DIR: runs `rsmref estimate` over the grid
// of parameter values (the Cartesian product, first --param slowest), compares every result with the one
// reference (common/analysis/compare.h, the same code as `rsmref compare`), and writes DIR/sweep.csv,
// DIR/sweep.json and DIR/sweep.html (SVG plots of error vs time and error vs each parameter, embedded).
// Each run is a child `rsmref estimate` process, so a sweep point is exactly the command a user would type
// (its command line is in the CSV and the log next to its EXR). docs/compare.md describes the outputs.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>

#include <sys/wait.h>

#include <nlohmann/json.hpp>

#include "common/analysis/compare.h"
#include "common/analysis/plot.h"
#include "common/analysis/report.h"
#include "common/core/error.h"
#include "common/core/files.h"
#include "common/core/image.h"
#include "common/core/version.h"
#include "reference/cli/commands.h"

namespace rsmref::cli {

namespace {

namespace fs = std::filesystem;

// The parameters a sweep may vary: `rsmref estimate` option names (without "--"), and short aliases.
const std::map<std::string, std::string>& sweepableParams() {
  static const std::map<std::string, std::string> m = {
      {"slots", "slots"},
      {"paths", "paths"},
      {"samples-per-path", "samples-per-path"},
      {"samples", "samples-per-path"},
      {"rmax", "rmax"},
      {"r_max", "rmax"},
      {"indirect-scale", "indirect-scale"},
      {"precision", "precision"},
      {"method", "method"},
      {"mlb-variant", "mlb-variant"},
      {"rsm-size", "rsm-size"},
      {"rsm-samples", "rsm-samples"},
      {"weights", "weights"},
      {"kernel", "kernel"},
      {"blur", "blur"},
      {"blur-size", "blur-size"},
      {"seed", "seed"},
      {"shadow-kernel", "shadow-kernel"},
  };
  return m;
}

struct SweepParam {
  std::string name;  // the estimate option name
  std::vector<std::string> values;
  bool numeric = true;
};

struct SweepArgs {
  std::string scene, reference, outDir, estimateArgs;
  std::vector<std::string> params;
  std::string flip = "auto", mapRange = "p99";
  analysis::CompareOptions options;
};

std::string shellQuote(const std::string& s) {
  std::string o = "'";
  for (char c : s) o += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return o + "'";
}

std::vector<std::string> splitWords(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  std::string w;
  while (in >> w) out.push_back(w);
  return out;
}

bool isNumber(const std::string& s) {
  char* end = nullptr;
  std::strtod(s.c_str(), &end);
  return !s.empty() && end == s.c_str() + s.size();
}

SweepParam parseParam(const std::string& spec) {
  const size_t eq = spec.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == spec.size())
    throw Error("--param '" + spec + "': expected NAME=v1,v2,...");
  const std::string name = spec.substr(0, eq);
  const auto it = sweepableParams().find(name);
  if (it == sweepableParams().end()) {
    std::string known;
    for (const auto& [k, v] : sweepableParams()) known += (known.empty() ? "" : ", ") + k;
    throw Error("--param '" + name + "' is not a sweepable parameter (one of: " + known + ")");
  }
  SweepParam p;
  p.name = it->second;
  std::stringstream ss(spec.substr(eq + 1));
  std::string v;
  while (std::getline(ss, v, ','))
    if (!v.empty()) p.values.push_back(v);
  if (p.values.empty()) throw Error("--param '" + spec + "': no values");
  for (const auto& x : p.values) p.numeric = p.numeric && isNumber(x);
  return p;
}

double headerNumber(const Image& img, const std::string& key) {
  auto it = img.strings.find("rsmref:stats");
  if (it == img.strings.end()) return NAN;
  const auto j = nlohmann::json::parse(it->second, nullptr, false);
  if (j.is_discarded() || !j.contains(key) || !j[key].is_number()) return NAN;
  return j[key].get<double>();
}

std::string csvNumber(double v) {
  if (!std::isfinite(v)) return "";
  char b[40];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}

struct RunResult {
  std::vector<std::string> values;  // one per param
  std::string file, command;
  double secondsSampling = NAN, secondsPost = NAN, secondsWall = NAN;
  double rmse = NAN, mae = NAN, relMse = NAN, psnr = NAN, ssim = NAN, flipMean = NAN, flipMedian = NAN;
  double leak = NAN, overOcclusion = NAN, recovery = NAN, rmseSampling = NAN, rmseVisibility = NAN;
};

void run(SweepArgs& a, int& exitCode) {
  a.options.flip = analysis::parseFlipMode(a.flip);
  a.options.mapRange = analysis::parseMapRange(a.mapRange);
  analysis::requireValidPixelsPerDegree(a.options.pixelsPerDegree);
  std::vector<SweepParam> params;
  for (const auto& s : a.params) params.push_back(parseParam(s));
  for (size_t i = 0; i < params.size(); ++i)
    for (size_t j = 0; j < i; ++j)
      if (params[i].name == params[j].name) throw Error("--param " + params[i].name + " is given twice");
  size_t total = 1;
  for (const auto& p : params) total *= p.values.size();
  if (total > 10000) throw Error("the grid has " + std::to_string(total) + " points (over 10000)");

  {
    std::vector<std::string> outputs;
    for (const char* name : {"sweep.csv", "sweep.json", "sweep.html"}) outputs.push_back((fs::path(a.outDir) / name).string());
    for (size_t index = 0; index < total; ++index) {
      char name[32];
      std::snprintf(name, sizeof name, "run_%04zu", index);
      for (const char* ext : {".exr", ".log"})
        outputs.push_back((fs::path(a.outDir) / "runs" / (std::string(name) + ext)).string());
      for (const char* file : {"report.json", "report.html"})
        outputs.push_back((fs::path(a.outDir) / "runs" / name / file).string());
      for (const char* file : analysis::kPictureNames)
        outputs.push_back((fs::path(a.outDir) / "runs" / name / file).string());
    }
    // Each `rsmref estimate` run checks its own output against its inputs, but the sweep's own files (logs,
    // tables) are written here: every existing file named in --estimate-args (a setup file, say) is an input too.
    std::vector<std::string> inputs = {a.reference, a.scene};
    for (const std::string& word : splitWords(a.estimateArgs)) {
      const size_t eq = word.rfind("--", 0) == 0 ? word.find('=') : std::string::npos;
      for (const std::string& candidate : {word, eq == std::string::npos ? std::string() : word.substr(eq + 1)}) {
        std::error_code ec;
        if (!candidate.empty() && fs::exists(candidate, ec)) inputs.push_back(candidate);
      }
    }
    refuseOverwritingInputs("sweep", outputs, inputs);
  }
  requireWritableOutputFolder("sweep", a.outDir);
  Image ref;
  try {
    ref = analysis::readComparisonInput(a.reference, analysis::InputTransfer::Auto, a.options.maskChannel);
  } catch (const InputError&) {
    exitCode = 4;
    throw;
  }
  std::error_code ec;
  const fs::path runs = fs::path(a.outDir) / "runs";
  fs::create_directories(runs, ec);
  if (ec) throw Error(a.outDir + ": cannot create the output folder");

  const std::string self = fs::read_symlink("/proc/self/exe", ec).string();
  if (ec) throw Error("cannot find the rsmref executable (/proc/self/exe)");

  std::vector<RunResult> results;
  // Each run's full report (runs/run_NNNN/report.html) and, for the summary page, its comparison (the first
  // kSummaryGridRows keep their maps for the grid).
  std::vector<analysis::SummaryEntry> entries;
  std::vector<std::unique_ptr<analysis::CompareResult>> kept;
  for (size_t index = 0; index < total; ++index) {
    RunResult r;
    size_t rest = index;
    std::vector<size_t> pick(params.size());
    for (size_t k = params.size(); k-- > 0;) {
      pick[k] = rest % params[k].values.size();
      rest /= params[k].values.size();
    }
    char name[32];
    std::snprintf(name, sizeof name, "run_%04zu", index);
    r.file = (runs / (std::string(name) + ".exr")).string();
    const std::string log = (runs / (std::string(name) + ".log")).string();
    std::string cmd = shellQuote(self) + " estimate";
    if (!a.scene.empty()) cmd += " " + shellQuote(a.scene);
    for (const auto& w : splitWords(a.estimateArgs)) cmd += " " + shellQuote(w);
    std::string label;
    for (size_t k = 0; k < params.size(); ++k) {
      r.values.push_back(params[k].values[pick[k]]);
      cmd += " --" + params[k].name + " " + shellQuote(r.values.back());
      label += (label.empty() ? "" : " ") + params[k].name + "=" + r.values.back();
    }
    cmd += " -o " + shellQuote(r.file);
    r.command = cmd;
    std::fprintf(stderr, "sweep %zu/%zu: %s\n", index + 1, total, label.c_str());
    const auto t0 = std::chrono::steady_clock::now();
    // The log is written beside and renamed, like every other output, so that an interrupted sweep never leaves
    // a torn log under the final name.
    const std::string tmpLog = temporarySibling(log);
    const int status = std::system((cmd + " >" + shellQuote(tmpLog) + " 2>&1 </dev/null").c_str());
    fs::rename(tmpLog, log, ec);
    r.secondsWall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (status == -1 || !WIFEXITED(status) || WEXITSTATUS(status) != 0)
      throw Error("estimate failed for " + label + " (its output: " + log + ")");
    const Image test = analysis::readComparisonInput(r.file, analysis::InputTransfer::Auto, a.options.maskChannel);
    analysis::CompareResult c;
    try {
      c = analysis::runComparison(test, r.file, ref, a.reference, nullptr, a.options);
    } catch (const analysis::MismatchError&) {
      exitCode = 3;
      throw;
    } catch (const analysis::NoValidPixelsError&) {
      exitCode = 4;
      throw;
    }
    r.secondsSampling = headerNumber(test, "secondsSampling");
    r.secondsPost = headerNumber(test, "secondsPostProcess");
    r.rmse = c.metrics.rmse;
    r.mae = c.metrics.mae;
    r.relMse = c.metrics.relMse;
    r.psnr = c.metrics.psnr;
    r.ssim = c.metrics.ssim;
    if (c.hasFlip) {
      r.flipMean = c.flip.mean;
      r.flipMedian = c.flip.weightedMedian;
    }
    if (c.leak) {
      r.leak = c.leak->leakFractionOfDarkening;
      r.overOcclusion = c.leak->overOcclusionFraction;
      if (c.leak->hasTestNoVis) {
        r.recovery = c.leak->shadowRecovery;
        r.rmseSampling = c.leak->rmseSampling;
        r.rmseVisibility = c.leak->rmseVisibility;
      }
    }
    {
      const fs::path reportDir = runs / name;
      fs::create_directories(reportDir, ec);
      if (ec) throw Error(reportDir.string() + ": cannot create the report folder");
      analysis::ReportInputs in{r.file, a.reference, "", &test, &ref, &a.options};
      nlohmann::json report = analysis::reportJson(c, in);
      report["run"] = {{"label", label}, {"command", r.command},
                       {"seconds", std::isfinite(r.secondsSampling)
                                       ? r.secondsSampling + (std::isfinite(r.secondsPost) ? r.secondsPost : 0.0)
                                       : r.secondsWall}};
      analysis::writeReportFiles(reportDir.string(), c, test, ref, report, false);
      analysis::SummaryEntry e{label, "runs/" + std::string(name) + "/report.html", report, nullptr};
      if (kept.size() < static_cast<size_t>(analysis::kSummaryGridRows)) {
        kept.push_back(std::make_unique<analysis::CompareResult>(std::move(c)));
        e.result = kept.back().get();
      }
      entries.push_back(std::move(e));
    }
    results.push_back(r);
  }

  // sweep.csv and sweep.json
  const std::vector<std::string> metricNames = {
      "seconds_sampling", "seconds_post",     "seconds_wall", "rmse",  "mae", "rel_mse", "psnr", "ssim",
      "flip_mean",        "flip_weighted_median", "leak_fraction_of_darkening", "over_occlusion_fraction",
      "shadow_recovery",  "rmse_sampling",    "rmse_visibility"};
  auto metricValues = [](const RunResult& r) {
    return std::vector<double>{r.secondsSampling, r.secondsPost, r.secondsWall, r.rmse,     r.mae,
                               r.relMse,          r.psnr,        r.ssim,        r.flipMean, r.flipMedian,
                               r.leak,            r.overOcclusion, r.recovery,  r.rmseSampling, r.rmseVisibility};
  };
  std::ostringstream csv;
  csv << "run";
  for (const auto& p : params) csv << "," << p.name;
  for (const auto& m : metricNames) csv << "," << m;
  csv << ",file\n";
  nlohmann::json js = {{"tool", versionString()},
                       {"reference", a.reference},
                       {"scene", a.scene},
                       {"estimateArgs", a.estimateArgs},
                       {"channels", a.options.channels},
                       {"runs", nlohmann::json::array()}};
  for (size_t i = 0; i < results.size(); ++i) {
    const auto& r = results[i];
    csv << i;
    nlohmann::json jr = {{"run", i}, {"file", r.file}, {"command", r.command}};
    for (size_t k = 0; k < params.size(); ++k) {
      csv << "," << r.values[k];
      jr["params"][params[k].name] = r.values[k];
    }
    const auto mv = metricValues(r);
    for (size_t k = 0; k < mv.size(); ++k) {
      csv << "," << csvNumber(mv[k]);
      jr["metrics"][metricNames[k]] = std::isfinite(mv[k]) ? nlohmann::json(mv[k]) : nlohmann::json(nullptr);
    }
    csv << "," << r.file << "\n";
    js["runs"].push_back(jr);
  }
  writeTextFileAtomic((fs::path(a.outDir) / "sweep.csv").string(), csv.str());
  writeTextFileAtomic((fs::path(a.outDir) / "sweep.json").string(), analysis::dumpJson(js) + "\n");

  // Plots: error vs estimate time (sampling + post-processing), and error vs each parameter with one series
  // per combination of the other parameters.
  auto timeOf = [](const RunResult& r) {
    return std::isfinite(r.secondsSampling) ? (r.secondsSampling + (std::isfinite(r.secondsPost) ? r.secondsPost : 0))
                                            : r.secondsWall;
  };
  auto labelOf = [&](const RunResult& r, int skip) {
    std::string s;
    for (size_t k = 0; k < params.size(); ++k)
      if (static_cast<int>(k) != skip) s += (s.empty() ? "" : ", ") + params[k].name + "=" + r.values[k];
    return s.empty() ? std::string("runs") : s;
  };
  std::ostringstream svgs;
  struct Metric {
    const char* title;
    double RunResult::*field;
  };
  std::vector<Metric> metrics = {{"RMSE", &RunResult::rmse}};
  if (a.options.flip != analysis::FlipMode::Off) metrics.push_back({"FLIP mean", &RunResult::flipMean});
  if (!results.empty() && std::isfinite(results[0].leak))
    metrics.push_back({"leak (fraction of the shadow's darkening)", &RunResult::leak});
  {
    analysis::PlotSpec spec;
    spec.title = "RMSE vs estimate time";
    spec.xLabel = "sampling + post-processing time, s";
    spec.yLabel = "RMSE (" + a.options.channels + ")";
    spec.lines = false;
    analysis::PlotSeries s;
    s.label = "one point per run";
    for (const auto& r : results) {
      s.x.push_back(timeOf(r));
      s.y.push_back(r.rmse);
      s.pointLabels.push_back(labelOf(r, -1));
    }
    spec.series.push_back(s);
    svgs << "<h2>Error vs time</h2>\n" << analysis::svgPlot(spec);
  }
  for (size_t k = 0; k < params.size(); ++k) {
    svgs << "<h2>Error vs " << params[k].name << "</h2>\n";
    for (const auto& m : metrics) {
      analysis::PlotSpec spec;
      spec.title = std::string(m.title) + " vs " + params[k].name;
      spec.xLabel = params[k].name;
      spec.yLabel = m.title;
      if (!params[k].numeric) spec.xCategories = params[k].values;
      std::map<std::string, analysis::PlotSeries> series;
      std::vector<std::string> order;
      for (const auto& r : results) {
        const std::string key = labelOf(r, static_cast<int>(k));
        if (!series.count(key)) {
          order.push_back(key);
          series[key].label = key;
        }
        auto& s = series[key];
        if (params[k].numeric) {
          s.x.push_back(std::strtod(r.values[k].c_str(), nullptr));
        } else {
          const auto& vals = params[k].values;
          s.x.push_back(static_cast<double>(std::find(vals.begin(), vals.end(), r.values[k]) - vals.begin()));
        }
        s.y.push_back(r.*(m.field));
        s.pointLabels.push_back(labelOf(r, -1));
      }
      for (const auto& key : order) spec.series.push_back(series[key]);
      svgs << analysis::svgPlot(spec);
    }
  }
  std::ostringstream intro;
  intro << "<p>reference <code>" << analysis::htmlEscape(a.reference) << "</code>; " << total
        << " runs of <code>rsmref estimate " << analysis::htmlEscape(a.estimateArgs) << "</code>; " << versionString() << ". sweep.csv and sweep.json hold every number.</p>";
  const std::string html =
      analysis::summaryHtml("rsmref sweep", intro.str(), entries, a.options.mapRange, svgs.str());
  writeTextFileAtomic((fs::path(a.outDir) / "sweep.html").string(), html);
  std::printf("%zu runs; wrote %s, %s and %s\n", total, (fs::path(a.outDir) / "sweep.csv").c_str(),
              (fs::path(a.outDir) / "sweep.json").c_str(), (fs::path(a.outDir) / "sweep.html").c_str());
}

void registerSweep(CLI::App& app, int& exitCode) {
  auto a = std::make_shared<SweepArgs>();
  CLI::App* cmd = app.add_subcommand(
      "sweep",
      "Run `rsmref estimate` over a grid of parameters, compare each result with one reference, and write "
      "DIR/sweep.csv, sweep.json and sweep.html (error vs time, error vs parameter)");
  cmd->add_option("SCENE", a->scene, "scene file or folder passed to `rsmref estimate` (default: its default)");
  cmd->add_option("--reference", a->reference,
                  "reference EXR (`rsmref reference` of the same scene, camera and resolution)")
      ->required();
  cmd->add_option("--param", a->params,
                  "NAME=v1,v2,...: an estimate option to vary (slots, paths, samples-per-path, rmax, "
                  "indirect-scale, precision, method, mlb-variant, rsm-size, rsm-samples, weights, kernel, blur, "
                  "blur-size, seed, shadow-kernel); repeat for a grid")
      ->required();
  cmd->add_option("-o,--output", a->outDir, "output folder (runs/ holds each run's EXR and log)")->required();
  cmd->add_option("--estimate-args", a->estimateArgs,
                  "further `rsmref estimate` arguments for every run, as one string (e.g. \"--resolution "
                  "256x256 --setup s.json\")");
  cmd->add_option("--channels", a->options.channels, "channels compared (as `rsmref compare`)")
      ->capture_default_str();
  CLI::Option* maskOption = cmd->add_option("--mask-channel", a->options.maskChannel, "validity mask channel")->capture_default_str();
  cmd->add_option("--threshold", a->options.shadowThreshold, "indirect-shadow threshold on V_ind")
      ->capture_default_str();
  cmd->add_option("--flip", a->flip, "FLIP variant: auto, hdr, ldr or off (as `rsmref compare`)")->capture_default_str();
  cmd->add_option("--ppd", a->options.pixelsPerDegree, "FLIP pixels per degree")->capture_default_str();
  cmd->add_option("--map-range", a->mapRange,
                  "top of the error maps' colour bars (each run's report, and the summary's shared scale over "
                  "every run): pNN, max or a number (as `rsmref compare`)")
      ->capture_default_str();
  cmd->callback([a, maskOption, &exitCode]() {
    a->options.maskChannelRequired = maskOption->count() > 0;
    run(*a, exitCode);
  });
}

CommandRegistrar reg(60, &registerSweep);

}  // namespace

}  // namespace rsmref::cli
