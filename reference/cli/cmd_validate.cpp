// rsmref validate --port DIR [--golden DIR | SCENE]: checks a GPU port's stage dumps against the golden stages,
// in pipeline order, as docs/port-contract.md ("Validation") describes: the options into a ValidateRequest,
// validatePort (common/contract/validate_port.h), the report printed. Exit codes (like idiff): 0 pass, 1 warn,
// 2 fail, 3 size/channel/parameter mismatch, 4 unreadable input; any other error 1 with a message.
#include <cmath>
#include <cstdio>
#include <memory>

#include "common/contract/statistical.h"
#include "common/contract/thresholds.h"
#include "common/contract/validate.h"
#include "common/contract/validate_port.h"
#include "common/core/error.h"
#include "reference/cli/commands.h"
#include "common/cli/options.h"

namespace rsmref::cli {
namespace {

struct ValidateArgs {
  std::string port, golden, outDir, thresholdsFile, reportDir;
  SceneOptions scene;
  bool statistical = false, noMaps = false;
  int tileSize = 8;
  double alpha = 0.01;
  int seeds = 8;                                               // golden seeds regenerated with SCENE (--statistical)
  std::map<std::string, std::vector<std::string>> thresholds;  // --warn, --fail, ... by key
};

ValidateRequest requestFrom(const ValidateArgs& a, const std::shared_ptr<LoadedScene>& loaded) {
  ValidateRequest r;
  r.port = a.port;
  r.golden = a.golden;
  r.outDir = a.outDir;
  r.reportDir = a.reportDir;
  r.thresholdsFile = a.thresholdsFile;
  for (const ThresholdKey& k : thresholdKeys())
    if (auto it = a.thresholds.find(k.name); it != a.thresholds.end()) r.thresholdFlags.push_back(*it);
  r.statistical = a.statistical;
  r.noMaps = a.noMaps;
  r.tileSize = a.tileSize;
  r.alpha = a.alpha;
  r.seeds = a.seeds;
  r.sceneArguments = {a.scene.setup, a.scene.scene};
  r.resolutionGiven = !a.scene.resolution.empty();
  const SceneOptions sceneOptions = a.scene;
  r.loadScene = [sceneOptions, loaded]() {
    *loaded = loadScene(sceneOptions);
    requireGoldenLights(*loaded, "validate");
    return ValidateScene{&loaded->scene, loaded->camera, loaded->lights[0], loaded->scenePath,
                         sceneInputs(*loaded, sceneOptions)};
  };
  r.beforeRender = [loaded](const ValidateScene& scene, const GoldenParams& params) {
    loaded->camera = scene.camera;
    MemoryEstimate m = pipelineMemory(*loaded, params.rsmSize, kBytesPerCameraPixelGolden);
    const double s = std::max(0.0f, params.estimate.indirectScale);
    m.add("indirect buffer", std::ceil(scene.camera.width * s) * std::ceil(scene.camera.height * s),
          kBytesPerIndirectPixel);
    m.require("validate");
  };
  return r;
}

void print(const ValidateReport& rep) {
  std::printf("validate %s against %s%s\n", rep.port.c_str(), rep.goldenSource.c_str(),
              rep.statistical ? " (statistical)" : "");
  for (const std::string& n : rep.notes) std::printf("note: %s\n", n.c_str());
  std::fputs(analysis::validateTable(rep.stages).c_str(), stdout);
  if (rep.statisticalTest) std::fputs(analysis::statisticalReportText(*rep.statisticalTest).c_str(), stdout);
  if (!rep.firstFailingStage.empty())
    std::printf("first failing stage: %s (later stages are downstream of it)\n", rep.firstFailingStage.c_str());
  for (const FaultSuggestion& f : rep.suggestions) std::printf("%s\n", suggestionLine(f).c_str());
  std::printf("verdict: %s\n", verdictWord(rep.exitCode));
}

void run(const ValidateArgs& a, int& exitCode) {
  auto loaded = std::make_shared<LoadedScene>();  // the scene (and --threads limit) while validatePort runs
  ValidateReport rep;
  try {
    rep = validatePort(requestFrom(a, loaded));
  } catch (const ValidateError& e) {
    exitCode = e.exitCode();
    throw;
  }
  print(rep);
  writeValidateReport(rep);
  if (!a.reportDir.empty()) std::printf("page: %s/index.html\n", a.reportDir.c_str());
  exitCode = rep.exitCode;
}

void registerValidate(CLI::App& app, int& exitCode) {
  auto a = std::make_shared<ValidateArgs>();
  CLI::App* cmd = app.add_subcommand(
      "validate",
      "Check a GPU port's stage dumps (docs/port-contract.md) against the golden stages, stage by stage; "
      "exit 0 pass, 1 warn, 2 fail, 3 size/channel/parameter mismatch, 4 unreadable input");
  cmd->add_option("--port", a->port,
                  "Folder with the port's dumps (any of rsm.exr, gbuffer.exr, indirect_raw.exr, "
                  "indirect.exr, final.exr) and its manifest.json")
      ->required();
  cmd->add_option("--golden", a->golden,
                  "Golden folder written by `rsmref golden` (else the golden stages are "
                  "regenerated from SCENE with the port's parameters)");
  addSceneOptions(*cmd, a->scene);
  cmd->add_option("-o,--out", a->outDir, "Output folder for validate.json and error maps (default PORT/validate)");
  cmd->add_option("--thresholds", a->thresholdsFile,
                  "JSON file of per-stage, per-metric thresholds {stage: {metric: {warn, fail, failpercent, "
                  "warnpercent, hardfail, allowfailures}}, \"statistical\": {alpha, tileSize}}");
  const std::string g = "Thresholds (VALUE for every metric, STAGE=VALUE or STAGE.METRIC=VALUE; repeatable)";
  cmd->add_option("--warn", a->thresholds["warn"], "Warning threshold of the per-pixel error")->group(g);
  cmd->add_option("--fail", a->thresholds["fail"], "Failure threshold of the per-pixel error")->group(g);
  cmd->add_option("--hardfail", a->thresholds["hardfail"], "Fail if any one pixel's error exceeds this")->group(g);
  cmd->add_option("--failpercent", a->thresholds["failpercent"], "Allow this percentage of failing pixels")->group(g);
  cmd->add_option("--warnpercent", a->thresholds["warnpercent"], "Allow this percentage of warning pixels")->group(g);
  cmd->add_option("--allowfailures", a->thresholds["allowfailures"], "Allow this number of failing pixels")->group(g);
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
  cmd->add_option("--report", a->reportDir,
                  "Also write an HTML page into this folder (index.html and one page per stage: the port, the golden, "
                  "the replay and their differences with synchronized zoom, beside the verdict rows)");
  cmd->callback([a, &exitCode]() { run(*a, exitCode); });
}

CommandRegistrar reg(80, &registerValidate);

}  // namespace
}  // namespace rsmref::cli
