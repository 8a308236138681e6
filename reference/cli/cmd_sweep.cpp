// rsmref sweep [SCENE] --reference REF.exr --param NAME=v1,v2,… -o DIR: runs `rsmref estimate` over the grid
// of parameter values (the Cartesian product, first --param slowest), compares every result with the one
// reference (common/analysis/compare.h, the same code as `rsmref compare`), and writes DIR/sweep.csv,
// DIR/sweep.json and DIR/sweep.html (SVG plots of error vs time and error vs each parameter, embedded).
// Each run is `rsmref estimate` in process (estimate_command.h, no child process): --estimate-args is parsed once by
// the command's own parser and the scene loaded once; each grid point then sets its values by parameter name
// (common/contract/params.h) and calls the command's run (runPipeline), so a sweep point is exactly the command a
// user would type (its command line is in the CSV, and what the command prints is in the log next to its EXR).
// docs/compare.md describes the outputs.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>

#include "common/analysis/compare.h"
#include "common/analysis/plot.h"
#include "common/analysis/report.h"
#include "common/core/error.h"
#include "common/core/files.h"
#include "common/core/image.h"
#include "common/core/version.h"
#include "reference/cli/commands.h"
#include "reference/cli/compare_options.h"
#include "reference/cli/estimate_command.h"
#include "common/cli/options.h"
#include "common/cli/param_options.h"

