#include "reference/cli/raster_options.h"

#include "common/contract/names.h"
#include "common/raster/rasterizer.h"
#include "common/raster/shadow_density.h"
#include "reference/cli/param_options.h"

namespace rsmref::cli {

void addRasterOptions(CLI::App& cmd, RasterOptions& o) {
  const std::string group = "Rasterization";
  addParamOption(cmd, "rsmSize", o.rsmSize, group);
  addParamOption(cmd, "precision", o.precision, group);
  addParamOption(cmd, "shadowKernel", o.shadowKernel, group);
  addParamOption(cmd, "shadowBias", o.shadowBias, group);
}

RsmOptions rsmOptionsFrom(const RasterOptions& o) {
  RsmOptions r;
  r.size = o.rsmSize;
  r.fp16 = o.fp16();
  return r;
}

GBufferOptions gbufferOptionsFrom(const RasterOptions& o) {
  GBufferOptions g;
  g.shadowKernel = o.shadowKernel;
  g.shadowBias = o.shadowBias;
  g.fp16 = o.fp16();
  return g;
}

nlohmann::json rasterParamsJson(const RasterOptions& o, const Scene& scene) {
  return {{"rsmSize", o.rsmSize},
          {"precision", o.precision},
          {"shadowKernel", o.shadowKernel},
          {"shadowBias", resolveShadowBias(scene, gbufferOptionsFrom(o))}};
}

}  // namespace rsmref::cli
