#include "reference/cli/estimator_options.h"
#include "reference/cli/options.h"
#include "reference/cli/param_options.h"

#include "common/contract/names.h"

#include <cmath>
#include <cstdlib>

namespace rsmref::cli {

void addSamplingOptions(CLI::App& cmd, EstimateOptions& e, const std::string& g) {
  addParamOption(cmd, "paths", e.paths, g);
  addParamOption(cmd, "samplesPerPath", e.samplesPerPath, g);
  addParamOption(cmd, "slots", e.slots, g);
  addParamOption(cmd, "rmax", e.rmax, g);
  addParamOption(cmd, "seed", e.seed, g);
  addParamOption(cmd, "indirectScale", e.indirectScale, g);
}

void addMethodOptions(CLI::App& cmd, MethodOptions& m, EstimateOptions& e, const std::string& g) {
  addParamOption(cmd, "method", m.method, g);
  addParamOption(cmd, "mlbVariant", m.variant, g);
  addParamOption(cmd, "rsmSamples", e.rsmSamples, g);
  addParamOption(cmd, "rsmWeights", m.weights, g);
}

void applyMethodOptions(const MethodOptions& m, EstimateOptions& e) {
  const EstimateOptions defaults;
  e.method = enumFromName(kEstimateMethodNames, m.method).value_or(defaults.method);
  e.variant = enumFromName(kMlbVariantNames, m.variant).value_or(defaults.variant);
  e.weights = enumFromName(kRsmWeightsNames, m.weights).value_or(defaults.weights);
}

void addBlurOptions(CLI::App& cmd, BlurOptions& blur, BlurSwitch& sw, const std::string& g, bool edgeWeights) {
  cmd.add_option(paramFlag("blur"), sw.blur, paramSpec("blur").doc)
      ->check(CLI::IsMember({"on", "off"}))
      ->capture_default_str()
      ->group(g);
  cmd.add_flag("--no-blur", sw.noBlur, "The same as --blur off")->group(g);
  addParamOption(cmd, "blurSize", blur.size, g);
  if (!edgeWeights) return;
  addParamOption(cmd, "blurDepthTolerance", blur.depthTolerance, g);
  addParamOption(cmd, "blurNormalExponent", blur.normalExponent, g);
}

}  // namespace rsmref::cli
