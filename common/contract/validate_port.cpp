#include <OpenImageIO/strutil.h>

#include "common/contract/validate_port.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <set>
#include <utility>

#include "common/analysis/compare.h"
#include "common/analysis/error_maps.h"
#include "common/contract/golden_seeds.h"
#include "common/contract/golden_set.h"
#include "common/contract/manifest.h"
#include "common/contract/replay.h"
#include "common/contract/seed_set.h"
#include "common/contract/stages.h"
#include "common/contract/validate_page.h"
#include "common/contract/thresholds.h"
#include "common/core/channels.h"
#include "common/core/files.h"
#include "common/core/json_text.h"
#include "common/core/version.h"

namespace rsmref {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace rsmref::analysis;

namespace {

[[noreturn]] void fail(int code, const std::string& message) { throw ValidateError(code, message); }

// A manifest or thresholds file: a few kilobytes; 1 MiB bounds the parser's memory (a JSON value costs tens of
// bytes per input byte).
constexpr uint64_t kMaxSmallJsonBytes = uint64_t(1) << 20;

json readJsonFile(const std::string& path, const std::string& what) {
  std::string text;
  try {
    text = readRegularFile(path, kMaxSmallJsonBytes, what);
  } catch (const InputError& e) {
    fail(kExitUnreadable, e.what());
  }
  try {
    return parseJsonUniqueKeys(text);
  } catch (const DuplicateJsonKey& e) {
    fail(kExitUnreadable, path + ": " + e.what());
  } catch (const json::exception& e) {
    fail(kExitUnreadable, path + ": is not valid JSON (" + std::string(e.what()) + ")");
  }
}

bool isRasterStage(StageId id) { return id == StageId::Rsm || id == StageId::GBuffer; }

struct StageSet {
  std::string dir;
  json manifest;  // null when absent
  std::map<StageId, Image> images;
  std::string file(StageId id) const { return (fs::path(dir) / contractStage(id).file()).string(); }
  std::string manifestFile() const { return dir + "/" + kGoldenManifestName; }
  // The parameters the set states: manifest "params", else rsmref:params of its first image; null when none.
  json params() const {
    if (manifest.is_object() && manifest.contains("params")) return manifest["params"];
    for (const auto& [id, img] : images) {
      auto it = img.strings.find(channels::kAttrParams);
      if (it == img.strings.end()) continue;
      try {
        return json::parse(it->second);
      } catch (const json::exception&) {
        fail(kExitUnreadable, file(id) + ": header " + channels::kAttrParams + " is not valid JSON");
      }
    }
    return nullptr;
  }
};

StageSet readStageSet(const std::string& dir, bool allRequired) {
  StageSet s;
  s.dir = dir;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) fail(kExitUnreadable, dir + ": is not a readable folder");
  const std::string manifestPath = (fs::path(dir) / kGoldenManifestName).string();
  const bool hasManifest = fs::exists(manifestPath, ec);
  if (hasManifest) s.manifest = readJsonFile(manifestPath, "manifest");
  // Anything else would be read as "no parameters stated", every default (issue 35: a manifest of [] passed;
  // null, found by scripts/hardening-round3, passed as if there were no manifest).
  if (hasManifest && !s.manifest.is_object())
    fail(kExitUnreadable, manifestPath + ": a manifest is a JSON object ({\"params\": {...}, ...}), not " +
                              std::string(s.manifest.type_name() == std::string("array") ? "an " : "a ") +
                              s.manifest.type_name());
  if (s.manifest.is_object() && s.manifest.contains("params") && !s.manifest["params"].is_object())
    fail(kExitUnreadable, manifestPath + ": 'params' is a JSON object of parameters, not a " +
                              std::string(s.manifest["params"].type_name()));
  for (const ContractStage& stage : contractStages()) {
    const std::string path = s.file(stage.id);
    if (!fs::exists(path, ec)) {
      if (allRequired) fail(kExitUnreadable, path + ": missing (the port dumped this stage)");
      continue;
    }
    try {
      s.images.emplace(stage.id, readStageDump(path));
    } catch (const InputError& e) {
      fail(kExitUnreadable, e.what());
    }
  }
  return s;
}

// Every golden file read must carry the pixels its manifest lists (docs/port-contract.md §16): a golden edited,
// replaced or damaged after `rsmref golden` wrote it is refused, naming the file.
void verifyGoldenChecksums(const StageSet& golden) {
  if (golden.manifest.is_null())
    fail(kExitUnreadable,
         (fs::path(golden.dir) / kGoldenManifestName).string() + ": missing (a golden set lists its files' checksums)");
  for (const auto& [id, img] : golden.images) {
    const std::string problem = goldenChecksumProblem(golden.manifest, contractStage(id).file(), img);
    if (!problem.empty()) fail(kExitUnreadable, golden.file(id) + ": " + problem);
  }
}

// The parameters of a set with the defaults filled in (§16: keys a port leaves out take the defaults, in both
// modes); the defaulted keys are appended to `defaulted`. Unknown keys or bad values: exit 3.
json completedParams(const json& params, const std::string& file, std::vector<std::string>& defaulted) {
  try {
    return completeGoldenParams(params, file, defaulted);
  } catch (const InputError& e) {
    fail(kExitMismatch, e.what());
  }
}

GoldenParams paramsFrom(const json& params, const std::string& file) {
  if (params.is_null()) return GoldenParams{};
  try {
    return goldenParamsFromJson(params, file);
  } catch (const InputError& e) {
    fail(kExitMismatch, e.what());
  }
}

// Algorithms 3 and 5 + 6 give identical bits (§7): a branchless port is compared with an improved golden.
json comparableParams(json p) {
  const std::string& branchless = enumName(kMlbVariantNames, MlbVariant::Branchless);
  if (p.is_object() && p.value("mlbVariant", "") == branchless)
    p["mlbVariant"] = enumName(kMlbVariantNames, MlbVariant::Improved);
  return p;
}

std::string precisionOf(const json& params) {
  const std::string& fp32 = enumName(kPrecisionNames, false);
  return params.is_object() ? params.value("precision", fp32) : fp32;
}

int resolutionFromPort(const StageSet& port, int which) {
  const json& m = port.manifest;
  if (m.is_object() && m.contains("setup") && m["setup"].contains("camera")) {
    const json& c = m["setup"]["camera"];
    const char* key = which == 0 ? "width" : "height";
    if (c.contains(key) && c[key].is_number_integer()) return c[key].get<int>();
  }
  for (const ContractStage& s : contractStages()) {
    if (!s.atCameraResolution()) continue;
    auto it = port.images.find(s.id);
    if (it != port.images.end()) return which == 0 ? it->second.width : it->second.height;
  }
  return 64;
}

// The replay (contract/replay.h) of the port's estimator stages: each from the port's earlier stages where it
// dumped them, else the golden's, with the golden's light-view matrices.
ReplaySources replaySources(const StageSet& port, const std::map<StageId, Image>& golden,
                            const std::string& goldenDir) {
  auto source = [&](StageId id, std::string& file) -> const Image* {
    auto it = port.images.find(id);
    if (it != port.images.end()) {
      file = port.file(id);
      return &it->second;
    }
    auto g = golden.find(id);
    file = (goldenDir.empty() ? std::string("the regenerated golden ") : goldenDir + "/") + contractStage(id).file();
    return g == golden.end() ? nullptr : &g->second;
  };
  auto goldenImage = [&](StageId id) {
    auto g = golden.find(id);
    return g == golden.end() ? nullptr : &g->second;
  };
  ReplaySources s;
  s.rsm = source(StageId::Rsm, s.rsmFile);
  s.gbuffer = source(StageId::GBuffer, s.gbufferFile);
  s.indirectRaw = source(StageId::IndirectRaw, s.indirectRawFile);
  s.indirect = source(StageId::Indirect, s.indirectFile);
  s.lightView = goldenImage(StageId::Rsm);
  s.cameraView = goldenImage(StageId::GBuffer);
  return s;
}

// statistical: indirect_raw, which depends on the random numbers, is not replayed (its own random numbers are
// the port's to choose, §18); indirect and final are deterministic functions of the port's indirect_raw.
std::map<StageId, Image> replayed(const StageSet& port, const ReplaySources& s, const Light& light,
                                  const GoldenParams& params, bool statistical) {
  std::set<StageId> wanted;  // only the stages the port dumped are compared with a replay
  for (const auto& [id, img] : port.images)
    if (!isRasterStage(id) && !(statistical && id == StageId::IndirectRaw)) wanted.insert(id);
  try {
    return replayStages(s, light, params, wanted);
  } catch (const InputError& e) {
    fail(kExitMismatch, e.what());
  }
}

std::string mapName(const StageResult& s, const MetricResult& m) {
  return s.name + "_" + m.name + (m.against == "replay" ? "_replay" : "") + ".png";
}

void writeMap(const std::string& dir, const StageResult& s, const MetricResult& m) {
  // A robust range (the compare maps' p99, error_maps.h): a failing metric is far over its threshold in most
  // pixels, so a bar that ends at the threshold shows one saturated colour; the threshold is named in the note.
  const MapRange range = mapRange(m.error, m.compared, MapRangeSpec{});
  MapLegend legend;
  legend.title = s.name + " " + m.name + " error, " + m.unit + " (" + range.how + ")";
  legend.lo = 0;
  legend.hi = std::max(range.hi, 1e-30);
  char note[160];
  std::snprintf(note, sizeof note, "fail at %.3g; %lld px clipped; max %.3g", m.thresholds.fail,
                static_cast<long long>(range.clipped), range.max);
  legend.note = note;
  const Rgb8Image img = renderErrorMap(m.error, s.width, s.height, m.compared, MapKind::Magma, legend);
  writeRgbPng((fs::path(dir) / mapName(s, m)).string(), img);
}

// −log10 p of each tile of indirect_raw's tile tests, scaled so that the strictest Holm level α/m is the top of
// the colour bar.
void writeTileMap(const std::string& dir, const StageResult& s, const StatisticalReport& stat) {
  std::vector<double> v(static_cast<size_t>(s.width) * s.height, 0.0);
  std::vector<uint8_t> shown(v.size(), 0);
  for (const RegionTest& t : stat.tests)
    if (t.family == "tile")
      for (int y = t.y0; y < t.y1; ++y)
        for (int x = t.x0; x < t.x1; ++x) {
          const size_t p = static_cast<size_t>(y) * s.width + x;
          shown[p] = 1;
          v[p] = -std::log10(std::max(t.p, 1e-300));
        }
  MapLegend legend;
  legend.title = "indirect_raw tile test, -log10 p";
  legend.hi = -std::log10(stat.bonferroniLevel);
  legend.note = "bright = below alpha/m (rejected at any Holm rank)";
  writeRgbPng((fs::path(dir) / "indirect_raw_tiles.png").string(),
              renderErrorMap(v, s.width, s.height, shown, MapKind::Magma, legend));
}

// A golden file beside the stages (--statistical: indirect_raw_seeds.exr, gbuffer.exr), checked against the
// manifest's checksum; nullopt when the set has no such file.
std::optional<Image> readGoldenExtra(const std::string& dir, const std::string& name, const json& manifest) {
  const std::string path = (fs::path(dir) / name).string();
  std::error_code ec;
  if (!fs::exists(path, ec)) return std::nullopt;
  Image img;
  try {
    img = readStageDump(path);
  } catch (const InputError& e) {
    fail(kExitUnreadable, e.what());
  }
  const std::string problem = goldenChecksumProblem(manifest, name, img);
  if (!problem.empty()) fail(kExitUnreadable, path + ": " + problem);
  return img;
}

// The golden side of --statistical: K seeds' per-pixel mean and variance, and the G-buffer (materials).
struct StatisticalGolden {
  std::optional<Image> seedStats, gbuffer;
  json seeds;  // the manifest's "seeds" (image means of indirect and final); null when none
};

// --statistical's judgement of indirect_raw (docs/port-contract.md §18). Seeds of another size: exit 3.
StatisticalReport statisticalJudgement(const Image& portRaw, const Image& goldenRaw, const StatisticalGolden& g,
                                       const std::map<StageId, Image>& port, const ValidateRequest& r) {
  StatisticalOptions o;
  o.alpha = r.alpha;
  o.tileSize = r.tileSize;
  MaterialLabels materials;
  if (g.gbuffer && g.gbuffer->hasChannel(channels::rgb(channels::kAlbedo)[0]))
    materials = materialLabelsFromAlbedo(albedoAtIndirectPixels(*g.gbuffer, goldenRaw.width, goldenRaw.height),
                                         validityMask(portRaw, goldenRaw, channels::kMask), o);
  try {
    return statisticalValidate(portRaw, goldenRaw, g.seedStats ? &*g.seedStats : nullptr, materials, o,
                               stageMeans(g.seeds, port));
  } catch (const Error& e) {
    fail(kExitMismatch, e.what());
  }
}

// --statistical's tile sizes: powers of two from 2 to 64, the ones scripts/statistical-faults tile-false-alarms
// measured (2 to 32 at 16x16 indirect pixels, 32 and 64 at 128x128).
bool isMeasuredTileSize(int t) { return t >= 2 && t <= 64 && (t & (t - 1)) == 0; }

// Thresholds first: a bad flag or file is reported before anything heavy runs.
ThresholdTable requestThresholds(ValidateRequest& r) {
  ThresholdTable table = thresholdTable();
  if (!r.thresholdsFile.empty()) {
    const json tj = readJsonFile(r.thresholdsFile, "thresholds file");
    try {
      applyThresholdOverrides(table, tj, r.thresholdsFile);
    } catch (const InputError& e) {
      fail(kExitUnreadable, e.what());
    }
    const StatisticalOverrides st = statisticalOverrides(tj);
    if (st.alpha) r.alpha = *st.alpha;
    if (st.tileSize) r.tileSize = *st.tileSize;
  }
  for (const auto& [key, specs] : r.thresholdFlags) applyThresholdFlag(table, key, specs);
  // Below 1e-100 the tail quantiles of α/m would leave the doubles' normal range (Φ⁻¹ of 1e-308).
  if (!(r.alpha >= 1e-100 && r.alpha < 1)) throw Error("--alpha must be in [1e-100, 1)");
  // The sizes whose false-alarm rate was measured (docs/results.md, issue 35): a tile's test leans on its pixel
  // count, and a rate is only promised where it was shown.
  if (!isMeasuredTileSize(r.tileSize))
    throw Error("--tile-size must be 2, 4, 8, 16, 32 or 64 (the sizes whose false-alarm rate was measured), got " +
                std::to_string(r.tileSize));
  if (r.seeds != 0 && (r.seeds < 2 || r.seeds > 1024)) throw Error("--seeds must be 0 or in [2, 1024]");
  return table;
}

// Every file validate may write, against every file it may read, before anything is read.
std::vector<std::string> outputFiles(const std::string& outDir, const std::string& reportDir) {
  std::vector<std::string> outputs = {(fs::path(outDir) / "validate.json").string(),
                                      (fs::path(outDir) / "indirect_raw_tiles.png").string()};
  if (!reportDir.empty())
    for (const std::string& f : validatePageFiles()) outputs.push_back((fs::path(reportDir) / f).string());
  for (const ContractStage& s : contractStages())
    for (const MetricSpec& m : s.metrics)
      for (const char* suffix : {"", "_replay"})
        outputs.push_back((fs::path(outDir) / (s.name + "_" + m.name + suffix + ".png")).string());
  return outputs;
}

std::vector<std::string> inputFiles(const ValidateRequest& r) {
  std::vector<std::string> inputs = {r.thresholdsFile};
  inputs.insert(inputs.end(), r.sceneArguments.begin(), r.sceneArguments.end());
  for (const std::string& dir : {r.port, r.golden}) {
    if (dir.empty()) continue;
    inputs.push_back((fs::path(dir) / kGoldenManifestName).string());
    for (const ContractStage& s : contractStages()) inputs.push_back((fs::path(dir) / s.file()).string());
    inputs.push_back((fs::path(dir) / kGoldenSeedsFile).string());
  }
  return inputs;
}

// The state of one validation between its steps.
struct Validation {
  Validation(const ValidateRequest& r, ValidateReport& rep, StageSet p) : request(r), report(rep), port(std::move(p)) {}
  const ValidateRequest& request;
  ValidateReport& report;
  StageSet port;
  std::map<StageId, Image> golden;
  StatisticalGolden statGolden;
  std::optional<GoldenParams> replayParams;
  std::optional<Light> replayLight;
  ReplaySources sources;            // of the replay (pointers into port and golden)
  std::map<StageId, Image> replay;  // with --statistical, indirect and final only
  std::vector<std::string> ignore;  // parameters that may differ
  std::string portPrecision, goldenPrecision = enumName(kPrecisionNames, false);
};

// The port's stated parameters, completed (report.portParams), and its precision.
void readPortParams(Validation& v) {
  ValidateReport& rep = v.report;
  json portStated = v.port.params();
  // A size the port's own rsm.exr shows is what it used, not the default (§16).
  auto rsm = v.port.images.find(StageId::Rsm);
  if (portStated.is_object() && !portStated.contains("rsmSize") && rsm != v.port.images.end() &&
      rsm->second.width == rsm->second.height) {
    portStated["rsmSize"] = rsm->second.width;
    rep.notes.push_back("rsmSize " + std::to_string(rsm->second.width) + " taken from the port's rsm.exr");
  }
  std::vector<std::string> portDefaulted;
  rep.portParams =
      portStated.is_null() ? json(nullptr) : completedParams(portStated, v.port.manifestFile(), portDefaulted);
  if (v.request.statistical && !v.port.images.count(StageId::IndirectRaw))
    fail(kExitMismatch, v.request.port +
                            ": --statistical compares indirect_raw.exr (unblurred, independent noise per pixel), which "
                            "is missing");
  // Storage precision is an expected difference (docs/port-contract.md, "Tolerances"): an fp16 port is checked
  // against the fp32 golden within the tolerances, never refused. --statistical ignores the seed.
  v.ignore = {"precision"};
  if (v.request.statistical) v.ignore.push_back("seed");
  if (!portDefaulted.empty())
    rep.notes.push_back("the port's parameters leave out " + std::to_string(portDefaulted.size()) +
                        " keys, which take the contract's defaults: " + OIIO::Strutil::join(portDefaulted, ", "));
  v.portPrecision = precisionOf(rep.portParams);
}

// --golden DIR: the golden set, its checksums, its parameters and setup against the port's.
void readGolden(Validation& v) {
  const ValidateRequest& r = v.request;
  ValidateReport& rep = v.report;
  const json& portParams = rep.portParams;
  StageSet g = readStageSet(r.golden, true);  // every stage: the replay reads its rsm and gbuffer
  verifyGoldenChecksums(g);
  const json goldenStated = g.params();
  std::vector<std::string> goldenDefaulted;
  const json goldenParams =
      goldenStated.is_null() ? json(nullptr) : completedParams(goldenStated, g.manifestFile(), goldenDefaulted);
  if (goldenParams.is_object()) v.goldenPrecision = precisionOf(goldenParams);
  v.replayParams = paramsFrom(portParams.is_null() ? goldenParams : portParams, g.manifestFile());
  if (g.manifest.is_object() && g.manifest.contains("setup")) {
    Camera camera;
    try {
      setupFromJson(g.manifest["setup"], g.manifestFile(), camera, v.replayLight.emplace());
    } catch (const InputError& e) {
      fail(kExitUnreadable, e.what());
    }
  }
  if (portParams.is_null()) {
    rep.notes.push_back("the port states no parameters; assumed the golden set's");
    v.goldenPrecision = v.portPrecision;
  } else if (!goldenParams.is_null()) {
    json portCompared = comparableParams(portParams), goldenCompared = comparableParams(goldenParams);
    // An absent shadowBias is the scene's default, which the golden recorded resolved.
    if (!portCompared.contains("shadowBias") && goldenCompared.contains("shadowBias"))
      portCompared["shadowBias"] = goldenCompared["shadowBias"];
    if (portParams.value("mlbVariant", "") != goldenParams.value("mlbVariant", ""))
      rep.notes.push_back("mlbVariant " + portParams.value("mlbVariant", "") + " vs " +
                          goldenParams.value("mlbVariant", "") + ": identical bits by the contract (§7)");
    const auto diffs = differingParams(portCompared, goldenCompared, v.ignore);
    if (!diffs.empty())
      fail(kExitMismatch, "parameter mismatch, port vs golden: " + diffs.front() +
                              (diffs.size() > 1 ? " (and " + std::to_string(diffs.size() - 1) + " more)" : ""));
  }
  if (v.port.manifest.is_object() && v.port.manifest.contains("setup") && g.manifest.is_object() &&
      g.manifest.contains("setup")) {
    const auto diffs = differingParams(v.port.manifest["setup"], g.manifest["setup"]);
    if (!diffs.empty()) fail(kExitMismatch, "setup mismatch, port vs golden: setup." + diffs.front());
  }
  if (r.statistical) {
    v.statGolden.seedStats = readGoldenExtra(r.golden, kGoldenSeedsFile, g.manifest);
    v.statGolden.gbuffer = readGoldenExtra(r.golden, contractStage(StageId::GBuffer).file(), g.manifest);
    if (v.statGolden.seedStats && g.manifest.contains("seeds")) v.statGolden.seeds = g.manifest["seeds"];
    if (!v.statGolden.seedStats)
      rep.notes.push_back("the golden set has no " + kGoldenSeedsFile +
                          ": variances from the paired differences (`rsmref golden --seeds K` writes it)");
  }
  v.golden = std::move(g.images);
  rep.goldenSource = r.golden;
}

// No --golden: the golden stages regenerated from the scene with the port's parameters.
void regenerateGolden(Validation& v, const std::vector<std::string>& outputs) {
  const ValidateRequest& r = v.request;
  ValidateReport& rep = v.report;
  // Regenerated with the port's parameters, its precision included (§17): an fp16 port is checked against
  // rsmref's fp16 pipeline, decision by decision.
  v.goldenPrecision = v.portPrecision;
  if (rep.portParams.is_null()) rep.notes.push_back("the port states no parameters; regenerated with the defaults");
  GoldenParams params = paramsFrom(rep.portParams, v.port.manifestFile());
  const uint32_t portSeed = params.estimate.seed;
  if (r.statistical) params.estimate.seed = goldenSeed(portSeed, 0);
  if (!r.loadScene) throw Error("validate: no golden folder and no scene to regenerate it from");
  ValidateScene scene = r.loadScene();
  refuseOverwritingInputs("validate", outputs, scene.inputFiles);
  if (!r.resolutionGiven) {
    scene.camera.width = resolutionFromPort(v.port, 0);
    scene.camera.height = resolutionFromPort(v.port, 1);
  }
  if (v.port.manifest.is_object() && v.port.manifest.contains("setup")) {
    const auto diffs = differingParams(v.port.manifest["setup"], setupToJson(scene.camera, scene.light));
    if (!diffs.empty()) fail(kExitMismatch, "setup mismatch, port vs " + scene.scenePath + ": setup." + diffs.front());
  }
  if (r.beforeRender) r.beforeRender(scene, params);
  GoldenStages stages = renderGoldenStages(*scene.scene, scene.camera, scene.light, params);
  if (r.statistical) {
    v.statGolden.gbuffer = stages.gbuffer;
    if (r.seeds >= 2) {
      const GoldenSeedSet set = renderGoldenSeedSet(*scene.scene, scene.camera, scene.light, params, portSeed, r.seeds);
      v.statGolden.seedStats = set.stats;
      v.statGolden.seeds = seedSetJson(set);
    }
  }
  for (const ContractStage& s : contractStages()) v.golden[s.id] = std::move(stages.stage(s.id));
  v.replayParams = params;
  v.replayLight = scene.light;
  rep.goldenSource = scene.scenePath + " (regenerated)";
}

void requireComparable(const Image& port, const std::string& portFile, const Image& golden,
                       const std::string& goldenFile, const ContractStage& spec) {
  try {
    checkStageComparable(port, portFile, golden, goldenFile, spec);
  } catch (const MismatchError& e) {
    fail(kExitMismatch, e.what());
  }
}

// indirect and final of --statistical against their replay from the port's own indirect_raw: the exact mode's
// thresholds (these stages hold no random numbers of their own), each metric marked "vs replay".
void addReplayRows(StageResult& s, const Image& portImage, const Image& replay, const ContractStage& spec,
                   const ThresholdTable& table, bool halfStorage) {
  StageResult vsReplay = compareStage(portImage, replay, spec, table, Judgement::Allowance, halfStorage);
  for (MetricResult& m : vsReplay.metrics) {
    m.against = "replay";
    s.metrics.push_back(std::move(m));
  }
  s.verdict = s.verdict == Verdict::Absent ? vsReplay.verdict : std::max(s.verdict, vsReplay.verdict);
  s.width = replay.width;
  s.height = replay.height;
  s.note += std::string(s.note.empty() ? "" : "; ") + "vs replay: recomputed from the port's own " +
            (spec.id == StageId::Final ? "indirect" : "indirect_raw") + ", compared texel by texel";
}

// --statistical: indirect_raw by the mean tests, indirect and final by their image means (§18) and by their
// replay (addReplayRows).
StageResult statisticalStage(Validation& v, const ContractStage& spec, const Image& portImage) {
  ValidateReport& rep = v.report;
  const Image& goldenImage = v.golden.at(spec.id);
  StageResult s;
  s.name = spec.name;
  char buf[160];
  if (spec.id == StageId::IndirectRaw) {
    rep.statisticalTest = statisticalJudgement(portImage, goldenImage, v.statGolden, v.port.images, v.request);
    const StatisticalReport& stat = *rep.statisticalTest;
    s.verdict = stat.verdict;
    s.width = goldenImage.width;
    s.height = goldenImage.height;
    double minP = 1;
    for (const RegionTest& t : stat.tests) minP = std::min(minP, t.p);
    std::snprintf(buf, sizeof buf, "mean tests: %d of %zu rejected (Holm, alpha %g), min p %.3g", stat.rejected,
                  stat.tests.size(), stat.options.alpha, minP);
    s.note = buf;
  } else if (const RegionTest* t = rep.statisticalTest ? rep.statisticalTest->find("stage", s.name) : nullptr) {
    s.verdict = t->rejected ? Verdict::Fail : Verdict::Pass;
    s.width = goldenImage.width;
    s.height = goldenImage.height;
    std::snprintf(buf, sizeof buf, "image mean %+.2f %% vs %lld golden seeds, p %.3g",
                  100 * t->meanDiff / t->meanGolden, static_cast<long long>(t->n), t->p);
    s.note = buf;
  }
  return s;
}

// How the stages are judged (§17), as notes; whether indirect_raw is judged by its decisions.
bool judgementNotes(Validation& v) {
  std::vector<std::string>& notes = v.report.notes;
  // Decision-level judgement (§17) needs the contract's random numbers and the same storage precision on both
  // sides; an fp16 port against an fp32 golden rounds positions into other texels and slots by design.
  const bool decisions = !v.request.statistical && v.portPrecision == v.goldenPrecision;
  if (v.request.statistical)
    notes.push_back(
        "indirect_raw judged by mean tests over the image, materials, depth bands and tiles, indirect "
        "and final by their image means against the golden seeds' (--statistical, Holm over the family) and "
        "texel by texel against their replay from the port's own indirect_raw (vs replay; exact-mode thresholds)");
  else if (decisions)
    notes.push_back(
        "indirect_raw judged by decisions: its sums (samples = E_ind_novis, decisions = E_ind) must "
        "match beyond float rounding in all but a few pixels; indirect and final with allowances");
  else
    notes.push_back("indirect_raw judged with allowances: the port stores " + v.portPrecision + ", the golden " +
                    v.goldenPrecision + " (the contract's fp16 tolerances); indirect and final with allowances");
  return decisions;
}

void compareStages(Validation& v, const ThresholdTable& table) {
  const ValidateRequest& r = v.request;
  ValidateReport& rep = v.report;
  const bool decisions = judgementNotes(v);
  const std::string fp16 = enumName(kPrecisionNames, true);
  const bool halfStorage = v.portPrecision == fp16 || v.goldenPrecision == fp16;
  if (halfStorage)
    rep.notes.push_back("fp16 storage: each value's difference is reduced by one half ulp before it is judged (§17)");
  std::map<StageId, Image>& replay = v.replay;
  if (v.replayParams && v.replayLight) {
    v.sources = replaySources(v.port, v.golden, r.golden);
    replay = replayed(v.port, v.sources, *v.replayLight, *v.replayParams, r.statistical);
    if (!replay.empty() && !r.statistical)
      rep.notes.push_back(
          "indirect_raw, indirect and final also compared with the replay (vs replay): rsmref's stage "
          "computed from the port's own earlier stages; a pixel that differs from the golden but "
          "matches the replay is upstream (counts toward the failure allowance, not toward a warning)");
  }
  for (const ContractStage& spec : contractStages()) {
    auto it = v.port.images.find(spec.id);
    if (it == v.port.images.end()) {
      StageResult absent;
      absent.name = spec.name;
      rep.stages.push_back(absent);
      continue;
    }
    const Image& goldenImage = v.golden.at(spec.id);
    const std::string goldenFile = r.golden.empty() ? rep.goldenSource : (fs::path(r.golden) / spec.file()).string();
    requireComparable(it->second, v.port.file(spec.id), goldenImage, goldenFile, spec);
    auto rp = replay.find(spec.id);
    if (r.statistical && !isRasterStage(spec.id)) {
      rep.stages.push_back(statisticalStage(v, spec, it->second));
      if (rp == replay.end()) {
        if (rep.stages.back().verdict == Verdict::Absent)
          rep.stages.back().note = "not compared (--statistical; no seed means and no replay)";
        continue;
      }
      requireComparable(it->second, v.port.file(spec.id), rp->second, "the replay", spec);
      addReplayRows(rep.stages.back(), it->second, rp->second, spec, table, halfStorage);
      continue;
    }
    const Judgement judgement = decisions && hasDecisionMetrics(spec) ? Judgement::Decisions : Judgement::Allowance;
    if (rp == replay.end()) {
      rep.stages.push_back(compareStage(it->second, goldenImage, spec, table, judgement, halfStorage));
      // The rasterization stages (§17): a differing pixel on a geometric edge of the golden may show the other
      // surface (subpixel snapping); it counts toward the failure allowance, not toward a warning.
      if (isRasterStage(spec.id)) excuseEdgePixels(rep.stages.back(), rasterEdgePixels(goldenImage));
      continue;
    }
    requireComparable(it->second, v.port.file(spec.id), rp->second, "the replay", spec);
    // The replay has the port's precision and random numbers: its deterministic stage is judged by decisions.
    const Judgement replayJudgement = hasDecisionMetrics(spec) ? Judgement::Decisions : Judgement::Allowance;
    rep.stages.push_back(compareStageWithReplay(it->second, goldenImage, rp->second, spec, table, judgement,
                                                replayJudgement, halfStorage));
  }
}

void writeMaps(const ValidateRequest& r, ValidateReport& rep) {
  std::error_code ec;
  fs::create_directories(rep.outDir, ec);
  if (ec) throw Error(rep.outDir + ": cannot create the folder (" + ec.message() + ")");
  if (r.noMaps) return;
  const std::string& raw = contractStage(StageId::IndirectRaw).name;
  for (const StageResult& s : rep.stages) {  // in pipeline order, indirect_raw's tile map at its stage
    for (const MetricResult& m : s.metrics)
      if (m.verdict == Verdict::Fail) {
        writeMap(rep.outDir, s, m);
        rep.errorMaps.push_back(mapName(s, m));
      }
    if (s.name == raw && rep.statisticalTest && rep.statisticalTest->rejected > 0) {
      writeTileMap(rep.outDir, s, *rep.statisticalTest);
      rep.errorMaps.push_back("indirect_raw_tiles.png");
    }
  }
}

// The tests of fault_suggest.h compare texels with the golden or the replay. --statistical has neither for
// indirect_raw (other random numbers) nor for a later stage that fails only by its mean; the rasterization
// stages and a later stage that differs from its replay are compared texel by texel in both modes.
bool suggestionsApply(const ValidateReport& rep) {
  if (!rep.statistical) return true;
  for (const StageResult& s : rep.stages) {
    if (s.name != rep.firstFailingStage) continue;
    const ContractStage* spec = findStage(s.name);
    if (spec && isRasterStage(spec->id)) return true;
    for (const MetricResult& m : s.metrics)
      if (m.against == "replay" && m.verdict == Verdict::Fail) return true;
  }
  return false;
}

}  // namespace

