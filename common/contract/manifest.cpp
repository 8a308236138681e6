#include "common/contract/manifest.h"

#include <filesystem>

#include "common/contract/checksum.h"
#include "common/core/version.h"
#include "common/scene/scene_hash.h"

namespace rsmref {

namespace fs = std::filesystem;
using nlohmann::json;

bool storesAsHalf(const Image& image) {
  for (float v : image.pixels)
    if (!(quantizeHalf(v) == v)) return false;
  return true;
}

json goldenFileEntry(const Image& image, PixelType type) {
  return {{"width", image.width},
          {"height", image.height},
          {"channels", image.channels},
          {"pixelType", type == PixelType::Half ? "half" : "float"},
          {"checksum", pixelChecksum(image)}};
}

json goldenManifest(const GoldenStages& stages, const GoldenParams& params, const std::string& scenePath,
                    const Camera& camera, const Light& light) {
  json m;
  m["format"] = kGoldenFormat;
  m["rsmref"] = {{"version", versionString()}, {"commit", gitCommit()}};
  m["scene"] = {{"file", fs::path(scenePath).filename().string()}, {"hash", sceneHash(scenePath)}};
  m["setup"] = setupToJson(camera, light);
  json pj = goldenParamsToJson(params);
  pj["shadowBias"] = stages.shadowBias;
  m["params"] = pj;
  json files = json::object();
  for (const ContractStage& s : contractStages()) {
    const Image& img = stages.stage(s.id);
    files[s.file()] = goldenFileEntry(img, storesAsHalf(img) ? PixelType::Half : PixelType::Float);
  }
  m["files"] = files;
  return m;
}

std::string goldenChecksumProblem(const json& manifest, const std::string& fileName, const Image& image) {
  if (!manifest.is_object() || !manifest.contains("files") || !manifest["files"].is_object())
    return "manifest.json lists no files and their checksums";
  const json& files = manifest["files"];
  if (!files.contains(fileName) || !files[fileName].is_object() || !files[fileName].contains("checksum") ||
      !files[fileName]["checksum"].is_string())
    return "not listed with a checksum in manifest.json";
  const std::string listed = files[fileName]["checksum"].get<std::string>();
  const std::string actual = pixelChecksum(image);
  if (listed == actual) return "";
  return "pixel checksum " + actual + " differs from manifest.json's " + listed +
         ": the golden file was changed after `rsmref golden` wrote it (re-bless with scripts/bless-golden)";
}

}  // namespace rsmref
