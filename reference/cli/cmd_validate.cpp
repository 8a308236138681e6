// rsmref validate --port DIR [--golden DIR | SCENE]: checks a GPU port's stage dumps against the golden stages,
// in pipeline order, as docs/port-contract.md ("Validation") describes. Exit codes (like idiff): 0 pass, 1 warn,
// 2 fail, 3 size/channel/parameter mismatch, 4 unreadable input; any other error 1 with a message.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "common/analysis/compare.h"
#include "common/core/json_text.h"
#include "common/analysis/error_maps.h"
#include "common/analysis/statistical.h"
#include "common/analysis/validate.h"
#include "common/core/channels.h"
#include "common/core/error.h"
#include "common/core/version.h"
#include "common/estimate/golden.h"
#include "common/estimate/golden_seeds.h"
#include "common/estimate/replay.h"
#include "reference/cli/commands.h"
#include "reference/cli/golden_seed_set.h"
#include "reference/cli/options.h"

namespace rsmref::cli {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace rsmref::analysis;

constexpr int kExitMismatch = 3;
constexpr int kExitUnreadable = 4;

struct ValidateArgs {
  std::string port, golden, outDir, thresholdsFile;
  SceneOptions scene;
  bool statistical = false, noMaps = false;
  int tileSize = 8;
  double alpha = 0.01;
  int seeds = 8;  // golden seeds regenerated with SCENE (--statistical)
  std::vector<std::string> warn, fail, hardfail, failpercent, warnpercent, allowfailures;
};

[[noreturn]] void fail(int& exitCode, int code, const std::string& message) {
  exitCode = code;
  throw Error(message);
}

// A manifest or thresholds file: a few kilobytes; 1 MiB bounds the parser's memory (a JSON value costs tens of
// bytes per input byte).
constexpr uint64_t kMaxSmallJsonBytes = uint64_t(1) << 20;

json readJsonFile(const std::string& path, const std::string& what, int& exitCode) {
  std::string text;
  try {
    text = readRegularFile(path, kMaxSmallJsonBytes, what);
  } catch (const InputError&) {
    exitCode = kExitUnreadable;
    throw;
  }
  try {
    return parseJsonUniqueKeys(text);
  } catch (const DuplicateJsonKey& e) {
    fail(exitCode, kExitUnreadable, path + ": " + e.what());
  } catch (const json::exception& e) {
    fail(exitCode, kExitUnreadable, path + ": is not valid JSON (" + std::string(e.what()) + ")");
  }
}

struct StageSet {
  std::string dir;
  json manifest;  // null when absent
  std::map<int, Image> images;
  std::string file(int i) const { return (fs::path(dir) / (std::string(kGoldenStageNames[i]) + ".exr")).string(); }
  // The parameters the set states: manifest "params", else rsmref:params of its first image; null when none.
  json params(int& exitCode) const {
    if (manifest.is_object() && manifest.contains("params")) return manifest["params"];
    for (const auto& [i, img] : images) {
      auto it = img.strings.find(channels::kAttrParams);
      if (it == img.strings.end()) continue;
      try {
        return json::parse(it->second);
      } catch (const json::exception&) {
        fail(exitCode, kExitUnreadable, file(i) + ": header " + channels::kAttrParams + " is not valid JSON");
      }
    }
    return nullptr;
  }
};

StageSet readStageSet(const std::string& dir, const std::vector<int>& wanted, bool allRequired, int& exitCode) {
  StageSet s;
  s.dir = dir;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) fail(exitCode, kExitUnreadable, dir + ": is not a readable folder");
  const std::string manifestPath = (fs::path(dir) / kGoldenManifestName).string();
  if (fs::exists(manifestPath, ec)) s.manifest = readJsonFile(manifestPath, "manifest", exitCode);
  for (int i : wanted) {
    const std::string path = s.file(i);
    if (!fs::exists(path, ec)) {
      if (allRequired) fail(exitCode, kExitUnreadable, path + ": missing (the port dumped this stage)");
      continue;
    }
    try {
      s.images.emplace(i, readStageDump(path));
    } catch (const InputError& e) {
      fail(exitCode, kExitUnreadable, e.what());
    }
  }
  return s;
}

