// rsmref estimate [SCENE] --method rsm|radial|mlb -o FILE.exr: the thesis's pipeline on the CPU (chapter 4):
// RSM and G-buffer (the raster stage), RSM sampling at the indirect resolution (common/estimate/estimator.h),
// upsampling + edge-aware blur (post_process.h), composition with the direct light. Writes the reference's
// channels plus E_ind_raw (docs/port-contract.md §11). Several lights: every RSM sampled, the indirect buffers
// summed before the post-processing (light_estimate.h), E_dir summed, per-light layers on request
// (docs/port-contract.md, "Lights").
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "common/core/channels.h"
#include "common/core/json_text.h"
#include "common/core/error.h"
#include "common/core/image.h"
#include "common/core/timer.h"
#include "common/core/version.h"
#include "common/estimate/estimator.h"
#include "common/estimate/light_estimate.h"
#include "common/estimate/post_process.h"
#include "common/raster/direct.h"
#include "common/raster/gbuffer_render.h"
#include "common/raster/light_rsms.h"
#include "common/raster/rsm_render.h"
#include "common/scene/scene_json.h"
#include "reference/cli/commands.h"
#include "reference/cli/estimate_command.h"
#include "reference/cli/estimator_options.h"
#include "reference/cli/options.h"
#include "reference/cli/kernel_options.h"
#include "reference/cli/light_layers.h"
#include "reference/cli/raster_options.h"

