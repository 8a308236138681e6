#pragma once
// The pipeline, once (thesis chapter 4; docs/algorithms.md, "The pipeline"): RSM generation per light →
// G-buffer generation with Algorithm 4's shadow density → RSM sampling at the indirect resolution, every RSM of
// every light, summed → upsampling and the edge-aware blur → direct light per light, summed → composition.
// `rsmref estimate`, `rsmref golden`, `rsmref sweep` (in process), `rsmref validate SCENE` (regenerating the
// golden), the GL port's host side and the Python module all call runPipeline; nothing else writes the order.
//
// This is the API (issue 33): runPipeline, PipelineEnd, PipelineStages, composeFinal, PipelineTimes, PipelineHooks
// (contract/faults.h), PipelineCancelled, the three stage-option mappings, goldenStagesOf and appendPerLightLayers.
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "common/contract/faults.h"
#include "common/contract/golden_set.h"
#include "common/contract/params.h"
#include "common/core/error.h"
#include "common/core/image.h"
#include "common/estimate/estimator.h"
#include "common/estimate/indirect_buffer.h"
#include "common/estimate/post_process.h"
#include "common/raster/gbuffer.h"
#include "common/raster/gbuffer_render.h"
#include "common/raster/light_rsms.h"
#include "common/raster/rsm_render.h"
#include "common/scene/scene.h"

namespace rsmref {

// Seconds per stage (wall clock). sampling includes the sum of several lights' buffers; prepare is the
// Estimators' RSM preparation, outside sampling.
struct PipelineTimes {
  double rsm = 0, gbuffer = 0, prepare = 0, sampling = 0, post = 0, final = 0;
  std::vector<double> samplingPerLight;  // each light's sampling, in light order
};

// Every stage's buffers, in the contract's order (contract/stages.h). One light with one RSM is the golden
// set's case; goldenStagesOf turns that into the contract's stage images.
struct PipelineStages {
  std::vector<LightRsms> lights;                       // rsm: each light's RSMs (edited by hooks.editRsm)
  float shadowBias = 0.0f;                             // Algorithm 4's z-bias as resolved for the scene
  GBuffer gbuffer;                                     // gbuffer (edited by hooks.editGBuffer)
  std::vector<IndirectBuffer> indirectPerLight;        // each light's indirect buffer, in light order
  IndirectBuffer indirectRaw;                          // indirect_raw: their sum (one light: a copy)
  EstimateFrame indirect;                              // indirect: upsampled and blurred
  std::vector<std::vector<glm::vec3>> directPerLight;  // E_dir of each light, W/m²
  Image final;  // final: composeEstimateImage (the reference's channels plus E_ind_raw); no header strings
  PipelineTimes times;
};

// Thrown where hooks.cancelled returned true.
struct PipelineCancelled : Error {
  PipelineCancelled() : Error("the pipeline was cancelled") {}
};

// The schema's values as each stage's options (the one place where GoldenParams meets the stages; precision
// reaches every stage from params.fp16 here and only here).
RsmOptions rsmOptionsOf(const GoldenParams& params);
GBufferOptions gbufferOptionsOf(const GoldenParams& params);
EstimateOptions estimateOptionsOf(const GoldenParams& params);
// The four rasterization parameters as rsmref:params records them for `rsmref buffers` and `rsmref reference`
// (the bias resolved for the scene, in scene units).
nlohmann::json rasterParamsJson(const GoldenParams& params, const Scene& scene);

// The final stage's composition (thesis 4.5): the lights' E_dir (W/m², one layer per light in light order, as
// directIrradiancePerLight gives them) summed and composed with the post-processed indirect light
// (composeEstimateImage). runPipeline and the replay of a port's final stage (contract/replay.h) both call it.
Image composeFinal(const GBuffer& gbuffer, const EstimateFrame& indirect,
                   const std::vector<std::vector<glm::vec3>>& directPerLight);

// Where the pipeline stops. Direct: after the RSMs, the G-buffer and E_dir per light, with no sampling (rsmref
// buffers: indirectPerLight, indirectRaw, indirect and final stay empty; times.final is the direct light's time
// and the progress hook reports it as "direct").
enum class PipelineEnd { Final, Direct };

// Runs the pipeline for the lights (at least one; in their order) seen by the camera (camera.width × height
// is the G-buffer's size). params are checked first (checkGoldenParams: an Error in parameter names), and a
// light the method cannot sample (a point light with radial or mlb) is an Error naming it (unless it ends at
// Direct, before the sampling).
PipelineStages runPipeline(const Scene& scene, const Camera& camera, const std::vector<Light>& lights,
                           const GoldenParams& params, const PipelineHooks& hooks = {},
                           PipelineEnd end = PipelineEnd::Final);

// The contract's five stage images (docs/port-contract.md §15) of a one-light, one-RSM run, each stamped with
// rsmref:params (params with the resolved shadowBias) and rsmref:command = "golden". Throws Error for
// several lights or a point light's cube (the contract's stages are one spot or directional light's).
GoldenStages goldenStagesOf(const PipelineStages& stages, const GoldenParams& params);

// Each light's own layers (light<i>.<channel>, composeEstimateImage's formulas): its indirect buffer
// post-processed alone and composed with its own E_dir, appended to img; lightIndices[l] names light l.
void appendPerLightLayers(Image& img, const PipelineStages& stages, const GoldenParams& params,
                          const std::vector<size_t>& lightIndices);

}  // namespace rsmref
