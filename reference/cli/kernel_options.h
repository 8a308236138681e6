#pragma once
// The VPL-kernel options (common/core/vpl_kernel.h), registered once and shared by every command that
// evaluates the kernel (reference, estimate, golden), so that an estimate and its reference can always be
// asked for the same kernel with the same flags.
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "common/contract/names.h"
#include "common/core/vpl_kernel.h"

namespace rsmref::cli {

struct KernelOptions {
  std::string kind = enumName(kKernelKindNames, KernelKind::Physical);  // kKernelKindNames
  float thesisMinDistance = 0.0f;
  bool noDiscTerm = false;
};

// --kernel physical|thesis, --thesis-min-distance D, --no-disc-term.
void addKernelOptions(CLI::App& cmd, KernelOptions& options, const std::string& group = "Kernel");
VplKernel vplKernelFrom(const KernelOptions& options);
// Records the kernel in a params object: kernel, kernelDiscTerm, kernelMinDistance.
void recordKernel(nlohmann::json& params, const VplKernel& kernel);

}  // namespace rsmref::cli