ValidateReport validatePort(ValidateRequest r) {
  const ThresholdTable table = requestThresholds(r);
  ValidateReport rep;
  rep.port = r.port;
  rep.statistical = r.statistical;
  rep.outDir = r.outDir.empty() ? (fs::path(r.port) / "validate").string() : r.outDir;
  const std::vector<std::string> outputs = outputFiles(rep.outDir, r.reportDir);
  refuseOverwritingInputs("validate", outputs, inputFiles(r));
  requireWritableOutputFolder("validate", rep.outDir);
  if (!r.reportDir.empty()) requireWritableOutputFolder("validate", r.reportDir);

  Validation v{r, rep, readStageSet(r.port, false)};
  if (v.port.images.empty())
    fail(kExitUnreadable, r.port + ": holds none of rsm.exr, gbuffer.exr, indirect_raw.exr, indirect.exr, final.exr");
  readPortParams(v);
  if (!r.golden.empty())
    readGolden(v);
  else
    regenerateGolden(v, outputs);
  compareStages(v, table);
  rep.firstFailingStage = assignBlame(rep.stages);
  if (suggestionsApply(rep)) {
    FaultEvidence e{&rep.stages,
                    rep.firstFailingStage,
                    &v.port.images,
                    &v.golden,
                    &v.replay,
                    v.sources.rsm ? &v.sources : nullptr,
                    v.replayParams ? &*v.replayParams : nullptr};
    rep.suggestions = suggestFaults(e);
  }
  writeMaps(r, rep);
  rep.exitCode = exitCodeFor(rep.stages);
  if (!r.reportDir.empty()) writeValidatePage(r.reportDir, rep, {&v.port.images, &v.golden, &v.replay});
  return rep;
}

