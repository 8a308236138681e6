#include "reference/cli/kernel_options.h"
#include "reference/cli/options.h"
#include "reference/cli/param_options.h"

#include "common/contract/names.h"

namespace rsmref::cli {

void addKernelOptions(CLI::App& cmd, KernelOptions& o, const std::string& group) {
  addParamOption(cmd, "kernel", o.kind, group);
  addParamOption(cmd, "kernelMinDistance", o.thesisMinDistance, group);
  cmd.add_flag(paramFlag("kernelDiscTerm"), o.noDiscTerm, paramSpec("kernelDiscTerm").doc)->group(group);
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
