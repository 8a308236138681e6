#pragma once
// Golden sets (docs/port-contract.md, "Dump layout"): every stage of the CPU pipeline for one scene, setup and
// parameter set, as the named-channel images a GPU port dumps for `rsmref validate`:
//   rsm.exr           the RSM (thesis Fig. 4.2), rsmToImage's layout
//   gbuffer.exr       the G-buffer (thesis Fig. 4.3), gbufferToImage's layout
//   indirect_raw.exr, indirect.exr, final.exr   the estimator stages (common/contract/golden.h)
//   manifest.json     scene hash, setup, every parameter, versions, per-file pixel checksums (contract/manifest.h)
// Every image carries rsmref:params (the parameter JSON) and rsmref:command = "golden" in its header.
// The pipeline is the library's one (contract/pipeline.h: runPipeline); nothing here recomputes a formula.
#include <string>

#include <nlohmann/json.hpp>

#include "common/contract/faults.h"
#include "common/contract/params.h"
#include "common/contract/stages.h"
#include "common/core/image.h"
#include "common/scene/scene.h"

namespace rsmref {

struct GoldenStages {
  Image rsm, gbuffer, indirectRaw, indirect, final;
  float shadowBias = 0.0f;  // resolved
  Image& stage(StageId id);
  const Image& stage(StageId id) const;
};

// runPipeline for one light, as the contract's stage images (goldenStagesOf). camera.width/height give the
// G-buffer size.
GoldenStages renderGoldenStages(const Scene& scene, const Camera& camera, const Light& light,
                                const GoldenParams& params, const GoldenHooks& hooks = {});

// Writes the five stage files and manifest.json into dir (created). Files whose every value is a half are stored
// as half (exactly), the others as float. Returns the manifest.
nlohmann::json writeGoldenSet(const std::string& dir, const GoldenStages& stages, const GoldenParams& params,
                              const std::string& scenePath, const Camera& camera, const Light& light);

}  // namespace rsmref
