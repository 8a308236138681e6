// rsmref merge PARTS... -o OUT.exr: joins the partial EXRs of `rsmref reference --tile i/N` (one per slice,
// from the same parameters and inputs) into the image an unsliced render gives, pixel for pixel bit-identical.
// The parts are read one at a time (ReferenceMerger), and --parts-from FILE lists them one per line, so a merge of
// 100,000 slices needs neither a 5 MB command line nor 100,000 images in memory.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "common/core/error.h"
#include "common/core/files.h"
#include "common/core/image.h"
#include "reference/cli/commands.h"
#include "common/cli/options.h"
#include "reference/gather/reference_image.h"

namespace rsmref::cli {
namespace {

struct MergeOptions {
  std::vector<std::string> parts;
  std::string partsFrom;
  std::string output;
  std::string maxMemory;
};

// One path per line, as given (relative to the current folder, like PARTS); blank lines are skipped.
std::vector<std::string> readPartList(const std::string& path) {
  std::istringstream lines(readRegularFile(path, uint64_t(1) << 30, "part list"));
  std::vector<std::string> parts;
  std::string line;
  for (int lineNo = 1; std::getline(lines, line); ++lineNo) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    if (!std::filesystem::is_regular_file(line))
      throw InputError(path, "line " + std::to_string(lineNo) + ": '" + line + "' is not a file");
    parts.push_back(line);
  }
  if (parts.empty()) throw InputError(path, "lists no parts");
  return parts;
}

void run(const MergeOptions& o) {
  setMemoryLimit(o.maxMemory);
  std::vector<std::string> parts = o.parts, inputs = o.parts;
  if (!o.partsFrom.empty()) {
    const std::vector<std::string> listed = readPartList(o.partsFrom);
    parts.insert(parts.end(), listed.begin(), listed.end());
    inputs.insert(inputs.end(), listed.begin(), listed.end());
    inputs.push_back(o.partsFrom);
  }
  if (parts.empty()) throw Error("merge: no parts given (PARTS... or --parts-from FILE)");
  refuseOverwritingInputs("merge", {o.output}, inputs);
  requireWritableOutputFile("merge", o.output);
  ReferenceMerger merger;
  for (const auto& p : parts) merger.add(readExr(p), p);
  const Image merged = merger.finish();
  writeExr(o.output, merged);
  std::fprintf(stderr, "merge: %zu parts -> %s (%dx%d)\n", parts.size(), o.output.c_str(), merged.width, merged.height);
}

void registerMerge(CLI::App& app, int& exitCode) {
  auto o = std::make_shared<MergeOptions>();
  CLI::App* cmd = app.add_subcommand(
      "merge", "Join the partial EXRs of `rsmref reference --tile i/N` (all N slices) into one reference image");
  cmd->add_option("PARTS", o->parts, "The partial EXRs, one per slice, in any order")->check(CLI::ExistingFile);
  cmd->add_option("--parts-from", o->partsFrom,
                  "A text file listing the partial EXRs, one path per line (for more parts than a command line holds)")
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