// Every golden file read must carry the pixels its manifest lists (docs/port-contract.md §16): a golden edited,
// replaced or damaged after `rsmref golden` wrote it is refused, naming the file.
void verifyGoldenChecksums(const StageSet& golden, int& exitCode) {
  if (golden.manifest.is_null())
    fail(exitCode, kExitUnreadable,
         (fs::path(golden.dir) / kGoldenManifestName).string() + ": missing (a golden set lists its files' checksums)");
  for (const auto& [i, img] : golden.images) {
    const std::string problem = goldenChecksumProblem(golden.manifest, std::string(kGoldenStageNames[i]) + ".exr", img);
    if (!problem.empty()) fail(exitCode, kExitUnreadable, golden.file(i) + ": " + problem);
  }
}

// The parameters of a set with the defaults filled in (§16: keys a port leaves out take the defaults, in both
// modes); the defaulted keys are appended to `defaulted`. Unknown keys or bad values: exit 3.
json completedParams(const json& params, const std::string& file, std::vector<std::string>& defaulted, int& exitCode) {
  try {
    return completeGoldenParams(params, file, defaulted);
  } catch (const InputError& e) {
    fail(exitCode, kExitMismatch, e.what());
  }
}

// Algorithms 3 and 5 + 6 give identical bits (§7): a branchless port is compared with an improved golden.
json comparableParams(json p) {
  if (p.is_object() && p.value("mlbVariant", "") == "branchless") p["mlbVariant"] = "improved";
  return p;
}

std::string joined(const std::vector<std::string>& v) {
  std::string out;
  for (const std::string& s : v) out += (out.empty() ? "" : ", ") + s;
  return out;
}

// "V" applies to every metric; "STAGE=V" to every metric of a stage; "STAGE.METRIC=V" to one.
void applyFlag(ThresholdTable& table, const std::vector<std::string>& specs, const std::string& flag,
               void (*set)(Thresholds&, double)) {
  for (const std::string& spec : specs) {
    const size_t eq = spec.find('=');
    const std::string target = eq == std::string::npos ? "" : spec.substr(0, eq);
    const std::string value = eq == std::string::npos ? spec : spec.substr(eq + 1);
    double v;
    try {
      size_t used = 0;
      v = value == "inf" ? std::numeric_limits<double>::infinity() : std::stod(value, &used);
      if (value != "inf" && used != value.size()) throw std::invalid_argument(value);
    } catch (const std::exception&) {
      throw Error(flag + " " + spec + ": '" + value + "' is not a number");
    }
    if (!(v >= 0)) throw Error(flag + " " + spec + ": must be >= 0");
    const size_t dot = target.find('.');
    const std::string stage = target.substr(0, dot), metric = dot == std::string::npos ? "" : target.substr(dot + 1);
    if (!stage.empty() && !table.count(stage)) throw Error(flag + " " + spec + ": unknown stage '" + stage + "'");
    bool any = false;
    for (auto& [sname, metrics] : table)
      for (auto& [mname, t] : metrics)
        if ((stage.empty() || sname == stage) && (metric.empty() || mname == metric)) {
          set(t, v);
          any = true;
        }
    if (!any) throw Error(flag + " " + spec + ": stage '" + stage + "' has no metric '" + metric + "'");
  }
}

int resolutionFromPort(const StageSet& port, int which) {
  const json& m = port.manifest;
  if (m.is_object() && m.contains("setup") && m["setup"].contains("camera")) {
    const json& c = m["setup"]["camera"];
    const char* key = which == 0 ? "width" : "height";
    if (c.contains(key) && c[key].is_number_integer()) return c[key].get<int>();
  }
  for (int i : {1, 3, 4}) {  // stages at the G-buffer resolution
    auto it = port.images.find(i);
    if (it != port.images.end()) return which == 0 ? it->second.width : it->second.height;
  }
  return 64;
}

// The parameters the replay runs with: the port's (or, when it states none, the golden's), completed.
GoldenParams replayParamsFrom(const json& params, const std::string& dir, int& exitCode) {
  if (params.is_null()) return GoldenParams{};
  try {
    return goldenParamsFromJson(params, dir + "/" + kGoldenManifestName);
  } catch (const InputError& e) {
    fail(exitCode, kExitMismatch, e.what());
  }
}

