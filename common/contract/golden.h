#pragma once
// The contract's estimator stages (docs/port-contract.md §15), one definition each, and their stage images:
//   indirect_raw.exr  the indirect illumination buffer at the indirect resolution, before upsampling and blur
//                     (thesis Fig. 4.4: RGB irradiance + linear depth): E_ind.RGB E_ind_novis.RGB depth mask
//   indirect.exr      after upsampling and the edge-aware blur, G-buffer resolution: E_ind.RGB E_ind_novis.RGB mask
//   final.exr         final.RGB L_dir.RGB L_ind.RGB E_dir.RGB mask (from composeEstimateImage)
// The pipeline's order is contract/pipeline.h's (runPipeline); nothing here recomputes a formula. The whole golden set
// (RSM and G-buffer first, the manifest) is contract/golden_set.h's; the parameters contract/params.h's, the fault
// hooks contract/faults.h's.
#include <cstdint>
#include <functional>
#include <map>
#include <string>

#include <nlohmann/json.hpp>

#include "common/core/image.h"
#include "common/contract/faults.h"
#include "common/contract/params.h"
#include "common/estimate/estimator.h"
#include "common/estimate/post_process.h"
#include "common/raster/gbuffer_render.h"
#include "common/raster/rsm_render.h"
#include "common/scene/scene.h"

namespace rsmref {

// The stage images of §15 from the pipeline's buffers (renderGoldenStages, contract/golden_set.h, uses them; a
// port that reads its buffers back into these structs gets the contract's layout from them too).
Image indirectRawImage(const IndirectBuffer& ind);
Image indirectImage(const GBuffer& g, const EstimateFrame& frame);
// final.exr's channels (final, L_dir, L_ind, E_dir, mask) taken from composeEstimateImage's output.
Image finalImage(const Image& composed);
// The inverses, for replaying a port's later stages from its earlier ones (contract/replay.h): the indirect
// buffer of an indirect_raw image (gbufferIndex by the contract's rule, §2) and the frame of an indirect image
// (indirectRaw left zero: no later stage reads it). Missing channels or sizes that do not fit the G-buffer
// throw InputError(file, ...).
IndirectBuffer imageToIndirectBuffer(const Image& image, const GBuffer& g, const std::string& file);
EstimateFrame imageToEstimateFrame(const Image& image, const GBuffer& g, const std::string& file);

// One RSM's indirect buffer: Estimator(rsm, eo).estimate(g), or with hooks.slotMapping (method mlb) the plain
// gather with that mapping (contract/faults.h).
IndirectBuffer estimateRsm(const Rsm& rsm, const GBuffer& g, const EstimateOptions& eo, const GoldenHooks& hooks);

// The three estimator stages of the replay of a port's stages (contract/replay.h); finalStage composes with
// runPipeline's composeFinal. buffer/frame, when given, receive the stage's buffers for the next stage.
Image indirectRawStage(const Rsm& rsm, const GBuffer& g, const GoldenParams& params, const GoldenHooks& hooks = {},
                       IndirectBuffer* buffer = nullptr);
Image indirectStage(const IndirectBuffer& ind, const GBuffer& g, const GoldenParams& params,
                    EstimateFrame* frame = nullptr);
Image finalStage(const EstimateFrame& frame, const GBuffer& g, const Light& light);

}  // namespace rsmref
