#pragma once
// The estimator's flags (common/estimate/), registered once and shared by rsmref estimate, rsmref golden and the
// GPU ports (ports/gl), so that the three accept the same names, defaults and help: the sampling pattern, the
// micro linear buffer and the post-processing. A command that runs only part of them (a port implements one
// method) registers that part.
#include <string>

#include <CLI/CLI.hpp>

#include "common/contract/names.h"
#include "common/estimate/estimator.h"
#include "common/estimate/post_process.h"

namespace rsmref::cli {

// --paths, --samples-per-path, --slots, --rmax, --seed, --indirect-scale into `estimate`.
void addSamplingOptions(CLI::App& cmd, EstimateOptions& estimate, const std::string& group);

// --method rsm|radial|mlb, --mlb-variant, --rsm-samples, --weights (the methods a CPU command can run).
struct MethodOptions {
  // The defaults of EstimateOptions, spelled by the contract's name tables.
  std::string method = enumName(kEstimateMethodNames, EstimateOptions{}.method);
  std::string variant = enumName(kMlbVariantNames, EstimateOptions{}.variant);
  std::string weights = enumName(kRsmWeightsNames, EstimateOptions{}.weights);
};
void addMethodOptions(CLI::App& cmd, MethodOptions& methods, EstimateOptions& estimate, const std::string& group);
// The parsed names into `estimate` (method, variant, weights).
void applyMethodOptions(const MethodOptions& methods, EstimateOptions& estimate);

// --blur on|off and its synonym --no-blur, --blur-size; with edgeWeights also --blur-depth-tolerance and
// --blur-normal-exponent.
struct BlurSwitch {
  std::string blur = "on";
  bool noBlur = false;
  bool enabled() const { return blur == "on" && !noBlur; }
};
void addBlurOptions(CLI::App& cmd, BlurOptions& blur, BlurSwitch& blurSwitch, const std::string& group,
                    bool edgeWeights);

}  // namespace rsmref::cli