namespace rsmref::cli {

namespace {

namespace fs = std::filesystem;

// The parameters a sweep may vary, by their schema name (common/contract/params.h) or their `rsmref estimate`
// flag (without "--"), and two short aliases; each maps to its flag (the name the CSV and the labels use).
const std::map<std::string, std::string>& sweepableParams() {
  static const std::map<std::string, std::string> m = [] {
    std::map<std::string, std::string> names = {{"samples", "samples-per-path"}, {"r_max", "rmax"}};
    for (const char* name :
         {"slots", "paths", "samplesPerPath", "rmax", "indirectScale", "precision", "method", "mlbVariant", "rsmSize",
          "rsmSamples", "rsmWeights", "kernel", "blur", "blurSize", "seed", "shadowKernel"}) {
      const std::string flag = paramSpec(name).flag;
      names[name] = flag;
      names[flag] = flag;
    }
    return names;
  }();
  return m;
}

struct SweepParam {
  std::string name;   // the estimate option name (the flag without "--")
  std::string param;  // the schema's name
  std::vector<std::string> values;
  bool numeric = true;
};

struct SweepArgs {
  std::string scene, reference, outDir, estimateArgs;
  std::vector<std::string> params;
  ComparisonFlags flags;  // --flip, --map-range, as compare's
  int repeats = 1;        // estimates per grid point, for the spread of its time (the first one is compared)
  analysis::CompareOptions options;
};

std::string shellQuote(const std::string& s) {
  std::string o = "'";
  for (char c : s) o += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return o + "'";
}

// --estimate-args as a POSIX shell splits it, without expansions: words separated by blanks, '...' taken as it
// is, "..." with \" and \\ inside, a backslash elsewhere quoting the next character; so a path with a space
// can be passed ('my scenes/s.json'). An unclosed quote is an error.
std::vector<std::string> splitWords(const std::string& s) {
  std::vector<std::string> out;
  std::string w;
  bool inWord = false;
  auto unclosed = [](char quote, size_t at) {
    return Error(std::string("--estimate-args: the quote ") + quote + " at character " + std::to_string(at + 1) +
                 " is not closed");
  };
  for (size_t i = 0; i < s.size(); ++i) {
    const char c = s[i];
    if (c == ' ' || c == '\t' || c == '\n') {
      if (inWord) out.push_back(w);
      w.clear();
      inWord = false;
      continue;
    }
    inWord = true;
    if (c == '\'') {
      const size_t close = s.find('\'', i + 1);
      if (close == std::string::npos) throw unclosed(c, i);
      w += s.substr(i + 1, close - i - 1);
      i = close;
    } else if (c == '"') {
      size_t j = i + 1;
      for (; j < s.size() && s[j] != '"'; ++j) {
        const bool escaped = s[j] == '\\' && j + 1 < s.size() && (s[j + 1] == '"' || s[j + 1] == '\\');
        w += escaped ? s[++j] : s[j];
      }
      if (j >= s.size()) throw unclosed(c, i);
      i = j;
    } else {
      w += c == '\\' && i + 1 < s.size() ? s[++i] : c;
    }
  }
  if (inWord) out.push_back(w);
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
  for (const ParamSpec& spec : pipelineParams())
    if (spec.flag == p.name) p.param = spec.name;
  std::stringstream ss(spec.substr(eq + 1));
  std::string v;
  while (std::getline(ss, v, ','))
    if (!v.empty()) p.values.push_back(v);
  if (p.values.empty()) throw Error("--param '" + spec + "': no values");
  for (const auto& x : p.values) p.numeric = p.numeric && isNumber(x);
  // A value twice is the same run twice (and "4" and "4.0" are one number): a typo, not a grid.
  for (size_t i = 0; i < p.values.size(); ++i)
    for (size_t j = 0; j < i; ++j)
      if (p.values[i] == p.values[j] ||
          (p.numeric && std::strtod(p.values[i].c_str(), nullptr) == std::strtod(p.values[j].c_str(), nullptr)))
        throw Error("--param '" + spec + "': the value '" + p.values[i] + "' is given twice" +
                    (p.values[i] == p.values[j] ? "" : " (as '" + p.values[j] + "')"));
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
  std::vector<double> secondsRepeats;  // sampling + post-processing of each of --repeats estimates (the first's too)
  double rmse = NAN, mae = NAN, relMse = NAN, psnr = NAN, ssim = NAN, flipMean = NAN, flipMedian = NAN;
  double leak = NAN, overOcclusion = NAN, recovery = NAN, rmseSampling = NAN, rmseVisibility = NAN;
  std::vector<std::string> warnings;  // the comparison's (differences between the run and the reference, ...)
};

// The grid: the parsed --param lists (no name twice) and the number of points.
struct Grid {
  std::vector<SweepParam> params;
  size_t total = 1;
};

Grid parseGrid(const SweepArgs& a) {
  Grid g;
  for (const auto& s : a.params) g.params.push_back(parseParam(s));
  for (size_t i = 0; i < g.params.size(); ++i)
    for (size_t j = 0; j < i; ++j)
      if (g.params[i].name == g.params[j].name) throw Error("--param " + g.params[i].name + " is given twice");
  // The product checked factor by factor: five lists of 2^64 points in all wrapped to "0 runs" (issue 35).
  constexpr size_t kMaxPoints = 10000;
  std::string sizes;
  bool over = false;
  for (const auto& p : g.params) {
    sizes += (sizes.empty() ? "" : " x ") + std::to_string(p.values.size());
    over = over || p.values.size() > kMaxPoints / g.total;
    if (!over) g.total *= p.values.size();
  }
  if (over) throw Error("the grid has " + sizes + " points, over " + std::to_string(kMaxPoints));
  return g;
}

std::string runName(size_t index) {
  char name[32];
  std::snprintf(name, sizeof name, "run_%04zu", index);
  return name;
}

// Every file the sweep writes may not be one of its inputs: the reference, the scene, and every existing file named
// in --estimate-args (a setup file, say; also as --opt=FILE), since the sweep writes its logs and tables itself.
void refuseOverwritingSweepInputs(const SweepArgs& a, size_t total) {
  std::vector<std::string> outputs;
  for (const char* name : {"sweep.csv", "sweep.json", "sweep.html"})
    outputs.push_back((fs::path(a.outDir) / name).string());
  for (size_t index = 0; index < total; ++index) {
    const std::string name = runName(index);
    for (const char* ext : {".exr", ".log"}) outputs.push_back((fs::path(a.outDir) / "runs" / (name + ext)).string());
    for (const char* file : {"report.json", "report.html"})
      outputs.push_back((fs::path(a.outDir) / "runs" / name / file).string());
    for (const char* file : analysis::kPictureNames)
      outputs.push_back((fs::path(a.outDir) / "runs" / name / file).string());
  }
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

// The rsmref executable's path, for the command lines the CSV and JSON record ("rsmref" where it is unknown).
std::string selfPath() {
  std::error_code ec;
  const std::string self = fs::read_symlink("/proc/self/exe", ec).string();
  return ec ? std::string("rsmref") : self;
}

// One grid point: its values, label and the `rsmref estimate` command line a user would type (recorded only).
struct GridPoint {
  std::vector<std::string> values;
  std::string label, command;
};

GridPoint gridPoint(const SweepArgs& a, const Grid& g, size_t index, const std::string& exr) {
  GridPoint p;
  std::vector<size_t> pick(g.params.size());
  for (size_t k = g.params.size(), rest = index; k-- > 0;) {
    pick[k] = rest % g.params[k].values.size();
    rest /= g.params[k].values.size();
  }
  p.command = shellQuote(selfPath());
  auto plain = [&p](const std::string& w) { p.command += " " + w; };
  auto quoted = [&p](const std::string& w) { p.command += " " + shellQuote(w); };
  plain("estimate");
  if (!a.scene.empty()) quoted(a.scene);
  for (const auto& w : splitWords(a.estimateArgs)) quoted(w);
  for (size_t k = 0; k < g.params.size(); ++k) {
    p.values.push_back(g.params[k].values[pick[k]]);
    plain("--" + g.params[k].name);
    quoted(p.values.back());
    p.label += (p.label.empty() ? "" : " ") + g.params[k].name + "=" + p.values.back();
  }
  plain("-o");
  quoted(exr);
  return p;
}

// The sweep's estimate: --estimate-args parsed once by the estimate command's own parser (the same options, checks
// and messages) and its scene loaded once. failure: the one line the command prints where either fails, "" else.
struct SweepEstimate {
  EstimateArgs base;
  std::unique_ptr<LoadedScene> loaded;
  Failure failure{"", 0};
};

std::unique_ptr<SweepEstimate> prepareEstimate(const SweepArgs& a) {
  auto s = std::make_unique<SweepEstimate>();
  CLI::App app{"rsmref"};
  app.require_subcommand(1);
  addEstimateCommand(app, s->base);
  hardenOptions(app);
  std::vector<std::string> args = {"estimate"};
  if (!a.scene.empty()) args.push_back(a.scene);
  for (const std::string& w : splitWords(a.estimateArgs)) args.push_back(w);
  args.insert(args.end(), {"-o", "(each run's)"});
  try {
    std::vector<std::string> reversed(args.rbegin(), args.rend());  // CLI11 takes them last first
    app.parse(reversed);
    s->loaded = std::make_unique<LoadedScene>(loadScene(s->base.scene));
  } catch (const CLI::ParseError& pe) {
    if (pe.get_exit_code() == 0) {  // --help: no estimate
      s->failure = {"--estimate-args: --help runs no estimate", 1};
    } else {
      s->failure = describeFailure(std::current_exception(), 0, &app);
    }
  } catch (const std::exception&) {
    s->failure = describeFailure(std::current_exception(), 0, &app);
  }
  return s;
}

// A grid point's value of one parameter, typed by its schema entry, into params (the schema's own check: the
// message names the parameter and its range).
void setParamFromText(GoldenParams& params, const SweepParam& p, const std::string& text) {
  const ParamSpec& spec = *findParam(p.param);
  nlohmann::json value = text;
  if (spec.type == ParamType::Boolean) {
    if (text != "on" && text != "off") throw Error("--" + p.name + " must be on or off, not " + text);
    value = text == "on";
  } else if (spec.type != ParamType::Choice) {
    if (!isNumber(text)) throw Error("--" + p.name + " must be a number, not " + text);
    const double d = std::strtod(text.c_str(), nullptr);
    const bool integral = spec.type != ParamType::Real && d == std::floor(d) && std::fabs(d) < 1e15;
    value = integral ? nlohmann::json(static_cast<int64_t>(d)) : nlohmann::json(d);
  }
  if (const std::string problem = spec.problem(value); !problem.empty())
    throw Error("--" + p.name + ": " + problem + ", not " + text);
  nlohmann::json all = goldenParamsToJson(params);
  all[spec.name] = value;
  params = goldenParamsFromJson(all, "--" + p.name);
}

// The point's `rsmref estimate` in process into exr: the prepared arguments with the point's values, then the
// command's run (runEstimate). Its output, the summary line or the one-line failure, is written to logPath as the
// command would print it. Returns its exit status.
int runEstimateInProcess(const SweepEstimate& s, const Grid& g, const std::vector<std::string>& values,
                         const std::string& exr, const std::string& logPath) {
  Failure f = s.failure;
  std::string log;
  if (f.message.empty()) {
    try {
      EstimateArgs e = s.base;
      e.output = exr;
      for (size_t k = 0; k < g.params.size(); ++k) setParamFromText(e.params, g.params[k], values[k]);
      log = runEstimate(e, s.loaded.get());
      if (!log.empty()) log += "\n";  // -q prints nothing
    } catch (const std::exception&) {
      f = describeFailure(std::current_exception(), 0);
    }
  }
  if (!f.message.empty()) log = f.message + "\n";
  writeTextFileAtomic(logPath, log);
  return f.message.empty() ? 0 : f.status;
}

// The comparison's numbers into the run's row.
void recordMetrics(const analysis::CompareResult& c, const Image& test, RunResult& r) {
  r.secondsSampling = headerNumber(test, "secondsSampling");
  r.secondsPost = headerNumber(test, "secondsPostProcess");
  r.rmse = c.metrics.rmse;
  r.mae = c.metrics.mae;
  r.relMse = c.metrics.relMse;
  r.psnr = c.metrics.psnr;
  r.ssim = c.metrics.ssim;
  // The run's file as "the run", so that a warning every run shares (a reference of another scene) reads the same.
  for (std::string w : c.warnings) {
    for (size_t at; (at = w.find(r.file)) != std::string::npos;) w.replace(at, r.file.size(), "the run");
    r.warnings.push_back(w);
  }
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
}

// Sampling + post-processing time of one estimate from its header, else its wall time.
double estimateSeconds(double sampling, double post, double wall) {
  return std::isfinite(sampling) ? (sampling + (std::isfinite(post) ? post : 0)) : wall;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n == 0 ? NAN : n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// The run's time: the median over its repeats (--repeats), else its one estimate's.
double timeOf(const RunResult& r) {
  return r.secondsRepeats.size() > 1 ? median(r.secondsRepeats)
                                     : estimateSeconds(r.secondsSampling, r.secondsPost, r.secondsWall);
}

// What the sweep keeps of its runs: the rows, and for the summary page each run's entry (the first
// kSummaryGridRows keep their comparisons, with the maps, for the grid).
struct SweepRuns {
  std::vector<RunResult> results;
  std::vector<analysis::SummaryEntry> entries;
  std::vector<std::unique_ptr<analysis::CompareResult>> kept;
};

// The run's full report (runs/run_NNNN/report.html and .json) and its summary entry.
void writeRunReport(const SweepArgs& a, const fs::path& runs, const std::string& name, const GridPoint& point,
                    analysis::CompareResult c, const Image& test, const Image& ref, const RunResult& r,
                    SweepRuns& out) {
  std::error_code ec;
  const fs::path reportDir = runs / name;
  fs::create_directories(reportDir, ec);
  if (ec) throw Error(reportDir.string() + ": cannot create the report folder");
  analysis::ReportInputs in{r.file, a.reference, "", &test, &ref, &a.options, ""};
  nlohmann::json report = analysis::reportJson(c, in);
  report["run"] = {{"label", point.label}, {"command", r.command}, {"seconds", timeOf(r)}};
  analysis::writeReportFiles(reportDir.string(), c, test, ref, report, false);
  analysis::SummaryEntry e{point.label, "runs/" + name + "/report.html", report, nullptr};
  if (out.kept.size() < static_cast<size_t>(analysis::kSummaryGridRows)) {
    out.kept.push_back(std::make_unique<analysis::CompareResult>(std::move(c)));
    e.result = out.kept.back().get();
  }
  out.entries.push_back(std::move(e));
}

// --repeats: the point's estimate run again (repeats − 1 times, into a scratch file that is removed), for the
// spread of its time; the output is the same bits, so only the first is compared.
void timeRepeats(const SweepArgs& a, const SweepEstimate& estimate, const Grid& g, const GridPoint& point,
                 RunResult& r) {
  r.secondsRepeats = {estimateSeconds(r.secondsSampling, r.secondsPost, r.secondsWall)};
  if (a.repeats < 2) return;
  const std::string scratch = r.file + ".repeat.exr", log = r.file + ".repeat.log";
  for (int k = 1; k < a.repeats; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    if (runEstimateInProcess(estimate, g, point.values, scratch, log) != 0)
      throw Error("estimate failed for " + point.label + " (repeat " + std::to_string(k + 1) + "; its output: " + log +
                  ")");
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const Image again = readExr(scratch);
    r.secondsRepeats.push_back(
        estimateSeconds(headerNumber(again, "secondsSampling"), headerNumber(again, "secondsPostProcess"), wall));
  }
  std::error_code ec;
  fs::remove(scratch, ec);
  fs::remove(log, ec);
}

// Grid point `index`: the estimate, in process, then its comparison with the reference and its report.
void runPoint(const SweepArgs& a, const SweepEstimate& estimate, const Grid& g, size_t index, const fs::path& runs,
              const Image& ref, int& exitCode, SweepRuns& out) {
  const std::string name = runName(index);
  RunResult r;
  r.file = (runs / (name + ".exr")).string();
  const std::string log = (runs / (name + ".log")).string();
  const GridPoint point = gridPoint(a, g, index, r.file);
  r.values = point.values;
  r.command = point.command;
  std::fprintf(stderr, "sweep %zu/%zu: %s: estimating\n", index + 1, g.total, point.label.c_str());
  const auto t0 = std::chrono::steady_clock::now();
  const int status = runEstimateInProcess(estimate, g, point.values, r.file, log);
  r.secondsWall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (status != 0) throw Error("estimate failed for " + point.label + " (its output: " + log + ")");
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
  recordMetrics(c, test, r);
  timeRepeats(a, estimate, g, point, r);
  const std::string unit = c.set.names.empty() ? "" : analysis::unitOfChannel(c.set.names[0]);
  std::fprintf(stderr, "sweep %zu/%zu: %s: %.2f s wall, %.1f ms sampling + post-processing; RMSE %.4g%s%s\n", index + 1,
               g.total, point.label.c_str(), r.secondsWall, 1e3 * timeOf(r), r.rmse, unit.empty() ? "" : " ",
               unit.c_str());
  for (const auto& w : c.warnings) std::fprintf(stderr, "sweep %zu/%zu: warning: %s\n", index + 1, g.total, w.c_str());
  writeRunReport(a, runs, name, point, std::move(c), test, ref, r, out);
  out.results.push_back(r);
}

const std::vector<std::string>& metricNames() {
  static const std::vector<std::string> names = {"seconds_sampling",
                                                 "seconds_post",
                                                 "seconds_wall",
                                                 "rmse",
                                                 "mae",
                                                 "rel_mse",
                                                 "psnr",
                                                 "ssim",
                                                 "flip_mean",
                                                 "flip_weighted_median",
                                                 "leak_fraction_of_darkening",
                                                 "over_occlusion_fraction",
                                                 "shadow_recovery",
                                                 "rmse_sampling",
                                                 "rmse_visibility"};
  return names;
}

std::vector<double> metricValues(const RunResult& r) {
  return {r.secondsSampling,
          r.secondsPost,
          r.secondsWall,
          r.rmse,
          r.mae,
          r.relMse,
          r.psnr,
          r.ssim,
          r.flipMean,
          r.flipMedian,
          r.leak,
          r.overOcclusion,
          r.recovery,
          r.rmseSampling,
          r.rmseVisibility};
}

// sweep.csv and sweep.json: a row per run, its parameters and metrics.
void writeTables(const SweepArgs& a, const Grid& g, const std::vector<RunResult>& results) {
  const std::vector<std::string>& names = metricNames();
  std::ostringstream csv;
  csv << "run";
  for (const auto& p : g.params) csv << "," << p.name;
  for (const auto& m : names) csv << "," << m;
  csv << ",file\n";
  nlohmann::json js = {
      {"tool", versionString()},        {"reference", a.reference},       {"scene", a.scene},
      {"estimateArgs", a.estimateArgs}, {"channels", a.options.channels}, {"runs", nlohmann::json::array()}};
  for (size_t i = 0; i < results.size(); ++i) {
    const auto& r = results[i];
    csv << i;
    nlohmann::json jr = {{"run", i}, {"file", r.file}, {"command", r.command}, {"warnings", r.warnings}};
    jr["secondsRepeats"] = r.secondsRepeats;  // sampling + post-processing of each estimate (--repeats)
    jr["secondsMedian"] = timeOf(r);
    for (size_t k = 0; k < g.params.size(); ++k) {
      csv << "," << r.values[k];
      jr["params"][g.params[k].name] = r.values[k];
    }
    const auto mv = metricValues(r);
    for (size_t k = 0; k < mv.size(); ++k) {
      csv << "," << csvNumber(mv[k]);
      jr["metrics"][names[k]] = std::isfinite(mv[k]) ? nlohmann::json(mv[k]) : nlohmann::json(nullptr);
    }
    csv << "," << r.file << "\n";
    js["runs"].push_back(jr);
  }
  writeTextFileAtomic((fs::path(a.outDir) / "sweep.csv").string(), csv.str());
  writeTextFileAtomic((fs::path(a.outDir) / "sweep.json").string(), analysis::dumpJson(js) + "\n");
}

// "slots=5, paths=4": the run's parameters but the one at index skip (-1: none); "runs" where none is left.
std::string labelOf(const Grid& g, const RunResult& r, int skip) {
  std::string s;
  for (size_t k = 0; k < g.params.size(); ++k)
    if (static_cast<int>(k) != skip) s += (s.empty() ? "" : ", ") + g.params[k].name + "=" + r.values[k];
  return s.empty() ? std::string("runs") : s;
}

struct Metric {
  const char* title;
  double RunResult::*field;
};

// Error vs time only with --repeats ≥ 2: each point the median of its repeats with a bar from the fastest to the
// slowest; a single timing per run shows no spread, and on a shared machine that spread is often larger than the
// differences between runs (issue 37: 37–58 ms of noise), so without repeats the page says so instead of plotting.
std::string errorVsTimePlot(const SweepArgs& a, const Grid& g, const std::vector<RunResult>& results) {
  if (a.repeats < 2)
    return "<h2>Error vs time</h2>\n<p id=\"time-plot-note\">No time plot: one timing per run shows no spread "
           "(run the sweep with <code>--repeats 3</code> or more: each point is then the median of its repeats with "
           "a bar from the fastest to the slowest).</p>\n";
  double spread = 0, medianLo = INFINITY, medianHi = -INFINITY;
  for (const auto& r : results) {
    const auto [lo, hi] = std::minmax_element(r.secondsRepeats.begin(), r.secondsRepeats.end());
    spread = std::max(spread, *hi - *lo);
    medianLo = std::min(medianLo, timeOf(r));
    medianHi = std::max(medianHi, timeOf(r));
  }
  char verdict[320];
  std::snprintf(verdict, sizeof verdict,
                "The largest spread of one run's %d repeats is %.1f ms; the medians span %.1f ms: %s", a.repeats,
                1e3 * spread, 1e3 * (medianHi - medianLo),
                spread < medianHi - medianLo ? "the differences between runs are larger than the timing noise."
                                             : "the differences between runs are within the timing noise; do not "
                                               "rank the runs by time.");
  analysis::PlotSpec spec;
  spec.title = "RMSE vs estimate time";
  spec.xLabel = "sampling + post-processing time, s";
  spec.yLabel = "RMSE (" + a.options.channels + ")";
  spec.lines = false;
  analysis::PlotSeries s;
  s.label = "one point per run";
  s.label = "median of the repeats, bar: fastest to slowest";
  for (const auto& r : results) {
    s.x.push_back(timeOf(r));
    s.xLo.push_back(*std::min_element(r.secondsRepeats.begin(), r.secondsRepeats.end()));
    s.xHi.push_back(*std::max_element(r.secondsRepeats.begin(), r.secondsRepeats.end()));
    s.y.push_back(r.rmse);
    s.pointLabels.push_back(labelOf(g, r, -1));
  }
  spec.series.push_back(s);
  return "<h2>Error vs time</h2>\n<p id=\"time-plot-note\">" + std::string(verdict) + "</p>\n" +
         analysis::svgPlot(spec);
}

// Metric m vs parameter k, one series per combination of the other parameters.
std::string errorVsParamPlot(const Grid& g, size_t k, const Metric& m, const std::vector<RunResult>& results) {
  const SweepParam& param = g.params[k];
  analysis::PlotSpec spec;
  spec.title = std::string(m.title) + " vs " + param.name;
  spec.xLabel = param.name;
  spec.yLabel = m.title;
  if (!param.numeric) spec.xCategories = param.values;
  std::map<std::string, analysis::PlotSeries> series;
  std::vector<std::string> order;
  for (const auto& r : results) {
    const std::string key = labelOf(g, r, static_cast<int>(k));
    if (!series.count(key)) {
      order.push_back(key);
      series[key].label = key;
    }
    auto& s = series[key];
    if (param.numeric) {
      s.x.push_back(std::strtod(r.values[k].c_str(), nullptr));
    } else {
      const auto& vals = param.values;
      s.x.push_back(static_cast<double>(std::find(vals.begin(), vals.end(), r.values[k]) - vals.begin()));
    }
    s.y.push_back(r.*(m.field));
    s.pointLabels.push_back(labelOf(g, r, -1));
  }
  for (const auto& key : order) spec.series.push_back(series[key]);
  return analysis::svgPlot(spec);
}

// The plots: error vs estimate time, and error vs each parameter (RMSE, FLIP mean where FLIP ran, the leak fraction
// where the runs have one).
std::string plots(const SweepArgs& a, const Grid& g, const std::vector<RunResult>& results) {
  std::vector<Metric> metrics = {{"RMSE", &RunResult::rmse}};
  if (a.options.flip != analysis::FlipMode::Off) metrics.push_back({"FLIP mean", &RunResult::flipMean});
  if (!results.empty() && std::isfinite(results[0].leak))
    metrics.push_back({"leak (fraction of the shadow's darkening)", &RunResult::leak});
  std::ostringstream svgs;
  svgs << errorVsTimePlot(a, g, results);
  for (size_t k = 0; k < g.params.size(); ++k) {
    svgs << "<h2>Error vs " << g.params[k].name << "</h2>\n";
    for (const auto& m : metrics) svgs << errorVsParamPlot(g, k, m, results);
  }
  return svgs.str();
}

void writeSummaryPage(const SweepArgs& a, const Grid& g, const SweepRuns& runs) {
  std::ostringstream intro;
  intro << "<p>reference <code>" << analysis::htmlEscape(a.reference) << "</code>; " << g.total
        << " runs of <code>rsmref estimate " << analysis::htmlEscape(a.estimateArgs) << "</code>; " << versionString()
        << ". sweep.csv and sweep.json hold every number.</p>";
  // Each warning once, with the runs it concerns: a reference of another scene or light set concerns them all.
  std::vector<std::pair<std::string, std::vector<size_t>>> warnings;
  for (size_t i = 0; i < runs.results.size(); ++i)
    for (const auto& w : runs.results[i].warnings) {
      auto it = std::find_if(warnings.begin(), warnings.end(), [&](const auto& e) { return e.first == w; });
      if (it == warnings.end())
        warnings.push_back({w, {i}});
      else
        it->second.push_back(i);
    }
  if (!warnings.empty()) {
    intro << "<div class=\"warnings\"><b>Warnings</b><ul>";
    for (const auto& [w, list] : warnings)
      intro << "<li>" << analysis::htmlEscape(w) << " (" << list.size() << " of " << runs.results.size()
            << " runs)</li>";
    intro << "</ul></div>";
  }
  const std::string html =
      analysis::summaryHtml("rsmref sweep", intro.str(), runs.entries, a.options.mapRange, plots(a, g, runs.results));
  writeTextFileAtomic((fs::path(a.outDir) / "sweep.html").string(), html);
}

void run(SweepArgs& a, int& exitCode) {
  applyComparisonFlags(a.flags, a.options);
  const Grid grid = parseGrid(a);
  refuseOverwritingSweepInputs(a, grid.total);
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

  SweepRuns done;
  {
    const std::unique_ptr<SweepEstimate> estimate = prepareEstimate(a);
    struct ResetMemoryLimit {  // the estimates' --max-memory is theirs, as in a separate process
      ~ResetMemoryLimit() { setMemoryLimit(""); }
    } reset;
    for (size_t index = 0; index < grid.total; ++index) runPoint(a, *estimate, grid, index, runs, ref, exitCode, done);
  }
  writeTables(a, grid, done.results);
  writeSummaryPage(a, grid, done);
  std::printf("%zu runs; wrote %s, %s and %s\n", grid.total, (fs::path(a.outDir) / "sweep.csv").c_str(),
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
  cmd->add_option("--repeats", a->repeats,
                  "estimates per grid point, for the spread of its time: sweep.html plots error vs time (each point "
                  "the median, a bar from the fastest to the slowest) only with 2 or more")
      ->check(CLI::Range(1, 100))
      ->default_val(1);
  cmd->add_option("--estimate-args", a->estimateArgs,
                  "further `rsmref estimate` arguments for every run, as one string split as a shell splits "
                  "words (e.g. \"--resolution 256x256 --setup 'my scenes/s.json'\")");
  cmd->add_flag("--strict", a->options.strict,
                "a difference between a run's and the reference's headers (scene, lights, camera, kernel, quantity) "
                "stops the sweep (exit 3), as `rsmref compare --strict`");
  CLI::Option* maskOption = addComparisonOptions(*cmd, a->options, a->flags);
  cmd->callback([a, maskOption, &exitCode]() {
    a->options.maskChannelRequired = maskOption->count() > 0;
    run(*a, exitCode);
  });
}

CommandRegistrar reg(60, &registerSweep);

}  // namespace

}  // namespace rsmref::cli
