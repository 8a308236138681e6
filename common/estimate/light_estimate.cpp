#include "common/estimate/light_estimate.h"

#include <chrono>

#include "common/core/error.h"
#include "common/core/image.h"
#include "common/core/timer.h"

namespace rsmref {

std::string lightEstimateProblem(const LightRsms& light, EstimateMethod method) {
  if (light.rsms.empty()) return "light '" + light.light.name + "' has no RSM";
  if (light.rsms.size() > 1 && method != EstimateMethod::Rsm)
    return "light '" + light.light.name +
           "' has a cube RSM, and the radial pattern (radial, mlb) has no cube version; only the original RSM "
           "estimator samples a cube";
  return "";
}

void accumulateIndirect(IndirectBuffer& sum, const IndirectBuffer& add, bool fp16) {
  if (sum.width != add.width || sum.height != add.height || sum.valid != add.valid)
    throw Error("indirect buffers of different G-buffers cannot be summed");
  // An estimate of E_ind only (withNoVis = false) leaves irradianceNoVis empty.
  const bool noVis = !sum.irradianceNoVis.empty();
  if (noVis != !add.irradianceNoVis.empty())
    throw Error("an indirect buffer with irradiance without visibility and one without it cannot be summed");
  for (size_t i = 0; i < sum.irradiance.size(); ++i) {
    sum.irradiance[i] = quantizeHalfIf(fp16, sum.irradiance[i] + add.irradiance[i]);
    if (noVis) sum.irradianceNoVis[i] = quantizeHalfIf(fp16, sum.irradianceNoVis[i] + add.irradianceNoVis[i]);
  }
  const uint64_t pixels = sum.stats.pixels;  // the same pixels: every other count is per (pixel, RSM)
  sum.stats += add.stats;
  sum.stats.pixels = pixels;
}

namespace {

// One RSM's indirect buffer, its preparation and sampling timed into times.
IndirectBuffer estimateRsm(const Rsm& rsm, const GBuffer& gbuffer, const EstimateOptions& options,
                           LightEstimateTimes& times) {
  const auto t0 = std::chrono::steady_clock::now();
  const Estimator estimator(rsm, options);
  times.secondsPrepare += secondsSince(t0);
  const auto t1 = std::chrono::steady_clock::now();
  IndirectBuffer out = estimator.estimate(gbuffer);
  times.secondsSampling += secondsSince(t1);
  return out;
}

}  // namespace

IndirectBuffer estimateLight(const LightRsms& light, const GBuffer& gbuffer, const EstimateOptions& options,
                             LightEstimateTimes* times) {
  if (const std::string problem = lightEstimateProblem(light, options.method); !problem.empty()) throw Error(problem);
  LightEstimateTimes t;
  IndirectBuffer sum = estimateRsm(light.rsms[0], gbuffer, options, t);
  for (size_t face = 1; face < light.rsms.size(); ++face) {
    const IndirectBuffer faceBuffer = estimateRsm(light.rsms[face], gbuffer, options, t);
    const auto t0 = std::chrono::steady_clock::now();
    accumulateIndirect(sum, faceBuffer, options.fp16);
    t.secondsSampling += secondsSince(t0);
  }
  if (times) *times = t;
  return sum;
}

IndirectBuffer sumIndirect(const std::vector<IndirectBuffer>& perLight, bool fp16) {
  if (perLight.empty()) throw Error("no light to sum");
  IndirectBuffer sum = perLight[0];
  for (size_t l = 1; l < perLight.size(); ++l) accumulateIndirect(sum, perLight[l], fp16);
  return sum;
}

}  // namespace rsmref