const char* verdictWord(int exitCode) { return exitCode == 0 ? "PASS" : exitCode == 1 ? "WARN" : "FAIL"; }

json validateReportJson(const ValidateReport& rep) {
  json j;
  j["rsmref"] = {{"version", versionString()}, {"commit", gitCommit()}};
  j["port"] = rep.port;
  j["golden"] = rep.goldenSource;
  j["statistical"] = rep.statistical;
  j["params"] = rep.portParams;
  j["notes"] = rep.notes;
  json stages = json::array();
  for (const StageResult& s : rep.stages) stages.push_back(stageJson(s));
  j["stages"] = stages;
  if (rep.statisticalTest) j["statisticalTest"] = statisticalReportJson(*rep.statisticalTest);
  j["firstFailingStage"] = rep.firstFailingStage.empty() ? json(nullptr) : json(rep.firstFailingStage);
  json looksLike = json::array();
  for (const FaultSuggestion& f : rep.suggestions)
    looksLike.push_back(
        {{"fault", f.fault}, {"section", f.section}, {"what", f.what}, {"evidence", f.evidence}, {"match", f.match}});
  j["looksLike"] = looksLike;
  j["errorMaps"] = rep.errorMaps;
  j["verdict"] = verdictWord(rep.exitCode);
  j["exitCode"] = rep.exitCode;
  return j;
}

void writeValidateReport(const ValidateReport& rep) {
  writeTextFileAtomic((fs::path(rep.outDir) / "validate.json").string(), jsonText(validateReportJson(rep), 2) + "\n");
}

}  // namespace rsmref
