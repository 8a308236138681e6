#pragma once
// The estimators of the RSM sampling pass and their visibility: the one enum of each concept (EstimateMethod
// here, MlbVariant in micro_linear_buffer.h) that the plain gathers, their accelerators and the CLI's name tables
// use.
#include <type_traits>

#include "common/estimate/micro_linear_buffer.h"

namespace rsmref {

// rsm: the original RSM (rsm_gather.h); radial: Algorithm 1 without visibility; mlb: Algorithm 1 or 5 with the
// micro linear buffer of the chosen MlbVariant (radial_sampling.h).
enum class EstimateMethod { Rsm, Radial, Mlb };

// f(std::integral_constant<EstimateMethod, M>{}, std::integral_constant<MlbVariant, V>{}) for the pair (method,
// variant), so that an accelerator compiles one body per estimator and variant; V is the given variant for mlb
// and MlbVariant::Improved (unused) for the others. Always inlined, so that f's body is compiled for the
// caller's target (radial_lanes.cpp builds its caller for AVX2 and for SSE2; f must be always_inline too).
template <class F>
inline __attribute__((always_inline)) decltype(auto) withEstimator(EstimateMethod method, MlbVariant variant, F&& f) {
  using Rsm = std::integral_constant<EstimateMethod, EstimateMethod::Rsm>;
  using Radial = std::integral_constant<EstimateMethod, EstimateMethod::Radial>;
  using Mlb = std::integral_constant<EstimateMethod, EstimateMethod::Mlb>;
  using Unused = std::integral_constant<MlbVariant, MlbVariant::Improved>;
  if (method == EstimateMethod::Rsm) return f(Rsm{}, Unused{});
  if (method == EstimateMethod::Radial) return f(Radial{}, Unused{});
  switch (variant) {
    case MlbVariant::Basic:
      return f(Mlb{}, std::integral_constant<MlbVariant, MlbVariant::Basic>{});
    case MlbVariant::Improved:
      return f(Mlb{}, std::integral_constant<MlbVariant, MlbVariant::Improved>{});
    default:
      return f(Mlb{}, std::integral_constant<MlbVariant, MlbVariant::Branchless>{});
  }
}

}  // namespace rsmref
