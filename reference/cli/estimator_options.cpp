#include "reference/cli/estimator_options.h"
#include "reference/cli/options.h"

#include "common/contract/names.h"

#include <cmath>
#include <cstdlib>

namespace rsmref::cli {

void addSamplingOptions(CLI::App& cmd, EstimateOptions& e, const std::string& g) {
  cmd.add_option("--paths", e.paths, "Sampling paths P (thesis 4.4: 15)")->default_val(15)->group(g);
  cmd.add_option("--samples-per-path", e.samplesPerPath, "Samples per path S (thesis 4.4: 10)")
      ->default_val(10)
      ->group(g);
  cmd.add_option("--slots", e.slots, "Micro linear buffer slots M (thesis 4.4: 5)")->default_val(5)->group(g);
  cmd.add_option("--rmax", e.rmax,
                 "Sampling radius r_max as a fraction of the RSM width (0.25 = 128 texels of "
                 "512; ≥ 1.42 covers the whole RSM). Light from beyond it is lost: on the bundled Cornell box "
                 "(128², RSM 128²) 0.25 gathers 37 % of the reference's indirect energy, 60 points of the 63 "
                 "missing being this truncation; 1.42 gathers 104 %. `rsmref reference --window-of` and "
                 "`compare --window` measure it (docs/compare.md)")
      ->default_val(0.25f)
      ->group(g);
  cmd.add_option("--seed", e.seed, "Seed of the per-pixel hash (docs/port-contract.md §1)")->default_val(0u)->group(g);
  cmd.add_option("--indirect-scale", e.indirectScale,
                 "Indirect buffer size per axis relative to the G-buffer "
                 "(thesis: 256² for 512²), in (0, 1]")
      ->default_val(0.5f)
      ->check(CLI::Range(0.0f, 1.0f))
      ->group(g);
}

void addMethodOptions(CLI::App& cmd, MethodOptions& m, EstimateOptions& e, const std::string& g) {
  cmd.add_option("--method", m.method,
                 "rsm (Dachsbacher & Stamminger), radial (Algorithm 1) or mlb "
                 "(radial + micro linear buffer)")
      ->check(CLI::IsMember(enumNames(kEstimateMethodNames)))
      ->default_val(m.method)
      ->group(g);
  cmd.add_option("--mlb-variant", m.variant,
                 "basic (Algorithm 2), improved (Algorithm 3) or branchless "
                 "(Algorithms 5+6; identical to improved)")
      ->check(CLI::IsMember(enumNames(kMlbVariantNames)))
      ->default_val(m.variant)
      ->group(g);
  cmd.add_option("--rsm-samples", e.rsmSamples, "--method rsm: samples N (the paper's 400)")
      ->default_val(400)
      ->group(g);
  cmd.add_option("--weights", m.weights,
                 "--method rsm: paper (ξ1², normalised to the disc area) or unbiased "
                 "(inverse pattern density)")
      ->check(CLI::IsMember(enumNames(kRsmWeightsNames)))
      ->default_val(m.weights)
      ->group(g);
}

void applyMethodOptions(const MethodOptions& m, EstimateOptions& e) {
  const EstimateOptions defaults;
  e.method = enumFromName(kEstimateMethodNames, m.method).value_or(defaults.method);
  e.variant = enumFromName(kMlbVariantNames, m.variant).value_or(defaults.variant);
  e.weights = enumFromName(kRsmWeightsNames, m.weights).value_or(defaults.weights);
}

void addBlurOptions(CLI::App& cmd, BlurOptions& blur, BlurSwitch& sw, const std::string& g, bool edgeWeights) {
  cmd.add_option("--blur", sw.blur, "Edge-aware blur (thesis 4.5): on or off")
      ->check(CLI::IsMember({"on", "off"}))
      ->default_val("on")
      ->group(g);
  cmd.add_flag("--no-blur", sw.noBlur, "The same as --blur off")->group(g);
  cmd.add_option("--blur-size", blur.size, "Blur taps per axis, odd (thesis 4.5: 17)")->default_val(17)->group(g);
  if (!edgeWeights) return;
  cmd.add_option("--blur-depth-tolerance", blur.depthTolerance,
                 "Blur depth tolerance τ_d, a fraction of the centre's depth")
      ->check(kFiniteNonNegative)
      ->default_val(0.05f)
      ->group(g);
  cmd.add_option("--blur-normal-exponent", blur.normalExponent, "Blur normal weight exponent e")
      ->check(kFiniteNonNegative)
      ->default_val(8.0f)
      ->group(g);
}

}  // namespace rsmref::cli