// The replay (estimate/replay.h) of the port's estimator stages: each from the port's earlier stages where it
// dumped them, else the golden's, with the golden's light-view matrices.
std::map<int, Image> replayed(const StageSet& port, const std::map<int, Image>& golden, const std::string& goldenDir,
                              const Light& light, const GoldenParams& params, int& exitCode) {
  auto source = [&](int i, std::string& file) -> const Image* {
    auto it = port.images.find(i);
    if (it != port.images.end()) {
      file = port.file(i);
      return &it->second;
    }
    auto g = golden.find(i);
    file = (goldenDir.empty() ? std::string("the regenerated golden ") : goldenDir + "/") + kGoldenStageNames[i] + ".exr";
    return g == golden.end() ? nullptr : &g->second;
  };
  ReplaySources s;
  s.rsm = source(0, s.rsmFile);
  s.gbuffer = source(1, s.gbufferFile);
  s.indirectRaw = source(2, s.indirectRawFile);
  s.indirect = source(3, s.indirectFile);
  auto g = golden.find(0);
  s.lightView = g == golden.end() ? nullptr : &g->second;
  auto gb = golden.find(1);
  s.cameraView = gb == golden.end() ? nullptr : &gb->second;
  std::set<int> wanted;  // only the stages the port dumped are compared with a replay
  for (int i : {2, 3, 4})
    if (port.images.count(i)) wanted.insert(i);
  try {
    return replayStages(s, light, params, wanted);
  } catch (const InputError& e) {
    fail(exitCode, kExitMismatch, e.what());
  }
}

std::string mapName(const StageResult& s, const MetricResult& m) {
  return s.name + "_" + m.name + (m.against == "replay" ? "_replay" : "") + ".png";
}

void writeMap(const std::string& dir, const StageResult& s, const MetricResult& m) {
  const double hi = std::isfinite(m.thresholds.fail) && m.thresholds.fail > 0 ? m.thresholds.fail
                                                                                : std::max(m.worst, 1e-30);
  MapLegend legend;
  legend.title = s.name + " " + m.name + " error, " + m.unit;
  legend.lo = 0;
  legend.hi = hi;
  legend.note = "bright = at or over the fail threshold";
  const Rgb8Image img = renderErrorMap(m.error, s.width, s.height, m.compared, MapKind::Magma, legend);
  writeRgbPng((fs::path(dir) / mapName(s, m)).string(), img);
}

// A golden file beside the stages (--statistical: indirect_raw_seeds.exr, gbuffer.exr), checked against the
// manifest's checksum; nullopt when the set has no such file.
std::optional<Image> readGoldenExtra(const std::string& dir, const std::string& name, const json& manifest,
                                     int& exitCode) {
  const std::string path = (fs::path(dir) / name).string();
  std::error_code ec;
  if (!fs::exists(path, ec)) return std::nullopt;
  Image img;
  try {
    img = readStageDump(path);
  } catch (const InputError& e) {
    fail(exitCode, kExitUnreadable, e.what());
  }
  const std::string problem = goldenChecksumProblem(manifest, name, img);
  if (!problem.empty()) fail(exitCode, kExitUnreadable, path + ": " + problem);
  return img;
}

// The golden side of --statistical: K seeds' per-pixel mean and variance, and the G-buffer (materials).
struct StatisticalGolden {
  std::optional<Image> seedStats, gbuffer;
  json seeds;  // the manifest's "seeds" (image means of indirect and final); null when none
};

// --statistical's judgement of indirect_raw (docs/port-contract.md §18). Seeds of another size: exit 3.
StatisticalReport statisticalJudgement(const Image& portRaw, const Image& goldenRaw, const StatisticalGolden& g,
                                       const std::map<int, Image>& port, const ValidateArgs& a, int& exitCode) {
  StatisticalOptions o;
  o.alpha = a.alpha;
  o.tileSize = a.tileSize;
  MaterialLabels materials;
  if (g.gbuffer && g.gbuffer->hasChannel(channels::rgb(channels::kAlbedo)[0]))
    materials = materialLabelsFromAlbedo(albedoAtIndirectPixels(*g.gbuffer, goldenRaw.width, goldenRaw.height),
                                         validityMask(portRaw, goldenRaw, channels::kMask), o);
  try {
    return statisticalValidate(portRaw, goldenRaw, g.seedStats ? &*g.seedStats : nullptr, materials, o,
                               stageMeans(g.seeds, port));
  } catch (const Error& e) {
    fail(exitCode, kExitMismatch, e.what());
  }
}

