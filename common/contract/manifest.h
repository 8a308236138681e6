#pragma once
// The manifest of a golden set or a port's dump (docs/port-contract.md §16): format, versions, scene hash, setup,
// parameters and, per file, its size, channels, pixel type and pixel checksum (contract/checksum.h).
#include <string>

#include <nlohmann/json.hpp>

#include "common/contract/golden_set.h"
#include "common/core/image.h"

namespace rsmref {

inline constexpr const char* kGoldenManifestName = "manifest.json";
inline constexpr const char* kGoldenFormat = "rsmref-golden 1";

// Whether every value of the image is a half, so that it is stored as half exactly.
bool storesAsHalf(const Image& image);

// The manifest entry of one file: size, channels, pixel type, checksum.
nlohmann::json goldenFileEntry(const Image& image, PixelType type);

// The manifest writeGoldenSet writes (without writing).
nlohmann::json goldenManifest(const GoldenStages& stages, const GoldenParams& params, const std::string& scenePath,
                              const Camera& camera, const Light& light);

// "" when image matches the checksum manifest.json lists for fileName (e.g. "rsm.exr"), else the problem, for a
// one-line error naming the file: not listed, or listed with another checksum (a golden file edited, replaced
// or damaged after `rsmref golden` wrote it).
std::string goldenChecksumProblem(const nlohmann::json& manifest, const std::string& fileName, const Image& image);

}  // namespace rsmref
