// rsmref compare TEST REF -o DIR: metrics, FLIP, error maps, light-leak measures, report.json and a
// self-contained report.html (docs/compare.md). Inputs: OpenEXR, PNG, JPEG, TIFF, Radiance HDR. Exit codes: 0 compared,
// 3 the images differ in size or lack a compared channel (like idiff), 4 an input cannot be read, 1 any other failure
// (e.g. an output over an input).
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include "common/analysis/compare.h"
#include "common/analysis/report.h"
#include "common/core/error.h"
#include "common/core/files.h"
#include "common/core/image.h"
#include "reference/cli/commands.h"
#include "reference/cli/compare_options.h"
#include "common/cli/options.h"

namespace rsmref::cli {

namespace {

namespace fs = std::filesystem;

constexpr int kExitMismatch = 3;
constexpr int kExitUnreadable = 4;

struct CompareArgs {
  std::string test, ref, outDir, testNoVis, window;
  std::string inputTransfer = "auto", scale = "1";
  ComparisonFlags flags;  // --flip, --map-range
  bool jsonOnly = false, errorExr = false;
  analysis::CompareOptions options;
  std::string maxMemory;
};

Image readInput(const std::string& path, const CompareArgs& a, int& exitCode) {
  try {
    return analysis::readComparisonInput(path, analysis::parseInputTransfer(a.inputTransfer), a.options.maskChannel);
  } catch (const InputError&) {
    exitCode = kExitUnreadable;
    throw;
  }
}

// The inputs' sizes from their headers, before either is decoded (issue 35).
void requireSameDeclaredSize(const CompareArgs& a, int& exitCode) {
  std::vector<std::pair<std::string, ImageSize>> sizes;
  for (const std::string& path : {a.test, a.ref, a.testNoVis}) {
    if (path.empty()) continue;
    try {
      sizes.emplace_back(path, readAnyImageSize(path));
    } catch (const InputError&) {
      exitCode = kExitUnreadable;
      throw;
    }
  }
  auto text = [](const ImageSize& s) { return std::to_string(s.width) + "x" + std::to_string(s.height); };
  for (size_t i = 0; i < sizes.size(); ++i) {
    const auto& [path, size] = sizes[i];
    const auto& [refPath, refSize] = sizes[1];
    if (i == 1 || (size.width == refSize.width && size.height == refSize.height)) continue;
    exitCode = kExitMismatch;
    throw analysis::MismatchError(path + " (" + text(size) + ") and " + refPath + " (" + text(refSize) +
                                  ") differ in size");
  }
}

void run(CompareArgs& a, int& exitCode) {
  setMemoryLimit(a.maxMemory);
  const auto t0 = std::chrono::steady_clock::now();
  applyComparisonFlags(a.flags, a.options);
  analysis::parseInputTransfer(a.inputTransfer);  // refused before anything is read
  analysis::parseScale(a.scale, a.options);
  a.options.maps = !a.jsonOnly;

  // Every file this command may write, checked against the inputs before anything is read.
  const std::string jsonPath = (fs::path(a.outDir) / "report.json").string();
  const std::string htmlPath = (fs::path(a.outDir) / "report.html").string();
  std::vector<std::string> inputs = {a.test, a.ref};
  if (!a.testNoVis.empty()) inputs.push_back(a.testNoVis);
  if (!a.window.empty()) inputs.push_back(a.window);
  std::vector<std::string> outputs = {jsonPath, htmlPath};
  for (const char* name : analysis::kPictureNames) outputs.push_back((fs::path(a.outDir) / name).string());
  if (a.errorExr) outputs.push_back((fs::path(a.outDir) / analysis::kErrorExrName).string());
  refuseOverwritingInputs("compare", outputs, inputs);
  requireWritableOutputFolder("compare", a.outDir);

  requireSameDeclaredSize(a, exitCode);
  // --flip-rows / --flip-cols: everything, the report's readout too, sees the test the way round it is compared.
  auto oriented = [&](Image image) {
    return a.options.flipRows || a.options.flipCols
               ? analysis::flippedImage(image, a.options.flipRows, a.options.flipCols)
               : image;
  };
  const Image test = oriented(readInput(a.test, a, exitCode));
  const Image ref = readInput(a.ref, a, exitCode);
  std::unique_ptr<Image> testNoVis;
  if (!a.testNoVis.empty()) testNoVis = std::make_unique<Image>(oriented(readInput(a.testNoVis, a, exitCode)));
  std::unique_ptr<Image> window;
  if (!a.window.empty()) {
    window = std::make_unique<Image>(readInput(a.window, a, exitCode));
    if (window->width != ref.width || window->height != ref.height) {
      exitCode = kExitMismatch;
      throw analysis::MismatchError(a.window + " (" + std::to_string(window->width) + "x" +
                                    std::to_string(window->height) + ") and " + a.ref + " differ in size");
    }
  }

  analysis::CompareResult result;
  try {
    result = analysis::runComparison(test, a.test, ref, a.ref, testNoVis.get(), a.options, window.get(), a.window);
  } catch (const analysis::MismatchError&) {
    exitCode = kExitMismatch;
    throw;
  } catch (const analysis::NoValidPixelsError&) {
    exitCode = kExitUnreadable;
    throw;
  }

  std::error_code ec;
  const fs::path parent = fs::absolute(a.outDir).lexically_normal().parent_path();
  fs::create_directories(parent, ec);
  if (ec || !fs::is_directory(parent)) throw Error(a.outDir + ": cannot create the output folder");

  analysis::ReportInputs in{a.test, a.ref, a.testNoVis, &test, &ref, &a.options, a.window};
  nlohmann::json report = analysis::reportJson(result, in);
  report["timingMs"]["total"] =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  // All or nothing: a failed report.html must not leave this run's pictures beside an older report (issue 35).
  writeFolderAtomic(a.outDir, [&](const std::string& stage) {
    analysis::writeReportFiles(stage, result, test, ref, report, a.jsonOnly, a.errorExr);
  });

  std::fputs(analysis::summaryText(result).c_str(), stdout);
  std::printf("wrote %s%s\n", jsonPath.c_str(), a.jsonOnly ? "" : (" and " + htmlPath).c_str());
}

void registerCompare(CLI::App& app, int& exitCode) {
  auto args = std::make_shared<CompareArgs>();
  CLI::App* cmd = app.add_subcommand(
      "compare",
      "Compare a test image with a reference: MAE/MSE/RMSE/relMSE/PSNR/SSIM, FLIP, error maps, light-leak "
      "measures; writes DIR/report.json, DIR/report.html and DIR/*.png. Exit 3: size/channel mismatch, "
      "4: unreadable input.");
  cmd->add_option("TEST", args->test, "test image (OpenEXR, PNG, JPEG, TIFF or Radiance HDR)")->required();
  cmd->add_option("REF", args->ref, "reference image (the same formats)")->required();
  cmd->add_option("-o,--output", args->outDir, "output folder (created)")->required();
  addMemoryOption(*cmd, args->maxMemory);
  CLI::Option* maskOption = addComparisonOptions(*cmd, args->options, args->flags);
  cmd->add_option("--test-novis", args->testNoVis,
                  "the test's estimate without visibility (its E_ind_novis, else its E_ind), for shadow recovery "
                  "and the sampling/visibility split");
  cmd->add_option("--input-transfer", args->inputTransfer,
                  "transfer function of the inputs' values: auto (sRGB-decode 8/16-bit integer images, float "
                  "images are linear), srgb (decode every input), linear (decode none)")
      ->capture_default_str();
  cmd->add_option("--scale", args->scale,
                  "compare K * test: auto (K = sum(ref) / sum(test) over valid pixels, printed with 1/K, the "
                  "least-squares K and the nearest common factor such as pi or 1/pi; the metrics before scaling "
                  "are kept) or a positive number")
      ->capture_default_str();
  cmd->add_option("--window", args->window,
                  "the reference over the estimator's window (`rsmref reference --window-of TEST.exr`: "
                  "E_ind_window, E_ind_window_novis), for the error split into truncation, sampling and visibility");
  cmd->add_flag("--strict", args->options.strict,
                "a difference between the inputs' rsmref headers (scene, lights, camera, kernel, quantity, window) "
                "is an error (exit 3), not a warning");
  cmd->add_flag("--flip-rows", args->options.flipRows,
                "compare the test mirrored top-bottom (a capture stored bottom-up, as glReadPixels reads it)");
  cmd->add_flag("--flip-cols", args->options.flipCols, "compare the test mirrored left-right");
  CLI::Option* jsonOnly = cmd->add_flag("--json-only", args->jsonOnly, "write report.json only (no maps, no HTML)");
  cmd->add_flag("--error-exr", args->errorExr,
                "also write DIR/errors.exr: the error maps' fields in float (error.signed, error.abs, error.rel, "
                "valid, flip), unclipped, for a viewer or a script")
      ->excludes(jsonOnly);
  cmd->callback([args, maskOption, &exitCode]() {
    args->options.maskChannelRequired = maskOption->count() > 0;
    run(*args, exitCode);
  });
}

CommandRegistrar reg(50, &registerCompare);

}  // namespace

}  // namespace rsmref::cli