void run(ValidateArgs& a, int& exitCode) {
  // Thresholds first: a bad flag or file is reported before anything heavy runs.
  ThresholdTable table = thresholdTable();
  if (!a.thresholdsFile.empty()) {
    const json tj = readJsonFile(a.thresholdsFile, "thresholds file", exitCode);
    try {
      applyThresholdOverrides(table, tj, a.thresholdsFile);
    } catch (const InputError& e) {
      fail(exitCode, kExitUnreadable, e.what());
    }
    if (tj.contains("statistical") && tj["statistical"].is_object()) {
      const json& st = tj["statistical"];
      if (st.contains("alpha") && st["alpha"].is_number()) a.alpha = st["alpha"].get<double>();
      if (st.contains("tileSize") && st["tileSize"].is_number_integer()) a.tileSize = st["tileSize"].get<int>();
    }
  }
  applyFlag(table, a.warn, "--warn", [](Thresholds& t, double v) { t.warn = v; });
  applyFlag(table, a.fail, "--fail", [](Thresholds& t, double v) { t.fail = v; });
  applyFlag(table, a.hardfail, "--hardfail", [](Thresholds& t, double v) { t.hardFail = v; });
  applyFlag(table, a.failpercent, "--failpercent", [](Thresholds& t, double v) { t.failPercent = v; });
  applyFlag(table, a.warnpercent, "--warnpercent", [](Thresholds& t, double v) { t.warnPercent = v; });
  applyFlag(table, a.allowfailures, "--allowfailures",
            [](Thresholds& t, double v) { t.allowFailures = static_cast<int64_t>(std::min(v, 9e18)); });
  if (!(a.alpha > 0 && a.alpha < 1)) throw Error("--alpha must be in (0, 1)");
  if (a.tileSize < 2 || a.tileSize > 4096) throw Error("--tile-size must be in [2, 4096]");
  if (a.seeds != 0 && (a.seeds < 2 || a.seeds > 1024)) throw Error("--seeds must be 0 or in [2, 1024]");

  // Every file this command may write, against every file it may read, before anything is read.
  const std::string outDir = a.outDir.empty() ? (fs::path(a.port) / "validate").string() : a.outDir;
  std::vector<std::string> outputs = {(fs::path(outDir) / "validate.json").string(),
                                      (fs::path(outDir) / "indirect_raw_tiles.png").string()};
  for (const StageSpec& s : contractStages())
    for (const MetricSpec& m : s.metrics)
      for (const char* suffix : {"", "_replay"})
        outputs.push_back((fs::path(outDir) / (s.name + "_" + m.name + suffix + ".png")).string());
  std::vector<std::string> inputs = {a.thresholdsFile, a.scene.setup, a.scene.scene};
  for (const std::string& dir : {a.port, a.golden}) {
    if (dir.empty()) continue;
    inputs.push_back((fs::path(dir) / kGoldenManifestName).string());
    for (int i = 0; i < kGoldenStageCount; ++i)
      inputs.push_back((fs::path(dir) / (std::string(kGoldenStageNames[i]) + ".exr")).string());
    inputs.push_back((fs::path(dir) / kGoldenSeedsFile).string());
  }
  refuseOverwritingInputs("validate", outputs, inputs);
  requireWritableOutputFolder("validate", outDir);

  std::vector<int> all;
  for (int i = 0; i < kGoldenStageCount; ++i) all.push_back(i);
  const StageSet port = readStageSet(a.port, all, false, exitCode);
  if (port.images.empty())
    fail(exitCode, kExitUnreadable,
         a.port + ": holds none of rsm.exr, gbuffer.exr, indirect_raw.exr, indirect.exr, final.exr");
  std::vector<int> present;
  for (const auto& [i, img] : port.images) present.push_back(i);
  json portStated = port.params(exitCode);
  std::vector<std::string> notes;
  // A size the port's own rsm.exr shows is what it used, not the default (§16).
  if (portStated.is_object() && !portStated.contains("rsmSize") && port.images.count(0) &&
      port.images.at(0).width == port.images.at(0).height) {
    portStated["rsmSize"] = port.images.at(0).width;
    notes.push_back("rsmSize " + std::to_string(port.images.at(0).width) + " taken from the port's rsm.exr");
  }
  std::vector<std::string> portDefaulted;
  const json portParams = portStated.is_null()
                              ? json(nullptr)
                              : completedParams(portStated, a.port + "/" + kGoldenManifestName, portDefaulted, exitCode);
  if (a.statistical && !port.images.count(2))
    fail(exitCode, kExitMismatch,
         a.port + ": --statistical compares indirect_raw.exr (unblurred, independent noise per pixel), which is missing");

  std::map<int, Image> golden;
  StatisticalGolden statGolden;
  std::optional<GoldenParams> replayParams;
  std::optional<Light> replayLight;
  std::string goldenSource;
  // Storage precision is an expected difference (docs/port-contract.md, "Tolerances"): an fp16 port is checked
  // against the fp32 golden within the tolerances, never refused. --statistical ignores the seed.
  std::vector<std::string> ignore = {"precision"};
  if (a.statistical) ignore.push_back("seed");
  if (!portDefaulted.empty())
    notes.push_back("the port's parameters leave out " + std::to_string(portDefaulted.size()) +
                    " keys, which take the contract's defaults: " + joined(portDefaulted));
  const std::string portPrecision = portParams.is_object() ? portParams.value("precision", "fp32") : "fp32";
  std::string goldenPrecision = "fp32";
  if (!a.golden.empty()) {
    StageSet g = readStageSet(a.golden, all, true, exitCode);  // every stage: the replay reads its rsm and gbuffer
    verifyGoldenChecksums(g, exitCode);
    const json goldenStated = g.params(exitCode);
    std::vector<std::string> goldenDefaulted;
    const json goldenParams = goldenStated.is_null() ? json(nullptr)
                                                     : completedParams(goldenStated, g.dir + "/" + kGoldenManifestName,
                                                                       goldenDefaulted, exitCode);
    if (goldenParams.is_object()) goldenPrecision = goldenParams.value("precision", "fp32");
    replayParams = replayParamsFrom(portParams.is_null() ? goldenParams : portParams, g.dir, exitCode);
    if (g.manifest.is_object() && g.manifest.contains("setup")) {
      Camera camera;
      try {
        setupFromJson(g.manifest["setup"], g.dir + "/" + kGoldenManifestName, camera, replayLight.emplace());
      } catch (const InputError& e) {
        fail(exitCode, kExitUnreadable, e.what());
      }
    }
    if (portParams.is_null()) {
      notes.push_back("the port states no parameters; assumed the golden set's");
      goldenPrecision = portPrecision;
    } else if (!goldenParams.is_null()) {
      json portCompared = comparableParams(portParams), goldenCompared = comparableParams(goldenParams);
      // An absent shadowBias is the scene's default, which the golden recorded resolved.
      if (!portCompared.contains("shadowBias") && goldenCompared.contains("shadowBias"))
        portCompared["shadowBias"] = goldenCompared["shadowBias"];
      if (portParams.value("mlbVariant", "") != goldenParams.value("mlbVariant", ""))
        notes.push_back("mlbVariant " + portParams.value("mlbVariant", "") + " vs " +
                        goldenParams.value("mlbVariant", "") + ": identical bits by the contract (§7)");
      const auto diffs = differingParams(portCompared, goldenCompared, ignore);
      if (!diffs.empty())
        fail(exitCode, kExitMismatch, "parameter mismatch, port vs golden: " + diffs.front() +
                                          (diffs.size() > 1 ? " (and " + std::to_string(diffs.size() - 1) + " more)" : ""));
    }
    if (port.manifest.is_object() && port.manifest.contains("setup") && g.manifest.is_object() &&
        g.manifest.contains("setup")) {
      const auto diffs = differingParams(port.manifest["setup"], g.manifest["setup"]);
      if (!diffs.empty()) fail(exitCode, kExitMismatch, "setup mismatch, port vs golden: setup." + diffs.front());
    }
    if (a.statistical) {
      statGolden.seedStats = readGoldenExtra(a.golden, kGoldenSeedsFile, g.manifest, exitCode);
      statGolden.gbuffer = readGoldenExtra(a.golden, "gbuffer.exr", g.manifest, exitCode);
      if (statGolden.seedStats && g.manifest.contains("seeds")) statGolden.seeds = g.manifest["seeds"];
      if (!statGolden.seedStats)
        notes.push_back("the golden set has no " + kGoldenSeedsFile +
                        ": variances from the paired differences (`rsmref golden --seeds K` writes it)");
    }
    golden = std::move(g.images);
    goldenSource = a.golden;
  } else {
    GoldenParams params;
    // Regenerated with the port's parameters, its precision included (§17): an fp16 port is checked against
    // rsmref's fp16 pipeline, decision by decision.
    goldenPrecision = portPrecision;
    if (portParams.is_null()) {
      notes.push_back("the port states no parameters; regenerated with the defaults");
    } else {
      try {
        params = goldenParamsFromJson(portParams, a.port + "/" + kGoldenManifestName);
      } catch (const InputError& e) {
        fail(exitCode, kExitMismatch, e.what());
      }
    }
    const uint32_t portSeed = params.estimate.seed;
    if (a.statistical) params.estimate.seed = goldenSeed(portSeed, 0);
    LoadedScene loaded = loadScene(a.scene);
    refuseOverwritingInputs("validate", outputs, sceneInputs(loaded, a.scene));
    if (a.scene.resolution.empty()) {
      loaded.camera.width = resolutionFromPort(port, 0);
      loaded.camera.height = resolutionFromPort(port, 1);
    }
    if (port.manifest.is_object() && port.manifest.contains("setup")) {
      const auto diffs = differingParams(port.manifest["setup"], setupToJson(loaded.camera, loaded.light));
      if (!diffs.empty()) fail(exitCode, kExitMismatch, "setup mismatch, port vs " + loaded.scenePath + ": setup." + diffs.front());
    }
    {
      MemoryEstimate m = pipelineMemory(loaded, params.rsmSize, kBytesPerCameraPixelGolden);
      const double s = std::max(0.0f, params.estimate.indirectScale);
      m.add("indirect buffer", std::ceil(loaded.camera.width * s) * std::ceil(loaded.camera.height * s),
            kBytesPerIndirectPixel);
      m.require("validate");
    }
    GoldenStages stages = renderGoldenStages(loaded.scene, loaded.camera, loaded.light, params);
    if (a.statistical) {
      statGolden.gbuffer = stages.gbuffer;
      if (a.seeds >= 2) {
        const GoldenSeedSet set = renderGoldenSeedSet(loaded, params, portSeed, a.seeds);
        statGolden.seedStats = set.stats;
        statGolden.seeds = seedSetJson(set);
      }
    }
    for (int i : all) golden[i] = std::move(stages.stage(i));
    replayParams = params;
    replayLight = loaded.light;
    goldenSource = loaded.scenePath + " (regenerated)";
  }

  // Decision-level judgement (§17) needs the contract's random numbers and the same storage precision on both
  // sides; an fp16 port against an fp32 golden rounds positions into other texels and slots by design.
  const bool decisions = !a.statistical && portPrecision == goldenPrecision;
  if (a.statistical)
    notes.push_back("indirect_raw judged by mean tests over the image, materials, depth bands and tiles, indirect "
                    "and final by their image means against the golden seeds' (--statistical, Holm over the family)");
  else if (decisions)
    notes.push_back("indirect_raw judged by decisions: its sums (samples = E_ind_novis, decisions = E_ind) must "
                    "match beyond float rounding in all but a few pixels; indirect and final with allowances");
  else
    notes.push_back("indirect_raw judged with allowances: the port stores " + portPrecision + ", the golden " +
                    goldenPrecision + " (the contract's fp16 tolerances); indirect and final with allowances");
  const bool halfStorage = portPrecision == "fp16" || goldenPrecision == "fp16";
  if (halfStorage)
    notes.push_back("fp16 storage: each value's difference is reduced by one half ulp before it is judged (§17)");
  std::map<int, Image> replay;
  if (!a.statistical && replayParams && replayLight) {
    replay = replayed(port, golden, a.golden, *replayLight, *replayParams, exitCode);
    if (!replay.empty())
      notes.push_back("indirect_raw, indirect and final also compared with the replay (vs replay): rsmref's stage "
                      "computed from the port's own earlier stages; a pixel that differs from the golden but matches "
                      "the replay is upstream (counts toward the failure allowance, not toward a warning)");
  }
  const auto& specs = contractStages();
  std::vector<StageResult> results;
  std::optional<StatisticalReport> stat;
  for (int i = 0; i < kGoldenStageCount; ++i) {
    StageResult s;
    s.name = specs[i].name;
    auto it = port.images.find(i);
    if (it == port.images.end()) {
      results.push_back(s);
      continue;
    }
    const std::string goldenFile = a.golden.empty() ? goldenSource : (fs::path(a.golden) / (s.name + ".exr")).string();
    try {
      checkStageComparable(it->second, port.file(i), golden.at(i), goldenFile, specs[i]);
    } catch (const MismatchError& e) {
      fail(exitCode, kExitMismatch, e.what());
    }
    if (a.statistical && i >= 2) {
      if (i == 2) {
        stat = statisticalJudgement(it->second, golden.at(i), statGolden, port.images, a, exitCode);
        s.verdict = stat->verdict;
        s.width = golden.at(i).width;
        s.height = golden.at(i).height;
        double minP = 1;
        for (const RegionTest& t : stat->tests) minP = std::min(minP, t.p);
        char buf[160];
        std::snprintf(buf, sizeof buf, "mean tests: %d of %zu rejected (Holm, alpha %g), min p %.3g", stat->rejected,
                      stat->tests.size(), stat->options.alpha, minP);
        s.note = buf;
      } else if (const RegionTest* t = stat ? stat->find("stage", s.name) : nullptr) {
        s.verdict = t->rejected ? Verdict::Fail : Verdict::Pass;
        s.width = golden.at(i).width;
        s.height = golden.at(i).height;
        char buf[160];
        std::snprintf(buf, sizeof buf, "image mean %+.2f %% vs %lld golden seeds, p %.3g", 100 * t->meanDiff / t->meanGolden,
                      static_cast<long long>(t->n), t->p);
        s.note = buf;
      } else {
        s.note = "not compared texel by texel (--statistical; the golden has no seed means)";
      }
      results.push_back(s);
      continue;
    }
    const Judgement judgement =
        decisions && hasDecisionMetrics(specs[i]) ? Judgement::Decisions : Judgement::Allowance;
    auto rp = replay.find(i);
    if (rp == replay.end()) {
      results.push_back(compareStage(it->second, golden.at(i), specs[i], table, judgement, halfStorage));
      // The rasterization stages (§17): a differing pixel on a geometric edge of the golden may show the other
      // surface (subpixel snapping); it counts toward the failure allowance, not toward a warning.
      if (i < 2) excuseEdgePixels(results.back(), rasterEdgePixels(golden.at(i)));
      continue;
    }
    try {
      checkStageComparable(it->second, port.file(i), rp->second, "the replay", specs[i]);
    } catch (const MismatchError& e) {
      fail(exitCode, kExitMismatch, e.what());
    }
    // The replay has the port's precision and random numbers: its deterministic stage is judged by decisions.
    const Judgement replayJudgement = hasDecisionMetrics(specs[i]) ? Judgement::Decisions : Judgement::Allowance;
    results.push_back(compareStageWithReplay(it->second, golden.at(i), rp->second, specs[i], table, judgement,
                                             replayJudgement, halfStorage));
  }
  const std::string blamed = assignBlame(results);

  std::error_code ec;
  fs::create_directories(outDir, ec);
  if (ec) throw Error(outDir + ": cannot create the folder (" + ec.message() + ")");
  std::vector<std::string> maps;
  if (!a.noMaps)
    for (const StageResult& s : results)
      for (const MetricResult& m : s.metrics)
        if (m.verdict == Verdict::Fail) {
          writeMap(outDir, s, m);
          maps.push_back(mapName(s, m));
        }

  if (!a.noMaps && stat && stat->rejected > 0) {
    // −log10 p of each tile, scaled so that the strictest Holm level α/m is the top of the colour bar.
    const StageResult& s = results[2];
    std::vector<double> v(static_cast<size_t>(s.width) * s.height, 0.0);
    std::vector<uint8_t> shown(v.size(), 0);
    for (const RegionTest& t : stat->tests)
      if (t.family == "tile")
        for (int y = t.y0; y < t.y1; ++y)
          for (int x = t.x0; x < t.x1; ++x) {
            const size_t p = static_cast<size_t>(y) * s.width + x;
            shown[p] = 1;
            v[p] = -std::log10(std::max(t.p, 1e-300));
          }
    MapLegend legend;
    legend.title = "indirect_raw tile test, -log10 p";
    legend.hi = -std::log10(stat->bonferroniLevel);
    legend.note = "bright = below alpha/m (rejected at any Holm rank)";
    writeRgbPng((fs::path(outDir) / "indirect_raw_tiles.png").string(),
                renderErrorMap(v, s.width, s.height, shown, MapKind::Magma, legend));
    maps.push_back("indirect_raw_tiles.png");
  }

  std::printf("validate %s against %s%s\n", a.port.c_str(), goldenSource.c_str(), a.statistical ? " (statistical)" : "");
  for (const std::string& n : notes) std::printf("note: %s\n", n.c_str());
  std::fputs(validateTable(results).c_str(), stdout);
  if (stat) std::fputs(statisticalReportText(*stat).c_str(), stdout);
  const int code = exitCodeFor(results);
  if (!blamed.empty()) std::printf("first failing stage: %s (later stages are downstream of it)\n", blamed.c_str());
  std::printf("verdict: %s\n", code == 0 ? "PASS" : code == 1 ? "WARN" : "FAIL");

  json j;
  j["rsmref"] = {{"version", versionString()}, {"commit", gitCommit()}};
  j["port"] = a.port;
  j["golden"] = goldenSource;
  j["statistical"] = a.statistical;
  j["params"] = portParams;
  j["notes"] = notes;
  json stages = json::array();
  for (const StageResult& s : results) stages.push_back(stageJson(s));
  j["stages"] = stages;
  if (stat) j["statisticalTest"] = statisticalReportJson(*stat);
  j["firstFailingStage"] = blamed.empty() ? json(nullptr) : json(blamed);
  j["errorMaps"] = maps;
  j["verdict"] = code == 0 ? "PASS" : code == 1 ? "WARN" : "FAIL";
  j["exitCode"] = code;
  writeTextFileAtomic((fs::path(outDir) / "validate.json").string(), jsonText(j, 2) + "\n");
  exitCode = code;
}

