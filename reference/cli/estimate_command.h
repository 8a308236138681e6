#pragma once
// `rsmref estimate`'s options and run, callable in process: the command itself (cmd_estimate.cpp) and
// `rsmref sweep`, which parses its --estimate-args once with the same parser and then runs one estimate per grid
// point with that point's parameter values (no argument lists). The pipeline is runPipeline's
// (common/contract/pipeline.h); this file parses, calls and writes.
#include <string>

#include <CLI/CLI.hpp>

#include "common/contract/params.h"
#include "common/contract/pipeline.h"
#include "common/core/image.h"
#include "common/cli/options.h"

namespace rsmref::cli {

// The contract's defaults (GoldenParams{}) but for the RSM size: an estimate's RSM is 512² (a golden set's 64²).
inline GoldenParams estimateDefaults() {
  GoldenParams p;
  p.rsmSize = 512;
  return p;
}

struct EstimateArgs {
  SceneOptions scene;
  std::string output;
  GoldenParams params = estimateDefaults();  // every pipeline parameter, bound to its flag
  bool perLightLayers = false;               // --per-light-layers
  bool quiet = false;                        // -q: no summary line
};

// Adds the `estimate` subcommand with every option into a (no callback: the caller runs runEstimate).
CLI::App* addEstimateCommand(CLI::App& app, EstimateArgs& a);

// What the estimate refuses before it allocates anything: radial and mlb on a point light (no cube version of
// their pattern), and a peak memory over the limit in force (--max-memory, $RSMREF_MAX_MEMORY, 3/4 of the RAM).
// Throws Error with the command's message; runEstimate and the Python module's estimate call it.
void requireEstimateRuns(const LoadedScene& loaded, const GoldenParams& params, bool perLightLayers = false);

// The image `rsmref estimate` writes from the pipeline's stages: s.final, each light's layers where perLightLayers,
// and the header (rsmref:params with what the run resolved, rsmref:stats, the matrices). Throws Error where a value
// is not finite (never an output). runEstimate and the Python module's estimate call it.
Image estimateImage(const LoadedScene& loaded, const GoldenParams& params, const PipelineStages& s,
                    bool perLightLayers);

// The thesis's pipeline on the CPU (runPipeline) for the parsed options; writes a.output and returns the
// one-line summary the command prints ("" with -q, as reference's -q). Throws Error/InputError as the command
// reports them. loaded: the scene already loaded for a (sweep loads it once for every point), else loaded here.
std::string runEstimate(const EstimateArgs& a, const LoadedScene* loaded = nullptr);

}  // namespace rsmref::cli