namespace rsmref::cli {
namespace {

// The buffers and timings of one run, for the EXR's header and the summary line.
struct EstimateRun {
  EstimateOptions options;
  BlurOptions blur;
  double tRsm = 0, tGBuffer = 0, tSampling = 0, tPost = 0;
  double tPrepare = 0;                    // the Estimators' RSM preparation (not in tSampling, as before)
  std::vector<double> tSamplingPerLight;  // several lights: each light's sampling, in light order
  float rmaxTexels = 0.0f;
};

nlohmann::json estimateParams(const EstimateArgs& a, const EstimateRun& r, const LoadedScene& loaded,
                              const IndirectBuffer& indirect, const GBuffer& gbuffer) {
  const EstimateOptions& o = r.options;
  const BlurOptions& blur = r.blur;
  nlohmann::json params = {
      {"method", a.methods.method},
      {"paths", o.paths},
      {"samplesPerPath", o.samplesPerPath},
      {"slots", o.slots},
      {"mlbVariant", a.methods.variant},
      {"rsmSamples", o.rsmSamples},
      {"rsmWeights", a.methods.weights},
      {"rmax", o.rmax},
      {"rmaxTexels", r.rmaxTexels},
      {"angleJitter", o.angleJitter},
      {"scaleJitter", o.scaleJitter},
      {"seed", o.seed},
      {"indirectScale", o.indirectScale},
      {"indirectWidth", indirect.width},
      {"indirectHeight", indirect.height},
      {"blur", blur.enabled},
      {"blurSize", blur.size},
      {"blurDepthTolerance", blur.depthTolerance},
      {"blurNormalExponent", blur.normalExponent},
      {"blurSeparable", blur.separable},
      {"precision", a.raster.precision},
      {"width", gbuffer.width},
      {"height", gbuffer.height},
      {"cameraSource", loaded.cameraSource},
      {"lightSource", loaded.lightSource()},
  };
  const nlohmann::json rasterParams = rasterParamsJson(a.raster, loaded.scene);
  for (const auto& [key, value] : rasterParams.items()) params[key] = value;
  recordKernel(params, o.kernel);
  // What compare's sameness check reads (common/analysis/sameness.h), under the reference's keys: the scene by
  // content, the camera and the light set.
  params["scene"] = {{"hash", loaded.scene.contentHash}};
  params["camera"] = cameraToJson(loaded.camera);
  addLightParams(params, loaded.lightCandidates);
  if (a.perLightLayers) params["perLightLayers"] = true;
  return params;
}

nlohmann::json estimateStats(const EstimatorStats& st, const EstimateRun& r) {
  nlohmann::json stats = {
      {"pixels", st.pixels},
      {"pixelsBehindLight", st.pixelsBehindLight},
      {"samplesRetrieved", st.samplesRetrieved},
      {"samplesOutside", st.samplesOutside},
      {"samplesInvalid", st.samplesInvalid},
      {"samplesBeyondRmax", st.samplesBeyondRmax},
      {"samplesOccluded", st.samplesOccluded},
      {"secondsRsm", r.tRsm},
      {"secondsGBuffer", r.tGBuffer},
      {"secondsSampling", r.tSampling},
      {"secondsPostProcess", r.tPost},
  };
  if (r.tSamplingPerLight.size() > 1) {
    stats["secondsSamplingPerLight"] = r.tSamplingPerLight;
    stats["secondsPrepareRsms"] = r.tPrepare;
  }
  return stats;
}

EstimateRun optionsOf(const EstimateArgs& a) {
  EstimateRun r;
  r.options = a.est;
  applyMethodOptions(a.methods, r.options);
  r.options.kernel = vplKernelFrom(a.kernel);
  r.options.fp16 = a.raster.fp16();
  r.blur = a.blurOptions;
  r.blur.enabled = a.blurSwitch.enabled();
  return r;
}

// --per-light-layers, per light and camera pixel: its post-processed frame (3 RGB), E_dir, and seven RGB layers
// in the image, which appendLayers copies once more.
constexpr double kBytesPerCameraPixelLightLayers = 3 * 12 + 12 + 2 * 7 * 12;

void requireEstimateMemory(const LoadedScene& loaded, const EstimateArgs& a, const EstimateOptions& o) {
  MemoryEstimate m = pipelineMemory(loaded, a.raster.rsmSize, kBytesPerCameraPixelEstimate);
  const double s = std::max(0.0f, o.indirectScale);
  const double indirectPixels = std::ceil(loaded.camera.width * s) * std::ceil(loaded.camera.height * s);
  const double lights = static_cast<double>(loaded.lights.size());
  m.add("indirect buffer", indirectPixels, kBytesPerIndirectPixel);
  // Several lights: each light's own buffer besides the sum, and E_dir per light.
  if (lights > 1) m.add("indirect buffer per light", lights * indirectPixels, kBytesPerIndirectPixel);
  if (lights > 1) m.add("direct light per light", lights * loaded.camera.width * loaded.camera.height, 12);
  if (a.perLightLayers)
    m.add("per-light layers", lights * loaded.camera.width * loaded.camera.height, kBytesPerCameraPixelLightLayers);
  m.require("estimate");
}

// radial and mlb sample one RSM's texel grid: a point light (a cube of six) is refused, naming it and --light.
void requireEstimateLights(const LoadedScene& loaded, const EstimateArgs& a, const EstimateOptions& o) {
  if (o.method == EstimateMethod::Rsm) return;
  requireLightTypes(loaded, "estimate", {LightType::Spot, LightType::Directional},
                    "the radial pattern of --method " + a.methods.method +
                        " has no cube version of (--method rsm samples cube faces)");
}

// "OUT: mlb estimate of SCENE, 64x64 (indirect 32x32), sampling 1.2 ms, ...": what the command prints.
std::string summaryLine(const EstimateArgs& a, const EstimateRun& r, const LoadedScene& loaded, const GBuffer& gbuffer,
                        const IndirectBuffer& indirect) {
  const char* format =
      "%s: %s estimate of %s, %dx%d (indirect %dx%d), sampling %.1f ms, post-processing %.1f ms, "
      "%llu samples retrieved, %llu occluded";
  auto print = [&](char* out, size_t size) {
    return std::snprintf(out, size, format, a.output.c_str(), a.methods.method.c_str(), loaded.scenePath.c_str(),
                         gbuffer.width, gbuffer.height, indirect.width, indirect.height, r.tSampling * 1e3,
                         r.tPost * 1e3, static_cast<unsigned long long>(indirect.stats.samplesRetrieved),
                         static_cast<unsigned long long>(indirect.stats.samplesOccluded));
  };
  std::string line(static_cast<size_t>(std::max(0, print(nullptr, 0))), '\0');
  print(line.data(), line.size() + 1);
  if (!oneSingleRsmLight(loaded))
    line += ", " + std::to_string(loaded.lights.size()) + " light" + (loaded.lights.size() == 1 ? "" : "s") + " (" +
            std::to_string(rsmCountOf(loaded.lights)) + " RSMs)";
  return line;
}

// Every light's indirect buffer (light_estimate.h), in light order; the sampling time (each light's and the sum's)
// in r.tSampling, as one light's always was, the RSM preparation in r.tPrepare.
std::vector<IndirectBuffer> estimateEveryLight(const std::vector<LightRsms>& lights, const GBuffer& gbuffer,
                                               EstimateRun& r) {
  std::vector<IndirectBuffer> perLight;
  perLight.reserve(lights.size());
  for (const LightRsms& light : lights) {
    LightEstimateTimes t;
    perLight.push_back(estimateLight(light, gbuffer, r.options, &t));
    r.tSamplingPerLight.push_back(t.secondsSampling);
    r.tSampling += t.secondsSampling;
    r.tPrepare += t.secondsPrepare;
  }
  return perLight;
}

// --per-light-layers: each light's own indirect buffer post-processed and composed with its own E_dir.
void appendEveryLightsLayers(Image& img, const LoadedScene& loaded, const GBuffer& gbuffer, const EstimateRun& r,
                             const std::vector<IndirectBuffer>& perLight,
                             const std::vector<std::vector<glm::vec3>>& directPerLight) {
  const std::vector<size_t> indices = usedLightIndices(loaded.lightCandidates);
  for (size_t l = 0; l < perLight.size(); ++l)
    appendLightLayers(img, gbuffer, indices.at(l), postProcess(perLight[l], gbuffer, r.blur), directPerLight[l]);
}

}  // namespace

std::string runEstimate(const EstimateArgs& a) {
  EstimateRun r = optionsOf(a);
  requireWritableOutputFile("estimate", a.output);
  LoadedScene loaded = loadScene(a.scene);
  requireEstimateLights(loaded, a, r.options);
  requireEstimateMemory(loaded, a, r.options);
  refuseOverwritingInputs("estimate", {a.output}, sceneInputs(loaded, a.scene));

  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<LightRsms> lights = renderLightRsms(loaded.scene, loaded.lights, rsmOptionsFrom(a.raster));
  r.tRsm = secondsSince(t0);
  const auto t1 = std::chrono::steady_clock::now();
  const GBufferOptions go = gbufferOptionsFrom(a.raster);
  const GBuffer gbuffer = renderGBuffer(loaded.scene, loaded.camera, lights[0], go);
  r.tGBuffer = secondsSince(t1);

  r.rmaxTexels = rmaxTexelsOf(r.options, lights[0].rsms[0].width);  // every RSM has --rsm-size texels a side
  const std::vector<IndirectBuffer> perLight = estimateEveryLight(lights, gbuffer, r);
  const auto t2 = std::chrono::steady_clock::now();
  const IndirectBuffer indirect = sumIndirect(perLight, r.options.fp16);
  if (perLight.size() > 1) r.tSampling += secondsSince(t2);
  const auto t3 = std::chrono::steady_clock::now();
  const EstimateFrame frame = postProcess(indirect, gbuffer, r.blur);
  r.tPost = secondsSince(t3);
  const std::vector<std::vector<glm::vec3>> directPerLight =
      directIrradiancePerLight(gbuffer, lights, go.shadowKernel, resolveShadowBias(loaded.scene, go), go.fp16);
  Image img = composeEstimateImage(gbuffer, frame, sumLayers(directPerLight));
  if (a.perLightLayers) appendEveryLightsLayers(img, loaded, gbuffer, r, perLight, directPerLight);

  img.strings[channels::kAttrVersion] = versionString();
  img.strings[channels::kAttrCommand] = "estimate";
  img.strings[channels::kAttrScene] = loaded.scenePath;
  img.strings[channels::kAttrParams] = jsonText(estimateParams(a, r, loaded, indirect, gbuffer));
  img.strings[channels::kAttrStats] = jsonText(estimateStats(indirect.stats, r));
  // The light's matrices where there is one RSM; several RSMs have theirs in `rsmref buffers`' rsm-*.exr.
  if (oneSingleRsmLight(loaded)) {
    img.matrices[channels::kAttrLightFromWorld] = lights[0].rsms[0].view.lightFromWorld;
    img.matrices[channels::kAttrClipFromLight] = lights[0].rsms[0].view.clipFromLight;
  }
  img.matrices[channels::kAttrCameraFromWorld] = gbuffer.cameraFromWorld;
  img.matrices[channels::kAttrClipFromCamera] = gbuffer.clipFromCamera;
  // A non-finite estimate is a bug or an option out of range, never an output (issue 17).
  if (const std::string problem = nonFiniteProblem(img); !problem.empty())
    throw Error("estimate: the estimate's " + problem + "; nothing written");
  writeExr(a.output, img);
  return a.quiet ? std::string() : summaryLine(a, r, loaded, gbuffer, indirect);
}

CLI::App* addEstimateCommand(CLI::App& app, EstimateArgs& a) {
  CLI::App* cmd = app.add_subcommand(
      "estimate",
      "The thesis's estimators on the CPU: original RSM, the radial pattern (Algorithm 1) and the "
      "micro linear buffer (Algorithms 2, 3, 5+6), with upsampling, edge-aware blur and composition");
  addSceneOptions(*cmd, a.scene);
  cmd->add_option("-o,--output", a.output, "Output OpenEXR file")->required();
  addRasterOptions(*cmd, a.raster);
  const std::string g = "Estimator";
  EstimateOptions& e = a.est;
  addMethodOptions(*cmd, a.methods, e, g);
  addKernelOptions(*cmd, a.kernel, g);
  addSamplingOptions(*cmd, e, g);
  addBlurOptions(*cmd, a.blurOptions, a.blurSwitch, "Post processing", true);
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