void registerValidate(CLI::App& app, int& exitCode) {
  auto a = std::make_shared<ValidateArgs>();
  CLI::App* cmd = app.add_subcommand(
      "validate",
      "Check a GPU port's stage dumps (docs/port-contract.md) against the golden stages, stage by stage; "
      "exit 0 pass, 1 warn, 2 fail, 3 size/channel/parameter mismatch, 4 unreadable input");
  cmd->add_option("--port", a->port, "Folder with the port's dumps (any of rsm.exr, gbuffer.exr, indirect_raw.exr, "
                                      "indirect.exr, final.exr) and its manifest.json")
      ->required();
  cmd->add_option("--golden", a->golden, "Golden folder written by `rsmref golden` (else the golden stages are "
                                          "regenerated from SCENE with the port's parameters)");
  addSceneOptions(*cmd, a->scene);
  cmd->add_option("-o,--out", a->outDir, "Output folder for validate.json and error maps (default PORT/validate)");
  cmd->add_option("--thresholds", a->thresholdsFile,
                  "JSON file of per-stage, per-metric thresholds {stage: {metric: {warn, fail, failpercent, "
                  "warnpercent, hardfail, allowfailures}}, \"statistical\": {alpha, tileSize}}");
  const std::string g = "Thresholds (VALUE for every metric, STAGE=VALUE or STAGE.METRIC=VALUE; repeatable)";
  cmd->add_option("--warn", a->warn, "Warning threshold of the per-pixel error")->group(g);
  cmd->add_option("--fail", a->fail, "Failure threshold of the per-pixel error")->group(g);
  cmd->add_option("--hardfail", a->hardfail, "Fail if any one pixel's error exceeds this")->group(g);
  cmd->add_option("--failpercent", a->failpercent, "Allow this percentage of failing pixels")->group(g);
  cmd->add_option("--warnpercent", a->warnpercent, "Allow this percentage of warning pixels")->group(g);
  cmd->add_option("--allowfailures", a->allowfailures, "Allow this number of failing pixels")->group(g);
  cmd->add_flag("--statistical", a->statistical,
                "The port uses other random numbers: compare rsm/gbuffer texel by texel and indirect_raw by mean tests "
                "over the image, materials, depth bands and tiles (Holm over the family; docs/port-contract.md §18)");
  cmd->add_option("--tile-size", a->tileSize, "Tile size of --statistical, pixels")->default_val(8);
  cmd->add_option("--alpha", a->alpha, "Family-wise false-alarm rate of --statistical over all its tests")
      ->default_val(0.01);
  cmd->add_option("--seeds", a->seeds,
                  "--statistical with SCENE: seeds of the regenerated golden that estimate the per-pixel variance "
                  "(0: paired differences); with --golden the set's indirect_raw_seeds.exr is used")
      ->default_val(8);
  cmd->add_flag("--no-maps", a->noMaps, "Do not write error maps of failing stages");
  cmd->callback([a, &exitCode]() { run(*a, exitCode); });
}

CommandRegistrar reg(80, &registerValidate);

}  // namespace
}  // namespace rsmref::cli
