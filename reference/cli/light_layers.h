#pragma once
// What estimate and buffers share for several lights (issue 20, docs/port-contract.md "Lights"): the
// --per-light-layers flag and whether the run has one light with one RSM (then every output is the one it was before
// several lights existed). The --light index of each light in use is usedLightIndices (common/scene/setup.h).
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/raster/rsm_render.h"
#include "common/cli/options.h"

namespace rsmref::cli {

inline void addPerLightLayersOption(CLI::App& cmd, bool& perLightLayers, const std::string& group) {
  cmd.add_flag("--per-light-layers", perLightLayers,
               "Also write every light's own channels as layers light<i>.<channel> (i: the light's index in "
               "`rsmref info` and --light); the summed channels are written either way")
      ->group(group);
}

// One spot or directional light: its outputs (channels, parameters, matrices) are those of a one-light build.
inline bool oneSingleRsmLight(const LoadedScene& loaded) {
  return loaded.lights.size() == 1 && rsmCountOf(loaded.lights[0]) == 1;
}

}  // namespace rsmref::cli
