// rsmref buffers [SCENE] -o DIR: the thesis's first two passes and the direct light (Figs. 4.2, 4.3) as
// multi-channel OpenEXR files: DIR/rsm.exr, DIR/gbuffer.exr, DIR/direct.exr (layouts: common/contract/buffers_io.h,
// docs/conventions.md). Several lights, or a point light: one RSM file per light and cube face (rsmFileName),
// direct.exr summed over the lights, gbuffer.exr's shadow density the first light's; --per-light-layers adds each
// light's E_dir, L_dir and shadow density (docs/port-contract.md, "Lights").
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "common/contract/buffers_io.h"
#include "common/contract/pipeline.h"
#include "common/core/channels.h"
#include "common/core/error.h"
#include "common/core/image.h"
#include "common/core/json_text.h"
#include "common/estimate/post_process.h"
#include "common/raster/cube_faces.h"
#include "common/raster/direct.h"
#include "common/raster/gbuffer_render.h"
#include "common/raster/light_rsms.h"
#include "common/raster/rsm_render.h"
#include "common/scene/scene_json.h"
#include "reference/cli/commands.h"
#include "reference/cli/light_layers.h"
#include "common/cli/options.h"
#include "reference/cli/raster_options.h"

namespace rsmref::cli {
namespace {

namespace fs = std::filesystem;

struct BuffersOptions {
  SceneOptions scene;
  RasterOptions raster;
  std::string outDir;
  bool quiet = false;
  bool perLightLayers = false;
};

nlohmann::json jvec(const glm::vec3& v) { return {v.x, v.y, v.z}; }

nlohmann::json lightParams(const Light& l) {
  nlohmann::json j = {{"name", l.name},
                      {"type", enumName(kLightTypeNames, l.type)},
                      {"direction", jvec(l.direction)},
                      {"color", jvec(l.color)},
                      {"intensity", l.intensity}};
  if (l.type != LightType::Directional) j["position"] = jvec(l.position);
  if (l.type == LightType::Spot) {
    j["innerConeAngle"] = l.innerConeAngle;
    j["outerConeAngle"] = l.outerConeAngle;
  }
  if (l.type == LightType::Directional) j["orthoHalfExtent"] = l.orthoHalfExtent;
  return j;
}

nlohmann::json cameraParams(const Camera& c) {
  return {{"eye", jvec(c.eye)}, {"target", jvec(c.target)}, {"up", jvec(c.up)}, {"yfov", c.yfov},
          {"width", c.width},   {"height", c.height},       {"znear", c.znear}, {"zfar", c.zfar}};
}

nlohmann::json rsmViewParams(const LightView& v) {
  return {{"znear", v.znear}, {"zfar", v.zfar}, {"tanHalfFov", v.tanHalfFov}, {"orthoHalfExtent", v.orthoHalfExtent}};
}

// The RSM file of RSM `face` of light `lightIndex` (--light INDEX): rsm.exr for one spot or directional light, as
// always; otherwise rsm-<i>.exr, or rsm-<i>-<face>.exr for a point light's cube face (cubeFaceName: +x, -x, ...).
std::string rsmFileName(const LoadedScene& loaded, size_t lightIndex, const Light& light, int face) {
  if (oneSingleRsmLight(loaded)) return "rsm.exr";
  const std::string stem = "rsm-" + std::to_string(lightIndex);
  return rsmCountOf(light) == 1 ? stem + ".exr" : stem + "-" + cubeFaceName(face) + ".exr";
}

// Every RSM file's path, in light order, then face order.
std::vector<std::string> rsmPaths(const LoadedScene& loaded, const std::string& outDir) {
  std::vector<std::string> paths;
  const std::vector<size_t> indices = usedLightIndices(loaded.lightCandidates);
  for (size_t l = 0; l < loaded.lights.size(); ++l)
    for (int face = 0; face < rsmCountOf(loaded.lights[l]); ++face)
      paths.push_back(outDir + "/" + rsmFileName(loaded, indices.at(l), loaded.lights[l], face));
  return paths;
}

// The light set in the parameters: one spot or directional light as before ("light", "rsmView"); otherwise
// addLightParams' "lights" (or a point light's "light") and "rsmViews", one per RSM file in file order.
void addBuffersLightParams(nlohmann::json& params, const LoadedScene& loaded, const std::vector<LightRsms>& lights) {
  if (oneSingleRsmLight(loaded)) {
    params["light"] = lightParams(loaded.lights[0]);
    params["rsmView"] = rsmViewParams(lights[0].rsms[0].view);
    return;
  }
  addLightParams(params, loaded.lightCandidates);
  nlohmann::json views = nlohmann::json::array();
  const std::vector<size_t> indices = usedLightIndices(loaded.lightCandidates);
  for (size_t l = 0; l < lights.size(); ++l)
    for (const Rsm& rsm : lights[l].rsms) {
      nlohmann::json v = rsmViewParams(rsm.view);
      v["light"] = indices.at(l);
      if (rsm.view.cubeFace >= 0) v["cubeFace"] = cubeFaceName(rsm.view.cubeFace);
      views.push_back(v);
    }
  params["rsmViews"] = views;
}

// --per-light-layers: light<i>.E_dir and light<i>.L_dir in direct.exr, light<i>.shadow (Algorithm 4 of that light
// alone) in gbuffer.exr.
void appendBuffersLightLayers(Image& gbufferImage, Image& directImage, const LoadedScene& loaded,
                              const PipelineStages& stages, const GBufferOptions& go) {
  const GBuffer& gbuffer = stages.gbuffer;
  const std::vector<LightRsms>& lights = stages.lights;
  const std::vector<std::vector<glm::vec3>>& eDirPerLight = stages.directPerLight;
  const std::vector<size_t> indices = usedLightIndices(loaded.lightCandidates);
  std::vector<std::vector<glm::vec3>> lDir(lights.size());
  std::vector<std::vector<float>> shadow(lights.size());
  std::vector<ImageLayer> directLayers, shadowLayers;
  for (size_t l = 0; l < lights.size(); ++l) {
    lDir[l] = directRadiance(gbuffer, eDirPerLight[l]);
    shadow[l] = l == 0 ? gbuffer.shadowDensity
                       : shadowDensityOf(gbuffer, lights[l], go.shadowKernel, stages.shadowBias, go.fp16);
    directLayers.push_back({channels::perLight(indices[l], channels::kDirect), &eDirPerLight[l], nullptr});
    directLayers.push_back({channels::perLight(indices[l], channels::kRadianceDirect), &lDir[l], nullptr});
    shadowLayers.push_back({channels::perLight(indices[l], channels::kShadowDensity), nullptr, &shadow[l]});
  }
  appendLayers(directImage, directLayers);
  appendLayers(gbufferImage, shadowLayers);
}

// Several lights add E_dir per light; --per-light-layers per light E_dir, L_dir and shadow in the images (each
// copied once more by appendLayers) and L_dir, shadow beside them: about 100 bytes per pixel and light.
void requireBuffersMemory(const LoadedScene& loaded, const BuffersOptions& o) {
  MemoryEstimate m = pipelineMemory(loaded, o.raster.rsmSize, kBytesPerCameraPixelBuffers);
  const double lights = static_cast<double>(loaded.lights.size()),
               pixels = double(loaded.camera.width) * loaded.camera.height;
  if (lights > 1) m.add("direct light per light", lights * pixels, 12);
  if (o.perLightLayers) m.add("per-light layers", lights * pixels, 2 * (12 + 12 + 4) + 12 + 4);
  m.require("buffers");
}

// One line per RSM file; the time on the line for one RSM, after the lines for several (they render together).
void printRsmLines(const std::vector<LightRsms>& lights, const std::vector<std::string>& rsmFiles, double msRsm) {
  size_t file = 0;
  for (const LightRsms& light : lights)
    for (const Rsm& rsm : light.rsms) {
      size_t valid = 0;
      for (size_t i = 0; i < rsm.texelCount(); ++i) valid += rsm.valid[i];
      std::printf("  %s  %dx%d, %zu of %zu texels hold a surface", rsmFiles.at(file++).c_str(), rsm.width, rsm.height,
                  valid, rsm.texelCount());
      if (rsmFiles.size() == 1) std::printf(", %.1f ms", msRsm);
      std::printf("\n");
    }
  if (rsmFiles.size() > 1) std::printf("  %zu RSMs, %.1f ms\n", rsmFiles.size(), msRsm);
}

// A file per RSM: 1000 point lights were 6,000 EXRs and six minutes at 8x8 without a word (issue 35). Past this
// many the lights are to be picked.
constexpr size_t kMaxRsmFiles = 96;
void requireBoundedRsmFiles(const LoadedScene& loaded) {
  size_t files = 0;
  for (const Light& l : loaded.lights) files += rsmCountOf(l);
  if (files <= kMaxRsmFiles) return;
  throw Error("buffers: the " + std::to_string(loaded.lights.size()) + " lights in use need " + std::to_string(files) +
              " RSM files (a point light has 6), over the " + std::to_string(kMaxRsmFiles) +
              " buffers writes; pick the lights to write with --light NAME|INDEX (repeatable; rsmref info lists "
              "them)");
}

void runBuffers(const BuffersOptions& o) {
  requireWritableOutputFolder("buffers", o.outDir);
  LoadedScene loaded = loadScene(o.scene);
  requireBoundedRsmFiles(loaded);
  requireBuffersMemory(loaded, o);
  std::error_code ec;
  fs::create_directories(o.outDir, ec);
  if (ec || !fs::is_directory(o.outDir)) throw Error(o.outDir + ": cannot create the output folder");
  const std::vector<std::string> rsmFiles = rsmPaths(loaded, o.outDir);
  const std::string gbufferPath = o.outDir + "/gbuffer.exr", directPath = o.outDir + "/direct.exr";
  std::vector<std::string> outputs = rsmFiles;
  outputs.insert(outputs.end(), {gbufferPath, directPath});
  refuseOverwritingInputs("buffers", outputs, sceneInputs(loaded, o.scene));

  const PipelineStages stages =
      runPipeline(loaded.scene, loaded.camera, loaded.lights, o.raster, {}, PipelineEnd::Direct);
  const std::vector<LightRsms>& lights = stages.lights;
  const GBuffer& gbuffer = stages.gbuffer;
  const double msRsm = 1000.0 * stages.times.rsm, msGBuffer = 1000.0 * stages.times.gbuffer;
  const std::vector<glm::vec3> eDir = sumLayers(stages.directPerLight);
  const std::vector<glm::vec3> lDir = directRadiance(gbuffer, eDir);

  nlohmann::json params;
  params["scene"] = {{"hash", loaded.scene.contentHash}};  // identity by content, not by the path's spelling
  params["camera"] = cameraParams(loaded.camera);
  params["raster"] = rasterParamsJson(o.raster, loaded.scene);
  addBuffersLightParams(params, loaded, lights);
  if (o.perLightLayers) params["perLightLayers"] = true;
  const std::string paramsText = jsonText(params);
  const PixelType type = o.raster.fp16 ? PixelType::Half : PixelType::Float;
  auto stamp = [&](Image& image) {
    image.strings[channels::kAttrCommand] = "buffers";
    image.strings[channels::kAttrScene] = loaded.scenePath;
    image.strings[channels::kAttrParams] = paramsText;
  };
  Image gbufferImage = gbufferToImage(gbuffer), directImage = directToImage(gbuffer, eDir, lDir);
  // The light's matrices in every file, so a port's dump of any one buffer can be reprojected; several RSMs: each
  // RSM file has its own (rsmToImage), gbuffer.exr and direct.exr none.
  if (oneSingleRsmLight(loaded))
    for (Image* image : {&gbufferImage, &directImage}) {
      image->matrices[channels::kAttrLightFromWorld] = lights[0].rsms[0].view.lightFromWorld;
      image->matrices[channels::kAttrClipFromLight] = lights[0].rsms[0].view.clipFromLight;
    }
  if (o.perLightLayers)
    appendBuffersLightLayers(gbufferImage, directImage, loaded, stages, gbufferOptionsFrom(o.raster));
  for (Image* image : {&gbufferImage, &directImage}) stamp(*image);
  for (size_t file = 0, l = 0; l < lights.size(); ++l)
    for (const Rsm& rsm : lights[l].rsms) {
      Image rsmImage = rsmToImage(rsm);
      stamp(rsmImage);
      writeExr(rsmFiles.at(file++), rsmImage, type);
    }
  writeExr(gbufferPath, gbufferImage, type);
  writeExr(directPath, directImage, type);
  if (!o.quiet) {
    size_t lit = 0;
    for (size_t i = 0; i < gbuffer.pixelCount(); ++i) lit += gbuffer.valid[i] && gbuffer.shadowDensity[i] < 1.0f;
    std::printf("buffers: %s (%zu triangles), light: %s, camera: %s\n", loaded.scenePath.c_str(),
                loaded.scene.triangleCount(), loaded.lightSource().c_str(), loaded.cameraSource.c_str());
    printRsmLines(lights, rsmFiles, msRsm);
    std::printf("  %s  %dx%d, %zu pixels not fully shadowed, %.1f ms\n", gbufferPath.c_str(), gbuffer.width,
                gbuffer.height, lit, msGBuffer);
    std::printf("  %s  (%s)\n", directPath.c_str(), o.raster.fp16 ? "half" : "float");
  }
}

void registerBuffers(CLI::App& app, int& /*exitCode*/) {
  auto opts = std::make_shared<BuffersOptions>();
  CLI::App* cmd = app.add_subcommand(
      "buffers",
      "Rasterize the RSM and G-buffer and compute the direct light; write rsm.exr, gbuffer.exr, direct.exr (several "
      "lights or a point light: rsm-<i>.exr, rsm-<i>-<face>.exr per light and cube face, direct light summed)");
  addSceneOptions(*cmd, opts->scene);
  addRasterOptions(*cmd, opts->raster);
  cmd->add_option("-o,--output", opts->outDir, "Output folder (created)")->required();
  cmd->add_flag("-q,--quiet", opts->quiet, "Print nothing on success");
  addPerLightLayersOption(*cmd, opts->perLightLayers, "Lights");
  cmd->callback([opts]() { runBuffers(*opts); });
}

const CommandRegistrar reg(20, &registerBuffers);

}  // namespace
}  // namespace rsmref::cli
