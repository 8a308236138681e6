#pragma once
// The rasterization options every command that renders the RSM and G-buffer shares (--rsm-size, --precision,
// --shadow-kernel, --shadow-bias), registered once here so that --help is the same everywhere.
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "common/contract/names.h"
#include "common/contract/params.h"
#include "common/raster/gbuffer_render.h"
#include "common/raster/rsm_render.h"
#include "common/scene/scene.h"

namespace rsmref::cli {

struct RasterOptions {
  int rsmSize = 512;
  std::string precision = enumName(kPrecisionNames, false);  // kPrecisionNames
  bool fp16() const { return enumFromName(kPrecisionNames, precision).value_or(false); }
  // The contract's defaults (GoldenParams); only the RSM size is larger than a golden set's.
  int shadowKernel = GoldenParams{}.shadowKernel;
  float shadowBias = GoldenParams{}.shadowBias;  // < 0: kDefaultShadowBiasFraction × the scene's bounds diagonal
};

void addRasterOptions(CLI::App& cmd, RasterOptions& o);

RsmOptions rsmOptionsFrom(const RasterOptions& o);
GBufferOptions gbufferOptionsFrom(const RasterOptions& o);
// The options as resolved for this scene (the bias in scene units), for rsmref:params.
nlohmann::json rasterParamsJson(const RasterOptions& o, const Scene& scene);

}  // namespace rsmref::cli
