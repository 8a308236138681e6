#include "reference/cli/raster_options.h"

#include "common/contract/names.h"
#include "common/raster/rasterizer.h"
#include "common/raster/shadow_density.h"

namespace rsmref::cli {

void addRasterOptions(CLI::App& cmd, RasterOptions& o) {
  const std::string group = "Rasterization";
  cmd.add_option("--rsm-size", o.rsmSize, "RSM width = height, texels (the number of pixel lights is its square)")
      ->check(CLI::Range(1, kMaxRasterSize))
      ->capture_default_str()
      ->group(group);
  cmd.add_option("--precision", o.precision,
                 "fp32, or fp16 (every buffer channel quantized to half, the thesis's RGBA16F)")
      ->check(CLI::IsMember(enumNames(kPrecisionNames)))
      ->capture_default_str()
      ->group(group);
  cmd.add_option("--shadow-kernel", o.shadowKernel, "Algorithm 4 kernel size k (k × k RSM depth samples)")
      ->check(CLI::Range(1, kMaxShadowKernel))
      ->capture_default_str()
      ->group(group);
  cmd.add_option("--shadow-bias", o.shadowBias,
                 "Algorithm 4 z-bias, scene units: RSM depths count this much farther (< 0: 2% of the scene's "
                 "bounding-box diagonal)")
      ->capture_default_str()
      ->group(group);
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
