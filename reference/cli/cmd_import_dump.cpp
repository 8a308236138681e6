// rsmref import-dump MAPPING.json -o DIR: a port dump folder (docs/port-contract.md §15) from textures exported by a
// frame debugger and a mapping file that says which texture channel is which contract channel
// (common/contract/import_dump.h); then `rsmref validate --port DIR` checks it.
#include <cstdio>
#include <memory>
#include <string>

#include "common/contract/import_dump.h"
#include "reference/cli/commands.h"
#include "common/cli/options.h"

namespace rsmref::cli {
namespace {

struct ImportOptions {
  std::string mapping, outDir;
};

void registerImportDump(CLI::App& app, int& exitCode) {
  auto o = std::make_shared<ImportOptions>();
  CLI::App* cmd = app.add_subcommand(
      "import-dump",
      "Build a port dump folder (rsm.exr, gbuffer.exr, ... and manifest.json) from exported textures (EXR, PNG, TIFF) "
      "and a mapping file: which texture channel is which stage channel, row order, matrices, parameters "
      "(docs/port-contract.md §15)");
  cmd->add_option("MAPPING", o->mapping, "The mapping file (JSON)")->required();
  cmd->add_option("-o,--out", o->outDir, "Output folder (written all or nothing)")->required();
  cmd->callback([o, &exitCode]() {
    const std::string stages = importDump(o->mapping, o->outDir);
    std::printf("import-dump: %s -> %s (%s); check it with rsmref validate --port %s\n", o->mapping.c_str(),
                o->outDir.c_str(), stages.c_str(), o->outDir.c_str());
    exitCode = 0;
  });
}

CommandRegistrar reg(85, &registerImportDump);

}  // namespace
}  // namespace rsmref::cli
