#pragma once
// The rasterization parameters of the commands that render the RSM and G-buffer but run no estimate (buffers,
// reference): rsmSize, precision, shadowKernel, shadowBias, bound from the schema (param_options.h) as estimate
// and golden bind them, so that --help is the same everywhere.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "common/contract/params.h"
#include "common/raster/gbuffer_render.h"
#include "common/raster/rsm_render.h"
#include "common/scene/scene.h"

namespace rsmref::cli {

// The schema's values (only the four rasterization parameters are bound); the RSM is a frame's 512², not a
// golden set's 64².
struct RasterOptions : GoldenParams {
  RasterOptions() { rsmSize = 512; }
};

void addRasterOptions(CLI::App& cmd, RasterOptions& o);

RsmOptions rsmOptionsFrom(const RasterOptions& o);
GBufferOptions gbufferOptionsFrom(const RasterOptions& o);
// rsmref:params' raster key: rasterParamsJson (common/contract/pipeline.h).

}  // namespace rsmref::cli
