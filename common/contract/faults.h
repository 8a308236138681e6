#pragma once
// The pipeline's hooks (common/contract/pipeline.h): fault injection (docs/port-contract.md, "Fault injection"),
// for the validator's tests and for a port author who wants to see what a given bug looks like downstream: each
// fault hook, when set, runs where the named stage is produced, and everything after it uses the edited buffer,
// as a port with that bug would; and progress and cancellation, for a caller that runs the pipeline in the
// background (a Python notebook, a sweep).
#include <functional>
#include <string>

#include "common/raster/gbuffer.h"
#include "common/raster/rsm.h"

namespace rsmref {

struct PipelineHooks {
  std::function<void(Rsm&)> editRsm;          // after renderRsm, each RSM of each light
  std::function<void(GBuffer&)> editGBuffer;  // after renderGBuffer
  // A different elevation-angle → slot mapping for the micro linear buffer (method mlb only), taking the
  // light-eye-space displacement Δ = pLightView_p − pLightView_x and returning a slot in [0, M). The estimate
  // then runs the plain gather (radial_sampling.h) of the configured variant with this mapping (clamped to
  // [0, M)); with the contract's mapping it reproduces the estimator bit for bit.
  std::function<int(float dx, float dy, float dz)> slotMapping;
  // After each stage, with the contract's stage name (contract/stages.h: "rsm", "gbuffer", "indirect_raw",
  // "indirect", "final") and the stage's seconds.
  std::function<void(const std::string& stage, double seconds)> progress;
  // Polled before each stage; true stops the pipeline with PipelineCancelled (nothing is returned).
  std::function<bool()> cancelled;
};
// The fault hooks' older name (the golden set's writers and the validator's tests).
using GoldenHooks = PipelineHooks;

}  // namespace rsmref
