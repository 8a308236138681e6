#pragma once
// The VPL-kernel parameters (common/core/vpl_kernel.h) for `rsmref reference`, bound from the schema
// (param_options.h) as estimate and golden bind them, so that an estimate and its reference can always be asked
// for the same kernel with the same flags.
#include <string>

#include <CLI/CLI.hpp>

#include "common/contract/params.h"
#include "common/core/vpl_kernel.h"

namespace rsmref::cli {

struct KernelOptions {
  GoldenParams params;  // only kernel, kernelMinDistance and kernelDiscTerm are bound
};

// --kernel physical|thesis, --thesis-min-distance D, --no-disc-term.
void addKernelOptions(CLI::App& cmd, KernelOptions& options, const std::string& group = "Kernel");
inline VplKernel vplKernelFrom(const KernelOptions& options) { return options.params.estimate.kernel; }

}  // namespace rsmref::cli
