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

// The schema's fields: every key of docs/port-contract.md §16 with the field it names, once, in §16's order.
// f(key, field) or, for an enum, f(key, field, its name table). The JSON reader and writer, the schema table and
// the command-line generator (common/cli/param_options.h) all walk this one list.
template <class F>
void visitParams(GoldenParams& p, F&& f) {
  EstimateOptions& e = p.estimate;
  f("rsmSize", p.rsmSize);
  f("precision", p.fp16, kPrecisionNames);
  f("shadowKernel", p.shadowKernel);
  f("shadowBias", p.shadowBias);
  f("method", e.method, kEstimateMethodNames);
  f("kernel", e.kernel.kind, kKernelKindNames);
  f("kernelDiscTerm", e.kernel.discTerm);
  f("kernelMinDistance", e.kernel.minDistance);
  f("paths", e.paths);
  f("samplesPerPath", e.samplesPerPath);
  f("slots", e.slots);
  f("mlbVariant", e.variant, kMlbVariantNames);
  f("angleJitter", e.angleJitter);
  f("scaleJitter", e.scaleJitter);
  f("rsmSamples", e.rsmSamples);
  f("rsmWeights", e.weights, kRsmWeightsNames);
  f("rmax", e.rmax);
  f("seed", e.seed);
  f("indirectScale", e.indirectScale);
  f("blur", p.blur.enabled);
  f("blurSize", p.blur.size);
  f("blurDepthTolerance", p.blur.depthTolerance);
  f("blurNormalExponent", p.blur.normalExponent);
  f("blurSeparable", p.blur.separable);
}

// The schema: one entry per pipeline parameter, in docs/port-contract.md §16's order. The name is the JSON key
// (manifest "params", header rsmref:params, sweep --param NAME) and the name every range check speaks in; the
// default is GoldenParams{}'s; the flag is only the command line's spelling (reference/cli maps names to flags),
// empty for the parameters that only a parameter file sets.
enum class ParamType { Integer, Real, Boolean, Choice, Seed };
struct ParamSpec {
  std::string name;
  std::string flag;  // without "--"; "" = no command-line flag
  ParamType type = ParamType::Real;
  double lo = 0, hi = 0;  // the range (Integer, Real, Seed), inclusive unless loOpen; ±inf = unbounded
  bool loOpen = false;
  bool odd = false;                  // Integer: odd values only (the blur's taps)
  std::vector<std::string> choices;  // Choice: the name table's spellings (Boolean "precision": fp32|fp16)
  nlohmann::json defaultValue;       // GoldenParams{}'s value in the JSON form
  std::string doc;
  // "in [1, 16384]", "in (0, 1]", "odd and in [1, 129]", "one of rsm|radial|mlb", "true or false".
  std::string rangeText() const;
  // "" when the JSON value is of the parameter's type and in range, else "must be ..." (no name, no flag).
  std::string problem(const nlohmann::json& value) const;
};
const std::vector<ParamSpec>& pipelineParams();
// The entry of a name; nullptr when no parameter has that name.
const ParamSpec* findParam(const std::string& name);
// The range checks of every parameter of `p`, in parameter names: throws Error("paths must be in [1, 4096]")
// for the first value out of range. Every reader of parameters (the JSON reader, the CLI after parsing, the
// library's entry points) calls this one check.
void checkGoldenParams(const GoldenParams& p);
// The one check of a single value, for a library entry point that holds only part of the parameters.
void checkParam(const std::string& name, const nlohmann::json& value);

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
