// rsmref golden [SCENE] -o DIR: every stage of the CPU pipeline (rsm.exr, gbuffer.exr, indirect_raw.exr,
// indirect.exr, final.exr) and manifest.json, the files a GPU port is checked against (docs/port-contract.md,
// "Dump layout"). Deterministic: the same inputs give the same pixel bits on any thread count.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "common/contract/golden_set.h"
#include "common/contract/manifest.h"
#include "common/contract/seed_set.h"
#include "common/contract/statistical.h"
#include "common/core/error.h"
#include "common/core/json_text.h"
#include "reference/cli/commands.h"
#include "common/cli/options.h"
#include "common/cli/param_options.h"

namespace rsmref::cli {
namespace {

namespace fs = std::filesystem;

struct GoldenArgs {
  SceneOptions scene;
  std::string outDir;
  GoldenParams params;  // every pipeline parameter, bound to its flag; the contract's defaults
  int seeds = 0;        // --seeds K: also indirect_raw_seeds.exr (docs/port-contract.md §18)
};

// indirect_raw_seeds.exr: per-pixel mean and variance of K seeds of the pipeline's indirect_raw, listed in the
// manifest with its checksum; the manifest's "seeds" has the seeds and their image means of indirect and final
// (docs/port-contract.md §18).
void writeSeeds(const std::string& dir, const LoadedScene& loaded, const GoldenParams& params, int count,
                nlohmann::json& manifest) {
  const GoldenSeedSet set =
      renderGoldenSeedSet(loaded.scene, loaded.camera, loaded.lights[0], params, params.estimate.seed, count);
  writeExr((fs::path(dir) / analysis::kGoldenSeedsFile).string(), set.stats, PixelType::Float);
  manifest["files"][analysis::kGoldenSeedsFile] = goldenFileEntry(set.stats, PixelType::Float);
  manifest["seeds"] = seedSetJson(set);
  writeTextFileAtomic((fs::path(dir) / kGoldenManifestName).string(), jsonText(manifest, 2) + "\n");
}

void run(GoldenArgs& a) {
  const GoldenParams& params = a.params;
  checkGoldenParams(params);
  if (a.seeds == 1) throw Error("--seeds 1: a variance needs at least 2 seeds (or 0 for none)");
  requireWritableOutputFolder("golden", a.outDir);
  LoadedScene loaded = loadScene(a.scene);
  requireGoldenLights(loaded, "golden");
  if (a.scene.resolution.empty()) loaded.camera.width = loaded.camera.height = 64;
  {
    MemoryEstimate m = pipelineMemory(loaded, params.rsmSize, kBytesPerCameraPixelGolden);
    const double s = std::max(0.0f, params.estimate.indirectScale);
    m.add("indirect buffer", std::ceil(loaded.camera.width * s) * std::ceil(loaded.camera.height * s),
          kBytesPerIndirectPixel);
    m.require("golden");
  }
  {
    std::vector<std::string> outputs = {(fs::path(a.outDir) / kGoldenManifestName).string()};
    for (const ContractStage& s : contractStages()) outputs.push_back((fs::path(a.outDir) / s.file()).string());
    if (a.seeds > 0) outputs.push_back((fs::path(a.outDir) / analysis::kGoldenSeedsFile).string());
    refuseOverwritingInputs("golden", outputs, sceneInputs(loaded, a.scene));
  }
  const GoldenStages stages = renderGoldenStages(loaded.scene, loaded.camera, loaded.lights[0], params);
  nlohmann::json manifest = writeGoldenSet(a.outDir, stages, params, loaded.scenePath, loaded.camera, loaded.lights[0]);
  if (a.seeds > 0) writeSeeds(a.outDir, loaded, params, a.seeds, manifest);
  std::printf("golden set of %s (%s) in %s\n", loaded.scenePath.c_str(),
              manifest["scene"]["hash"].get<std::string>().c_str(), a.outDir.c_str());
  for (const auto& [name, f] : manifest["files"].items())
    std::printf("  %-17s %4dx%-4d %-5s %s\n", name.c_str(), f["width"].get<int>(), f["height"].get<int>(),
                f["pixelType"].get<std::string>().c_str(), f["checksum"].get<std::string>().c_str());
}

void registerGolden(CLI::App& app, int& /*exitCode*/) {
  auto a = std::make_shared<GoldenArgs>();
  CLI::App* cmd = app.add_subcommand("golden",
                                     "Write every stage of the CPU pipeline as golden files for validating a GPU port "
                                     "(docs/port-contract.md); G-buffer size = --resolution, default 64x64");
  addSceneOptions(*cmd, a->scene);
  cmd->add_option("-o,--output,--out", a->outDir, "Output folder (created)")->required();
  const std::string g = "Pipeline";
  addParamOptions(*cmd, a->params, kRasterParams, "Rasterization");
  addParamOptions(*cmd, a->params, kMethodParams, g);
  addParamOptions(*cmd, a->params, kKernelParams, g);
  addParamOptions(*cmd, a->params, kSamplingParams, g);
  addParamOptions(*cmd, a->params, kBlurParams, g);  // the blur's edge weights keep the contract's values
  cmd->add_option("--seeds", a->seeds,
                  "Also write indirect_raw_seeds.exr: per-pixel mean and variance of K more seeds of indirect_raw, "
                  "for validate --statistical (docs/port-contract.md §18); 0 = none")
      ->default_val(0)
      ->check(CLI::Range(0, 1024));
  cmd->callback([a]() { run(*a); });
}

CommandRegistrar reg(70, &registerGolden);

}  // namespace
}  // namespace rsmref::cli
