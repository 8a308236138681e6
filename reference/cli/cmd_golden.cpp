// rsmref golden [SCENE] -o DIR: every stage of the CPU pipeline (rsm.exr, gbuffer.exr, indirect_raw.exr,
// indirect.exr, final.exr) and manifest.json, the files a GPU port is checked against (docs/port-contract.md,
// "Dump layout"). Deterministic: the same inputs give the same pixel bits on any thread count.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "common/core/error.h"
#include "common/estimate/golden.h"
#include "reference/cli/kernel_options.h"
#include "reference/cli/commands.h"
#include "reference/cli/estimator_options.h"
#include "reference/cli/options.h"
#include "reference/cli/raster_options.h"

namespace rsmref::cli {
namespace {

namespace fs = std::filesystem;

struct GoldenArgs {
  SceneOptions scene;
  std::string outDir;
  RasterOptions raster;  // --rsm-size (default 64 here), --precision, --shadow-kernel, --shadow-bias
  MethodOptions methods;
  KernelOptions kernel;
  BlurSwitch blurSwitch;
  GoldenParams params;
};

void run(GoldenArgs& a) {
  nlohmann::json pj = goldenParamsToJson(a.params);
  pj["rsmSize"] = a.raster.rsmSize;
  pj["precision"] = a.raster.precision;
  pj["shadowKernel"] = a.raster.shadowKernel;
  pj["shadowBias"] = a.raster.shadowBias;
  pj["method"] = a.methods.method;
  recordKernel(pj, vplKernelFrom(a.kernel));
  pj["mlbVariant"] = a.methods.variant;
  pj["rsmWeights"] = a.methods.weights;
  pj["blur"] = a.blurSwitch.enabled();
  const GoldenParams params = goldenParamsFromJson(pj, "command line");
  requireWritableOutputFolder("golden", a.outDir);
  LoadedScene loaded = loadScene(a.scene);
  if (a.scene.resolution.empty()) loaded.camera.width = loaded.camera.height = 64;
  {
    MemoryEstimate m = pipelineMemory(loaded, params.rsmSize, kBytesPerCameraPixelGolden);
    const double s = std::max(0.0f, params.estimate.indirectScale);
    m.add("indirect buffer", std::ceil(loaded.camera.width * s) * std::ceil(loaded.camera.height * s), kBytesPerIndirectPixel);
    m.require("golden");
  }
  {
    std::vector<std::string> outputs = {(fs::path(a.outDir) / kGoldenManifestName).string()};
    for (const char* name : kGoldenStageNames) outputs.push_back((fs::path(a.outDir) / (std::string(name) + ".exr")).string());
    refuseOverwritingInputs("golden", outputs, sceneInputs(loaded, a.scene));
  }
  const GoldenStages stages = renderGoldenStages(loaded.scene, loaded.camera, loaded.light, params);
  const nlohmann::json manifest =
      writeGoldenSet(a.outDir, stages, params, loaded.scenePath, loaded.camera, loaded.light);
  std::printf("golden set of %s (%s) in %s\n", loaded.scenePath.c_str(), manifest["scene"]["hash"].get<std::string>().c_str(),
              a.outDir.c_str());
  for (const auto& [name, f] : manifest["files"].items())
    std::printf("  %-17s %4dx%-4d %-5s %s\n", name.c_str(), f["width"].get<int>(), f["height"].get<int>(),
                f["pixelType"].get<std::string>().c_str(), f["checksum"].get<std::string>().c_str());
}

void registerGolden(CLI::App& app, int& /*exitCode*/) {
  auto a = std::make_shared<GoldenArgs>();
  CLI::App* cmd = app.add_subcommand(
      "golden", "Write every stage of the CPU pipeline as golden files for validating a GPU port "
                "(docs/port-contract.md); G-buffer size = --resolution, default 64x64");
  addSceneOptions(*cmd, a->scene);
  cmd->add_option("-o,--output,--out", a->outDir, "Output folder (created)")->required();
  GoldenParams& p = a->params;
  const std::string g = "Pipeline";
  a->raster.rsmSize = 64;  // golden sets are small
  addRasterOptions(*cmd, a->raster);
  addMethodOptions(*cmd, a->methods, p.estimate, g);
  addKernelOptions(*cmd, a->kernel, g);
  addSamplingOptions(*cmd, p.estimate, g);
  addBlurOptions(*cmd, p.blur, a->blurSwitch, g, false);  // the golden manifest records the blur's size only
  cmd->callback([a]() { run(*a); });
}

CommandRegistrar reg(70, &registerGolden);

}  // namespace
}  // namespace rsmref::cli
