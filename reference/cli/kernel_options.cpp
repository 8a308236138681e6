#include "reference/cli/kernel_options.h"
#include "reference/cli/options.h"

#include "common/contract/names.h"

namespace rsmref::cli {

void addKernelOptions(CLI::App& cmd, KernelOptions& o, const std::string& group) {
  cmd.add_option("--kernel", o.kind,
                 "VPL kernel (common/core/vpl_kernel.h): physical (Lambertian emitter with the disc term) or "
                 "thesis (Eq. 3.2 as printed)")
      ->check(CLI::IsMember(enumNames(kKernelKindNames)))
      ->default_val(o.kind)
      ->group(group);
  cmd.add_option("--thesis-min-distance", o.thesisMinDistance,
                 "thesis kernel: clamp the distance below at this (scene units; 0 = no clamp)")
      ->check(kFiniteNonNegative)
      ->default_val(0.0f)
      ->group(group);
  cmd.add_flag("--no-disc-term", o.noDiscTerm, "physical kernel: drop the +A_p/pi term (a pure point-light sum)")
      ->group(group);
}

VplKernel vplKernelFrom(const KernelOptions& o) {
  VplKernel k;
  k.kind = enumFromName(kKernelKindNames, o.kind).value_or(KernelKind::Physical);
  k.discTerm = !o.noDiscTerm;
  k.minDistance = o.thesisMinDistance;
  return k;
}

void recordKernel(nlohmann::json& params, const VplKernel& k) {
  params["kernel"] = enumName(kKernelKindNames, k.kind);
  params["kernelDiscTerm"] = k.discTerm;
  params["kernelMinDistance"] = k.minDistance;
}

}  // namespace rsmref::cli
