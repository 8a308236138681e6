#pragma once
// The entry points of the fuzz targets (fuzz/fuzz_*.cpp), shared with tests/test_fuzz_regressions.cpp so that
// every saved finding is replayed through exactly the code the fuzzer ran. Each returns Outcome::Accepted or
// Outcome::Refused (an rsmref::Error: the one-line message the CLI would print); any other exception, a crash,
// a leak or an allocation over libFuzzer's -malloc_limit_mb is a finding.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <string>

#include "common/analysis/compare.h"
#include "common/analysis/report.h"
#include "common/contract/stages.h"
#include "common/contract/thresholds.h"
#include "common/contract/validate.h"
#include "common/core/error.h"
#include "common/core/image.h"
#include "common/core/resources.h"
#include "common/scene/gltf_loader.h"
#include "common/scene/setup.h"

namespace rsmref::fuzz {

enum class Outcome { Accepted, Refused };

// Budgets small enough that one input runs in milliseconds; the checks under test are the same at any budget.
inline constexpr int64_t kMaxTriangles = int64_t(1) << 20;
inline constexpr int64_t kMaxTexturePixels = int64_t(1) << 22;
inline constexpr int64_t kMaxDumpPixels = int64_t(1) << 20;
// The memory limit the readers are held to (common/core/resources.h), below libFuzzer's -malloc_limit_mb=1024
// so that an allocation the estimates do not foresee is a finding.
inline constexpr const char* kMemoryLimit = "768M";

inline void holdToFuzzMemoryLimit() {
  static const bool once = (setMemoryLimit(kMemoryLimit), true);
  (void)once;
}

// The loaders take paths (a glTF resolves its URIs relative to its folder), so each input is written to a file
// in a private folder that lives as long as the process.
inline std::string scratchFile(const std::string& name, const uint8_t* data, size_t size) {
  static const std::string dir = [] {
    const char* base = std::getenv("TMPDIR");
    std::string templ = std::string(base && *base ? base : "/tmp") + "/rsmref-fuzz-XXXXXX";
    if (!::mkdtemp(templ.data())) std::abort();
    return templ;
  }();
  const std::string path = dir + "/" + name;
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  if (!f) std::abort();
  return path;
}

inline Outcome loadGltfBytes(const uint8_t* data, size_t size) {
  const bool glb = size >= 4 && data[0] == 'g' && data[1] == 'l' && data[2] == 'T' && data[3] == 'F';
  holdToFuzzMemoryLimit();
  const std::string path = scratchFile(glb ? "input.glb" : "input.gltf", data, size);
  LoadLimits limits;
  limits.maxTriangles = kMaxTriangles;
  limits.maxTexturePixels = kMaxTexturePixels;
  try {
    const Scene scene = loadGltf(path, limits);
    // What the commands do next with a loaded scene: resolve a camera (and a light when there is one).
    resolveCamera(scene, {});
    if (!scene.lights.empty()) resolveLights(scene, {});
    return Outcome::Accepted;
  } catch (const Error&) {
    return Outcome::Refused;
  }
}

inline Outcome parseSetupBytes(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const SetupOverrides o = parseSetupJson(text, "fuzz-setup.json");
    // A one-triangle scene without a light, so that the overrides alone must make a valid camera and light.
    Scene scene;
    scene.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    scene.normals = {{0, 0, 1}, {0, 0, 1}, {0, 0, 1}};
    scene.texcoords = {{0, 0}, {0, 0}, {0, 0}};
    scene.indices = {0, 1, 2};
    scene.triangleMaterial = {0};
    scene.materials.resize(1);
    for (const auto& p : scene.positions) scene.bounds.extend(p);
    resolveSetup(scene, mergeOverrides(SetupOverrides{}, o));
    return Outcome::Accepted;
  } catch (const Error&) {
    return Outcome::Refused;
  }
}

inline Outcome readDumpBytes(const uint8_t* data, size_t size) {
  holdToFuzzMemoryLimit();
  const std::string path = scratchFile("input.exr", data, size);
  try {
    const Image image = analysis::readStageDump(path, kMaxDumpPixels);
    // A dump that reads is judged next: run every stage whose channels it has against itself, for small images
    // only: FLIP under the fuzzer's instrumentation takes about 9 s for one 64x64 golden final.exr on a loaded
    // machine (0.3 s for the whole Release `rsmref compare`), which ran into the 10 s timeout.
    if (static_cast<int64_t>(image.width) * image.height <= 256) {
      const analysis::ThresholdTable table = thresholdTable();
      for (const analysis::StageSpec& spec : contractStages()) {
        try {
          analysis::checkStageComparable(image, path, image, path, spec);
        } catch (const Error&) {
          continue;
        }
        analysis::compareStage(image, image, spec, table);
      }
    }
    return Outcome::Accepted;
  } catch (const Error&) {
    return Outcome::Refused;
  }
}

// compare's input reader (readComparisonInput: every format compare reads, told by the first bytes; the sRGB
// decoding of integer files), then, for images of up to 256 pixels, the whole comparison of the image with itself
// (auto channels, auto FLIP, the least-squares scale, the pictures). A comparison that refuses the image (no
// channel set it can take, a black image under --scale auto) is a clean refusal of the comparison, not of the file.
inline Outcome readComparisonBytes(const uint8_t* data, size_t size) {
  holdToFuzzMemoryLimit();
  const std::string path = scratchFile("input.image", data, size);
  try {
    // compare's header-only read first (issue 35): what it declares must be what the pixels read have.
    const ImageSize declared = readAnyImageSize(path, kMaxDumpPixels);
    const Image image = analysis::readComparisonInput(path, analysis::InputTransfer::Auto, "mask", kMaxDumpPixels);
    if (declared.width != image.width || declared.height != image.height) __builtin_trap();
    if (static_cast<int64_t>(image.width) * image.height <= 256) {
      analysis::CompareOptions options;
      options.fitScale = true;
      // HDR-FLIP runs one LDR-FLIP per exposure stop between the reference's maximum and median luminance: up to
      // about 280 for float values (2^-149 .. 2^128). fuzz_image found a 6x9 HDR with 217 exposures that takes
      // 0.45 s in Release and over 10 s here (docs/hardening.md, 7); FLIP is skipped when the values span more
      // than 16 stops, so that the fuzzer's time goes to the readers.
      double lo = HUGE_VAL, hi = 0;
      for (float v : image.pixels)
        if (std::isfinite(v) && v > 0) lo = std::min(lo, double(v)), hi = std::max(hi, double(v));
      if (hi > 0 && std::log2(hi / lo) > 16) options.flip = analysis::FlipMode::Off;
      try {
        const analysis::CompareResult r = analysis::runComparison(image, path, image, path, nullptr, options);
        analysis::ReportInputs in{path, path, "", &image, &image, &options, ""};
        analysis::reportHtml(analysis::reportJson(r, in), {}, analysis::reportPlanes(r, image, image));
      } catch (const Error&) {
      }
    }
    return Outcome::Accepted;
  } catch (const Error&) {
    return Outcome::Refused;
  }
}

}  // namespace rsmref::fuzz
