#pragma once
// `rsmref reference`'s options and its image render, callable in process: the command itself (cmd_reference.cpp)
// and the Python module (python/), which parses the same flags with the same parser and gets the image back
// without a file. The order of the stages is runReference's (reference/gather/run_reference.h); this layer checks
// the flags, loads the scene, reports and handles Ctrl-C.
#include <string>

#include <CLI/CLI.hpp>

#include "common/cli/options.h"
#include "reference/cli/kernel_options.h"
#include "reference/cli/raster_options.h"
#include "reference/gather/run_reference.h"

namespace rsmref::cli {

struct ReferenceOptions {
  SceneOptions scene;
  RasterOptions raster;
  std::string output;
  KernelOptions kernel;
  std::string visibility = "on";
  float rayEpsilon = -1.0f;
  float nearField = kDefaultNearFieldTexels;
  std::string nearFieldPrecision = "double";
  int tileSize = 16;
  std::string checkpoint;
  std::string tile;
  std::string points;
  bool perLightLayers = false;
  bool quiet = false;
  float windowRmax = 0.0f;  // --window-rmax, or the rmax of --window-of's estimate
  std::string windowOf;
  int pixelSamples = 1;
  bool dryRun = false;
  float tolerance = -1.0f;    // --tolerance ε: the certified mode (certified_gather.h); < 0: the exact sum alone
  bool cutEveryTile = false;  // --cut-every-tile: the certified mode cuts even tiles whose exact sum costs less
};

// Adds the `reference` subcommand with every option into o (no callback: the caller renders).
CLI::App* addReferenceCommand(CLI::App& app, ReferenceOptions& o);

// The command's image render for the parsed options: --window-of resolved, the flags checked, the scene loaded and
// checked (light power, inputs, memory), runReference with the command's reports (unless -q) and Ctrl-C / SIGTERM
// (the tiles in flight finish and reach the checkpoint; Interrupted says what was kept), written to o.output when
// one is given, and the summary on stderr (unless -q). caller: the in-process caller's hooks (only progress is
// used: true stops the render as Ctrl-C does), or null. Not for --points or --dry-run, which give no image.
ReferenceResult renderReferenceImage(ReferenceOptions& o, const ReferenceHooks* caller = nullptr);

}  // namespace rsmref::cli
