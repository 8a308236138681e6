// rsmref buffers [SCENE] -o DIR: the thesis's first two passes and the direct light (Figs. 4.2, 4.3) as
// multi-channel OpenEXR files: DIR/rsm.exr, DIR/gbuffer.exr, DIR/direct.exr (layouts: common/raster/buffers_io.h,
// docs/conventions.md).
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "common/core/channels.h"
#include "common/core/json_text.h"
#include "common/core/error.h"
#include "common/core/image.h"
#include "common/scene/scene_json.h"
#include "common/raster/buffers_io.h"
#include "common/raster/direct.h"
#include "common/raster/gbuffer_render.h"
#include "common/raster/rsm_render.h"
#include "reference/cli/commands.h"
#include "reference/cli/options.h"
#include "reference/cli/raster_options.h"

namespace rsmref::cli {
namespace {

namespace fs = std::filesystem;

struct BuffersOptions {
  SceneOptions scene;
  RasterOptions raster;
  std::string outDir;
  bool quiet = false;
};

nlohmann::json jvec(const glm::vec3& v) { return {v.x, v.y, v.z}; }

nlohmann::json lightParams(const Light& l) {
  nlohmann::json j = {{"name", l.name},
                      {"type", enumName(kLightTypeNames, l.type)},
                      {"direction", jvec(l.direction)},
                      {"color", jvec(l.color)},
                      {"intensity", l.intensity}};
  if (l.type == LightType::Spot) {
    j["position"] = jvec(l.position);
    j["innerConeAngle"] = l.innerConeAngle;
    j["outerConeAngle"] = l.outerConeAngle;
  } else {
    j["orthoHalfExtent"] = l.orthoHalfExtent;
  }
  return j;
}

nlohmann::json cameraParams(const Camera& c) {
  return {{"eye", jvec(c.eye)}, {"target", jvec(c.target)}, {"up", jvec(c.up)}, {"yfov", c.yfov},
          {"width", c.width},   {"height", c.height},       {"znear", c.znear}, {"zfar", c.zfar}};
}

double msSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

void runBuffers(const BuffersOptions& o) {
  requireWritableOutputFolder("buffers", o.outDir);
  LoadedScene loaded = loadScene(o.scene);
  pipelineMemory(loaded, o.raster.rsmSize, kBytesPerCameraPixelBuffers).require("buffers");
  std::error_code ec;
  fs::create_directories(o.outDir, ec);
  if (ec || !fs::is_directory(o.outDir)) throw Error(o.outDir + ": cannot create the output folder");
  const std::string rsmPath = o.outDir + "/rsm.exr", gbufferPath = o.outDir + "/gbuffer.exr",
                    directPath = o.outDir + "/direct.exr";
  refuseOverwritingInputs("buffers", {rsmPath, gbufferPath, directPath}, sceneInputs(loaded, o.scene));

  const RsmOptions ro = rsmOptionsFrom(o.raster);
  const GBufferOptions go = gbufferOptionsFrom(o.raster);
  const auto t0 = std::chrono::steady_clock::now();
  const Rsm rsm = renderRsm(loaded.scene, loaded.onlyLight("stopgap", "stopgap"), ro);
  const double msRsm = msSince(t0);
  const auto t1 = std::chrono::steady_clock::now();
  const GBuffer gbuffer = renderGBuffer(loaded.scene, loaded.camera, rsm, go);
  const double msGBuffer = msSince(t1);
  const std::vector<glm::vec3> eDir = directIrradiance(gbuffer, loaded.onlyLight("stopgap", "stopgap"));
  const std::vector<glm::vec3> lDir = directRadiance(gbuffer, eDir);

  nlohmann::json params;
  params["scene"] = {{"hash", loaded.scene.contentHash}};  // identity by content, not by the path's spelling
  params["camera"] = cameraParams(loaded.camera);
  params["light"] = lightParams(loaded.onlyLight("stopgap", "stopgap"));
  params["raster"] = rasterParamsJson(o.raster, loaded.scene);
  params["rsmView"] = {{"znear", rsm.view.znear},
                       {"zfar", rsm.view.zfar},
                       {"tanHalfFov", rsm.view.tanHalfFov},
                       {"orthoHalfExtent", rsm.view.orthoHalfExtent}};
  const std::string paramsText = jsonText(params);
  const PixelType type = ro.fp16 ? PixelType::Half : PixelType::Float;
  auto stamp = [&](Image& image) {
    image.strings[channels::kAttrCommand] = "buffers";
    image.strings[channels::kAttrScene] = loaded.scenePath;
    image.strings[channels::kAttrParams] = paramsText;
  };
  Image rsmImage = rsmToImage(rsm), gbufferImage = gbufferToImage(gbuffer),
        directImage = directToImage(gbuffer, eDir, lDir);
  // The light's matrices in every file, so a port's dump of any one buffer can be reprojected.
  for (Image* image : {&gbufferImage, &directImage}) {
    image->matrices[channels::kAttrLightFromWorld] = rsm.view.lightFromWorld;
    image->matrices[channels::kAttrClipFromLight] = rsm.view.clipFromLight;
  }
  for (Image* image : {&rsmImage, &gbufferImage, &directImage}) stamp(*image);
  writeExr(rsmPath, rsmImage, type);
  writeExr(gbufferPath, gbufferImage, type);
  writeExr(directPath, directImage, type);
  if (!o.quiet) {
    size_t lit = 0, valid = 0;
    for (size_t i = 0; i < rsm.texelCount(); ++i) valid += rsm.valid[i];
    for (size_t i = 0; i < gbuffer.pixelCount(); ++i) lit += gbuffer.valid[i] && gbuffer.shadowDensity[i] < 1.0f;
    std::printf("buffers: %s (%zu triangles), light: %s, camera: %s\n", loaded.scenePath.c_str(),
                loaded.scene.triangleCount(), loaded.lightSource().c_str(), loaded.cameraSource.c_str());
    std::printf("  %s  %dx%d, %zu of %zu texels hold a surface, %.1f ms\n", rsmPath.c_str(), rsm.width, rsm.height,
                valid, rsm.texelCount(), msRsm);
    std::printf("  %s  %dx%d, %zu pixels not fully shadowed, %.1f ms\n", gbufferPath.c_str(), gbuffer.width,
                gbuffer.height, lit, msGBuffer);
    std::printf("  %s  (%s)\n", directPath.c_str(), ro.fp16 ? "half" : "float");
  }
}

void registerBuffers(CLI::App& app, int& /*exitCode*/) {
  auto opts = std::make_shared<BuffersOptions>();
  CLI::App* cmd = app.add_subcommand(
      "buffers", "Rasterize the RSM and G-buffer and compute the direct light; write rsm.exr, gbuffer.exr, direct.exr");
  addSceneOptions(*cmd, opts->scene);
  addRasterOptions(*cmd, opts->raster);
  cmd->add_option("-o,--output", opts->outDir, "Output folder (created)")->required();
  cmd->add_flag("-q,--quiet", opts->quiet, "Print nothing on success");
  cmd->callback([opts]() { runBuffers(*opts); });
}

const CommandRegistrar reg(20, &registerBuffers);

}  // namespace
}  // namespace rsmref::cli
