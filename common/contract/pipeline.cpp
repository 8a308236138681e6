#include "common/contract/pipeline.h"

#include <chrono>

#include "common/contract/buffers_io.h"
#include "common/contract/golden.h"
#include "common/contract/names.h"
#include "common/core/channels.h"
#include "common/core/json_text.h"
#include "common/core/timer.h"
#include "common/core/version.h"
#include "common/estimate/light_estimate.h"
#include "common/raster/direct.h"

namespace rsmref {

RsmOptions rsmOptionsOf(const GoldenParams& p) {
  RsmOptions o;
  o.size = p.rsmSize;
  o.fp16 = p.fp16;
  return o;
}

GBufferOptions gbufferOptionsOf(const GoldenParams& p) {
  GBufferOptions o;
  o.shadowKernel = p.shadowKernel;
  o.shadowBias = p.shadowBias;
  o.fp16 = p.fp16;
  return o;
}

EstimateOptions estimateOptionsOf(const GoldenParams& p) {
  EstimateOptions o = p.estimate;
  o.fp16 = p.fp16;
  return o;
}

nlohmann::json rasterParamsJson(const GoldenParams& p, const Scene& scene) {
  return {{"rsmSize", p.rsmSize},
          {"precision", enumName(kPrecisionNames, p.fp16)},
          {"shadowKernel", p.shadowKernel},
          {"shadowBias", resolveShadowBias(scene, gbufferOptionsOf(p))}};
}

Image composeFinal(const GBuffer& gbuffer, const EstimateFrame& indirect,
                   const std::vector<std::vector<glm::vec3>>& directPerLight) {
  return composeEstimateImage(gbuffer, indirect, sumLayers(directPerLight));
}

namespace {

using Clock = std::chrono::steady_clock;

// Runs one stage: the cancellation poll before it, its time into `seconds` and the progress report after it.
template <class F>
void stage(const PipelineHooks& hooks, const char* name, double& seconds, F&& body) {
  if (hooks.cancelled && hooks.cancelled()) throw PipelineCancelled();
  const auto t0 = Clock::now();
  body();
  seconds += secondsSince(t0);
  if (hooks.progress) hooks.progress(name, seconds);
}

// One light's indirect buffer: estimateLight, or with a planted slot mapping the hooked gather of its one RSM.
IndirectBuffer estimateWithHooks(const LightRsms& light, const GBuffer& g, const EstimateOptions& eo,
                                 const PipelineHooks& hooks, LightEstimateTimes& t) {
  if (!(hooks.slotMapping && eo.method == EstimateMethod::Mlb)) return estimateLight(light, g, eo, &t);
  if (const std::string problem = lightEstimateProblem(light, eo.method); !problem.empty()) throw Error(problem);
  return estimateRsm(light.rsms.at(0), g, eo, hooks);
}

}  // namespace

PipelineStages runPipeline(const Scene& scene, const Camera& camera, const std::vector<Light>& lights,
                           const GoldenParams& params, const PipelineHooks& hooks, PipelineEnd end) {
  if (lights.empty()) throw Error("the pipeline needs at least one light");
  checkGoldenParams(params);
  const EstimateOptions eo = estimateOptionsOf(params);
  const GBufferOptions go = gbufferOptionsOf(params);
  PipelineStages s;
  PipelineTimes& t = s.times;
  stage(hooks, "rsm", t.rsm, [&] {
    s.lights = renderLightRsms(scene, lights, rsmOptionsOf(params));
    if (hooks.editRsm)
      for (LightRsms& l : s.lights)
        for (Rsm& rsm : l.rsms) hooks.editRsm(rsm);
  });
  s.shadowBias = resolveShadowBias(scene, go);
  stage(hooks, "gbuffer", t.gbuffer, [&] {
    s.gbuffer = renderGBuffer(scene, camera, s.lights[0], go);
    if (hooks.editGBuffer) hooks.editGBuffer(s.gbuffer);
  });
  const auto direct = [&] {
    s.directPerLight = directIrradiancePerLight(s.gbuffer, s.lights, go.shadowKernel, s.shadowBias, go.fp16);
  };
  if (end == PipelineEnd::Direct) {
    stage(hooks, "direct", t.final, direct);
    return s;
  }
  // Sampling: every light in order, then the sum (docs/port-contract.md, "Lights"); the times as the estimate
  // command always reported them (sampling without the RSM preparation, the sum counted for several lights).
  double samplingStage = 0;
  stage(hooks, "indirect_raw", samplingStage, [&] {
    const bool hooked = hooks.slotMapping && eo.method == EstimateMethod::Mlb;
    for (const LightRsms& l : s.lights) {
      LightEstimateTimes lt;
      const auto t0 = Clock::now();
      s.indirectPerLight.push_back(estimateWithHooks(l, s.gbuffer, eo, hooks, lt));
      const double sampling = hooked ? secondsSince(t0) : lt.secondsSampling;
      t.samplingPerLight.push_back(sampling);
      t.sampling += sampling;
      t.prepare += lt.secondsPrepare;
    }
    const auto t1 = Clock::now();
    s.indirectRaw = sumIndirect(s.indirectPerLight, eo.fp16);
    if (s.indirectPerLight.size() > 1) t.sampling += secondsSince(t1);
  });
  stage(hooks, "indirect", t.post, [&] { s.indirect = postProcess(s.indirectRaw, s.gbuffer, params.blur); });
  stage(hooks, "final", t.final, [&] {
    direct();
    s.final = composeFinal(s.gbuffer, s.indirect, s.directPerLight);
  });
  return s;
}

GoldenStages goldenStagesOf(const PipelineStages& s, const GoldenParams& params) {
  if (s.lights.size() != 1 || s.lights[0].rsms.size() != 1)
    throw Error("the contract's stages are one spot or directional light's (docs/port-contract.md, \"Lights\")");
  GoldenStages out;
  out.shadowBias = s.shadowBias;
  out.rsm = rsmToImage(s.lights[0].rsms[0]);
  out.gbuffer = gbufferToImage(s.gbuffer);
  out.indirectRaw = indirectRawImage(s.indirectRaw);
  out.indirect = indirectImage(s.gbuffer, s.indirect);
  out.final = finalImage(s.final);
  nlohmann::json pj = goldenParamsToJson(params);
  pj["shadowBias"] = s.shadowBias;
  const std::string paramsText = jsonText(pj);
  for (const ContractStage& c : contractStages()) {
    Image& image = out.stage(c.id);
    image.strings[channels::kAttrVersion] = versionString();
    image.strings[channels::kAttrCommand] = "golden";
    image.strings[channels::kAttrParams] = paramsText;
  }
  return out;
}

void appendPerLightLayers(Image& img, const PipelineStages& s, const GoldenParams& params,
                          const std::vector<size_t>& lightIndices) {
  for (size_t l = 0; l < s.indirectPerLight.size(); ++l)
    appendLightLayers(img, s.gbuffer, lightIndices.at(l), postProcess(s.indirectPerLight[l], s.gbuffer, params.blur),
                      s.directPerLight.at(l));
}

}  // namespace rsmref
