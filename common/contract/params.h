#pragma once
// The parameter schema of the port contract (docs/port-contract.md §16): every parameter that changes a golden
// bit, its JSON form (manifest "params", header rsmref:params), the completion of a port's stated parameters with
// the contract's defaults, and the comparison of two parameter sets.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/contract/names.h"
#include "common/estimate/estimator.h"
#include "common/estimate/post_process.h"
#include "common/scene/scene.h"

namespace rsmref {

// Every parameter that changes a golden bit. The G-buffer size is the camera's resolution (setup).
struct GoldenParams {
  int rsmSize = 64;
  bool fp16 = false;  // --precision fp16: RSM, G-buffer and indirect buffer in half floats (RGBA16F targets)
  int shadowKernel = 4;
  float shadowBias = -1.0f;  // < 0: the scene default (resolveShadowBias); the manifest records the resolved value
  EstimateOptions estimate;
  BlurOptions blur;
};

// JSON of the parameters (manifest "params", header rsmref:params). Keys are docs/port-contract.md's.
nlohmann::json goldenParamsToJson(const GoldenParams& p);
// The inverse; keys absent from the JSON keep their defaults; unknown keys and bad values throw
// InputError(file, ...).
GoldenParams goldenParamsFromJson(const nlohmann::json& j, const std::string& file);
// A port's or golden's stated parameters with every key it leaves out set to the contract's default
// (docs/port-contract.md §16), in goldenParamsToJson's form; the keys that were defaulted are appended to
// `defaulted`. shadowBias's default is the scene's (resolveShadowBias), which only the pipeline resolves: an
// absent shadowBias stays absent here (and is listed). Unknown keys and bad values throw InputError(file, ...).
nlohmann::json completeGoldenParams(const nlohmann::json& params, const std::string& file,
                                    std::vector<std::string>& defaulted);
// Values that differ between two JSON objects (parameters or setups; keys of either, nested keys as "a.b",
// top-level keys in `ignore` skipped; numbers compared at float precision), as "name (a vs b)", in key order.
std::vector<std::string> differingParams(const nlohmann::json& a, const nlohmann::json& b,
                                         const std::vector<std::string>& ignore = {});

// The camera and light as JSON (manifest "setup"), and back (every key required; throws InputError(file, ...)).
nlohmann::json setupToJson(const Camera& camera, const Light& light);
void setupFromJson(const nlohmann::json& setup, const std::string& file, Camera& camera, Light& light);

}  // namespace rsmref
