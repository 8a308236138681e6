// rsmref merge PARTS... -o OUT.exr: joins the partial EXRs of `rsmref reference --tile i/N` (one per slice,
// from the same parameters and inputs) into the image an unsliced render gives, pixel for pixel bit-identical.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "common/core/error.h"
#include "common/core/image.h"
#include "reference/cli/commands.h"
#include "reference/cli/options.h"
#include "reference/gather/reference_image.h"

namespace rsmref::cli {
namespace {

struct MergeOptions {
  std::vector<std::string> parts;
  std::string output;
  std::string maxMemory;
};

void run(const MergeOptions& o) {
  setMemoryLimit(o.maxMemory);
  refuseOverwritingInputs("merge", {o.output}, o.parts);
  requireWritableOutputFile("merge", o.output);
  std::vector<Image> parts;
  for (const auto& p : o.parts) parts.push_back(readExr(p));
  const Image merged = mergeReferenceParts(parts, o.parts);
  writeExr(o.output, merged);
  std::fprintf(stderr, "merge: %zu parts -> %s (%dx%d)\n", parts.size(), o.output.c_str(), merged.width, merged.height);
}

void registerMerge(CLI::App& app, int& exitCode) {
  auto o = std::make_shared<MergeOptions>();
  CLI::App* cmd = app.add_subcommand(
      "merge", "Join the partial EXRs of `rsmref reference --tile i/N` (all N slices) into one reference image");
  cmd->add_option("PARTS", o->parts, "The partial EXRs, one per slice, in any order")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("-o,--output", o->output, "Output EXR")->required();
  addMemoryOption(*cmd, o->maxMemory);
  cmd->callback([o, &exitCode]() {
    run(*o);
    exitCode = 0;
  });
}

CommandRegistrar reg(35, &registerMerge);

}  // namespace
}  // namespace rsmref::cli
