#pragma once
// Fault injection (docs/port-contract.md, "Fault injection"), for the validator's tests and for a port author who
// wants to see what a given bug looks like downstream: each hook, when set, runs where the named stage is
// produced, and everything after it uses the edited buffer, as a port with that bug would.
#include <functional>

#include "common/raster/gbuffer.h"
#include "common/raster/rsm.h"

namespace rsmref {

struct GoldenHooks {
  std::function<void(Rsm&)> editRsm;          // after renderRsm
  std::function<void(GBuffer&)> editGBuffer;  // after renderGBuffer
  // A different elevation-angle → slot mapping for the micro linear buffer (method mlb only), taking the
  // light-eye-space displacement Δ = pLightView_p − pLightView_x and returning a slot in [0, M). The estimate
  // then runs the plain gather (radial_sampling.h) of the configured variant with this mapping (clamped to
  // [0, M)); with the contract's mapping it reproduces the estimator bit for bit.
  std::function<int(float dx, float dy, float dz)> slotMapping;
};

}  // namespace rsmref
