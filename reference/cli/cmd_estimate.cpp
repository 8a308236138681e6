// rsmref estimate [SCENE] --method rsm|radial|mlb -o FILE.exr: the thesis's pipeline on the CPU (chapter 4),
// runPipeline (common/contract/pipeline.h): RSM and G-buffer, RSM sampling at the indirect resolution, upsampling
// + edge-aware blur, composition with the direct light. Writes the reference's channels plus E_ind_raw
// (docs/port-contract.md §11). Several lights: every RSM sampled, the indirect buffers summed before the
// post-processing, E_dir summed, per-light layers on request (docs/port-contract.md, "Lights"). This file parses,
// calls and writes.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "common/contract/pipeline.h"
#include "common/core/channels.h"
#include "common/core/error.h"
#include "common/core/image.h"
#include "common/core/json_text.h"
#include "common/core/version.h"
#include "common/scene/scene_json.h"
#include "reference/cli/commands.h"
#include "reference/cli/estimate_command.h"
#include "reference/cli/light_layers.h"
#include "common/cli/options.h"
#include "common/cli/param_options.h"

namespace rsmref::cli {
namespace {

// rsmref:params: every pipeline parameter (goldenParamsToJson, the bias as resolved) and what the run adds.
nlohmann::json estimateParams(const GoldenParams& p, bool perLightLayers, const LoadedScene& loaded,
                              const PipelineStages& s) {
  nlohmann::json params = goldenParamsToJson(p);
  params["shadowBias"] = s.shadowBias;
  params["rmaxTexels"] = rmaxTexelsOf(p.estimate, s.lights[0].rsms[0].width);  // every RSM is rsmSize²
  params["indirectWidth"] = s.indirectRaw.width;
  params["indirectHeight"] = s.indirectRaw.height;
  params["width"] = s.gbuffer.width;
  params["height"] = s.gbuffer.height;
  params["cameraSource"] = loaded.cameraSource;
  params["lightSource"] = loaded.lightSource();
  // What compare's sameness check reads (common/analysis/sameness.h), under the reference's keys: the scene by
  // content, the camera and the light set.
  params["scene"] = {{"hash", loaded.scene.contentHash}};
  params["camera"] = cameraToJson(loaded.camera);
  addLightParams(params, loaded.lightCandidates);
  if (perLightLayers) params["perLightLayers"] = true;
  return params;
}

nlohmann::json estimateStats(const EstimatorStats& st, const PipelineTimes& t) {
  nlohmann::json stats = {
      {"pixels", st.pixels},
      {"pixelsBehindLight", st.pixelsBehindLight},
      {"samplesRetrieved", st.samplesRetrieved},
      {"samplesOutside", st.samplesOutside},
      {"samplesInvalid", st.samplesInvalid},
      {"samplesBeyondRmax", st.samplesBeyondRmax},
      {"samplesOccluded", st.samplesOccluded},
      {"secondsRsm", t.rsm},
      {"secondsGBuffer", t.gbuffer},
      {"secondsSampling", t.sampling},
      {"secondsPostProcess", t.post},
  };
  if (t.samplingPerLight.size() > 1) {
    stats["secondsSamplingPerLight"] = t.samplingPerLight;
    stats["secondsPrepareRsms"] = t.prepare;
  }
  return stats;
}

// --per-light-layers, per light and camera pixel: its post-processed frame (3 RGB), E_dir, and seven RGB layers
// in the image, which appendLayers copies once more.
constexpr double kBytesPerCameraPixelLightLayers = 3 * 12 + 12 + 2 * 7 * 12;

void requireEstimateMemory(const LoadedScene& loaded, const GoldenParams& params, bool perLightLayers) {
  MemoryEstimate m = pipelineMemory(loaded, params.rsmSize, kBytesPerCameraPixelEstimate);
  const double s = std::max(0.0f, params.estimate.indirectScale);
  const double indirectPixels = std::ceil(loaded.camera.width * s) * std::ceil(loaded.camera.height * s);
  const double lights = static_cast<double>(loaded.lights.size());
  m.add("indirect buffer", indirectPixels, kBytesPerIndirectPixel);
  // Several lights: each light's own buffer besides the sum, and E_dir per light.
  if (lights > 1) m.add("indirect buffer per light", lights * indirectPixels, kBytesPerIndirectPixel);
  if (lights > 1) m.add("direct light per light", lights * loaded.camera.width * loaded.camera.height, 12);
  if (perLightLayers)
    m.add("per-light layers", lights * loaded.camera.width * loaded.camera.height, kBytesPerCameraPixelLightLayers);
  m.require("estimate");
}

// radial and mlb sample one RSM's texel grid: a point light (a cube of six) is refused, naming it and --light.
void requireEstimateLights(const LoadedScene& loaded, const GoldenParams& params) {
  const EstimateMethod method = params.estimate.method;
  if (method == EstimateMethod::Rsm) return;
  requireLightTypes(loaded, "estimate", {LightType::Spot, LightType::Directional},
                    "the radial pattern of --method " + enumName(kEstimateMethodNames, method) +
                        " has no cube version of (--method rsm samples cube faces)");
}

// "OUT: mlb estimate of SCENE, 64x64 (indirect 32x32), sampling 1.2 ms, ...": what the command prints.
std::string summaryLine(const EstimateArgs& a, const LoadedScene& loaded, const PipelineStages& s) {
  const char* format =
      "%s: %s estimate of %s, %dx%d (indirect %dx%d), sampling %.1f ms, post-processing %.1f ms, "
      "%llu samples retrieved, %llu occluded";
  const IndirectBuffer& indirect = s.indirectRaw;
  const std::string& method = enumName(kEstimateMethodNames, a.params.estimate.method);
  auto print = [&](char* out, size_t size) {
    return std::snprintf(out, size, format, a.output.c_str(), method.c_str(), loaded.scenePath.c_str(), s.gbuffer.width,
                         s.gbuffer.height, indirect.width, indirect.height, s.times.sampling * 1e3, s.times.post * 1e3,
                         static_cast<unsigned long long>(indirect.stats.samplesRetrieved),
                         static_cast<unsigned long long>(indirect.stats.samplesOccluded));
  };
  std::string line(static_cast<size_t>(std::max(0, print(nullptr, 0))), '\0');
  print(line.data(), line.size() + 1);
  if (!oneSingleRsmLight(loaded))
    line += ", " + std::to_string(loaded.lights.size()) + " light" + (loaded.lights.size() == 1 ? "" : "s") + " (" +
            std::to_string(rsmCountOf(loaded.lights)) + " RSMs)";
  return line;
}

}  // namespace

void requireEstimateRuns(const LoadedScene& loaded, const GoldenParams& params, bool perLightLayers) {
  requireEstimateLights(loaded, params);
  requireEstimateMemory(loaded, params, perLightLayers);
}

std::string runEstimate(const EstimateArgs& a, const LoadedScene* preloaded) {
  requireWritableOutputFile("estimate", a.output);
  std::unique_ptr<LoadedScene> own;
  if (!preloaded) own = std::make_unique<LoadedScene>(loadScene(a.scene));
  const LoadedScene& loaded = preloaded ? *preloaded : *own;
  requireEstimateRuns(loaded, a.params, a.perLightLayers);
  refuseOverwritingInputs("estimate", {a.output}, sceneInputs(loaded, a.scene));

  const PipelineStages s = runPipeline(loaded.scene, loaded.camera, loaded.lights, a.params);
  writeExr(a.output, estimateImage(loaded, a.params, s, a.perLightLayers));
  return a.quiet ? std::string() : summaryLine(a, loaded, s);
}

Image estimateImage(const LoadedScene& loaded, const GoldenParams& params, const PipelineStages& s,
                    bool perLightLayers) {
  Image img = s.final;
  if (perLightLayers) appendPerLightLayers(img, s, params, usedLightIndices(loaded.lightCandidates));

  img.strings[channels::kAttrVersion] = versionString();
  img.strings[channels::kAttrCommand] = "estimate";
  img.strings[channels::kAttrScene] = loaded.scenePath;
  img.strings[channels::kAttrParams] = jsonText(estimateParams(params, perLightLayers, loaded, s));
  img.strings[channels::kAttrStats] = jsonText(estimateStats(s.indirectRaw.stats, s.times));
  // The light's matrices where there is one RSM; several RSMs have theirs in `rsmref buffers`' rsm-*.exr.
  if (oneSingleRsmLight(loaded)) {
    img.matrices[channels::kAttrLightFromWorld] = s.lights[0].rsms[0].view.lightFromWorld;
    img.matrices[channels::kAttrClipFromLight] = s.lights[0].rsms[0].view.clipFromLight;
  }
  img.matrices[channels::kAttrCameraFromWorld] = s.gbuffer.cameraFromWorld;
  img.matrices[channels::kAttrClipFromCamera] = s.gbuffer.clipFromCamera;
  // A non-finite estimate is a bug or an option out of range, never an output (issue 17).
  if (const std::string problem = nonFiniteProblem(img); !problem.empty())
    throw Error("estimate: the estimate's " + problem + "; nothing written");
  return img;
}

CLI::App* addEstimateCommand(CLI::App& app, EstimateArgs& a) {
  CLI::App* cmd = app.add_subcommand(
      "estimate",
      "The thesis's estimators on the CPU: original RSM, the radial pattern (Algorithm 1) and the "
      "micro linear buffer (Algorithms 2, 3, 5+6), with upsampling, edge-aware blur and composition");
  addSceneOptions(*cmd, a.scene);
  cmd->add_option("-o,--output", a.output, "Output OpenEXR file")->required();
  addParamOptions(*cmd, a.params, kRasterParams, "Rasterization");
  addParamOptions(*cmd, a.params, kMethodParams, "Estimator");
  addParamOptions(*cmd, a.params, kKernelParams, "Estimator");
  addParamOptions(*cmd, a.params, kSamplingParams, "Estimator");
  addParamOptions(*cmd, a.params, kBlurParams, "Post processing");
  addParamOptions(*cmd, a.params, kBlurEdgeParams, "Post processing");
  addPerLightLayersOption(*cmd, a.perLightLayers, "Post processing");
  cmd->add_flag("-q,--quiet", a.quiet, "Print nothing on success (no summary line; warnings and errors still)");
  return cmd;
}

namespace {

void registerEstimate(CLI::App& app, int& /*exitCode*/) {
  auto a = std::make_shared<EstimateArgs>();
  addEstimateCommand(app, *a)->callback([a]() {
    if (const std::string summary = runEstimate(*a); !summary.empty()) std::printf("%s\n", summary.c_str());
  });
}

CommandRegistrar reg(40, &registerEstimate);

}  // namespace
}  // namespace rsmref::cli
