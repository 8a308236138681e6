#include "reference/cli/kernel_options.h"

#include "common/cli/param_options.h"

namespace rsmref::cli {

void addKernelOptions(CLI::App& cmd, KernelOptions& o, const std::string& group) {
  addParamOptions(cmd, o.params, kKernelParams, group);
}

}  // namespace rsmref::cli
