#include "reference/cli/raster_options.h"

#include "common/contract/names.h"
#include "common/contract/pipeline.h"
#include "common/cli/param_options.h"

namespace rsmref::cli {

void addRasterOptions(CLI::App& cmd, RasterOptions& o) { addParamOptions(cmd, o, kRasterParams, "Rasterization"); }

RsmOptions rsmOptionsFrom(const RasterOptions& o) { return rsmOptionsOf(o); }

GBufferOptions gbufferOptionsFrom(const RasterOptions& o) { return gbufferOptionsOf(o); }

}  // namespace rsmref::cli
