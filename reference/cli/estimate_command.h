#pragma once
// `rsmref estimate`'s options and pipeline, callable in process: the command itself (cmd_estimate.cpp) and
// `rsmref sweep`, which runs one estimate per grid point through the same parser and the same code.
#include <string>

#include <CLI/CLI.hpp>

#include "common/estimate/estimator.h"
#include "common/estimate/post_process.h"
#include "reference/cli/estimator_options.h"
#include "reference/cli/kernel_options.h"
#include "reference/cli/options.h"
#include "reference/cli/raster_options.h"

namespace rsmref::cli {

struct EstimateArgs {
  SceneOptions scene;
  std::string output;
  RasterOptions raster;
  MethodOptions methods;
  KernelOptions kernel;
  EstimateOptions est;
  BlurOptions blurOptions;
  BlurSwitch blurSwitch;
  bool perLightLayers = false;  // --per-light-layers
  bool quiet = false;           // -q: no summary line
};

// Adds the `estimate` subcommand with every option into a (no callback: the caller runs runEstimate).
CLI::App* addEstimateCommand(CLI::App& app, EstimateArgs& a);

// The thesis's pipeline on the CPU for the parsed options; writes a.output and returns the one-line summary the
// command prints ("" with -q, as reference's -q). Throws Error/InputError as the command reports them.
std::string runEstimate(const EstimateArgs& a);

}  // namespace rsmref::cli
