#pragma once
// The one name table of each enum of the port contract (docs/port-contract.md §16): the spelling the golden
// parameters, the manifests, the EXR headers and the command-line flags (--method, --mlb-variant, --weights,
// --kernel, --precision) use for every value. Header-only, so that every library that names a value (the
// reference gather records its kernel) spells it from here. The light type's table is the scene's
// (kLightTypeNames, common/scene/scene_json.h).
#include "common/core/enum_names.h"
#include "common/core/vpl_kernel.h"
#include "common/estimate/micro_linear_buffer.h"
#include "common/estimate/estimator.h"
#include "common/estimate/rsm_pattern.h"

namespace rsmref {

inline const EnumTable<EstimateMethod> kEstimateMethodNames = {
    {"rsm", EstimateMethod::Rsm}, {"radial", EstimateMethod::Radial}, {"mlb", EstimateMethod::Mlb}};
inline const EnumTable<MlbVariant> kMlbVariantNames = {
    {"basic", MlbVariant::Basic}, {"improved", MlbVariant::Improved}, {"branchless", MlbVariant::Branchless}};
inline const EnumTable<RsmWeights> kRsmWeightsNames = {{"paper", RsmWeights::Paper},
                                                       {"unbiased", RsmWeights::Unbiased}};
inline const EnumTable<KernelKind> kKernelKindNames = {{"physical", KernelKind::Physical},
                                                       {"thesis", KernelKind::Thesis}};
// Storage precision of the RSM, G-buffer and indirect buffer: false fp32, true fp16 (RGBA16F targets).
inline const EnumTable<bool> kPrecisionNames = {{"fp32", false}, {"fp16", true}};

}  // namespace rsmref
