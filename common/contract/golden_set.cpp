#include "common/contract/golden_set.h"

#include <filesystem>

#include "common/contract/buffers_io.h"
#include "common/contract/golden.h"
#include "common/contract/manifest.h"
#include "common/contract/pipeline.h"
#include "common/core/channels.h"
#include "common/core/error.h"
#include "common/core/files.h"
#include "common/core/json_text.h"
#include "common/core/version.h"

namespace rsmref {

namespace fs = std::filesystem;
using nlohmann::json;

Image& GoldenStages::stage(StageId id) {
  switch (id) {
    case StageId::Rsm:
      return rsm;
    case StageId::GBuffer:
      return gbuffer;
    case StageId::IndirectRaw:
      return indirectRaw;
    case StageId::Indirect:
      return indirect;
    default:
      return final;
  }
}
const Image& GoldenStages::stage(StageId id) const { return const_cast<GoldenStages*>(this)->stage(id); }

GoldenStages renderGoldenStages(const Scene& scene, const Camera& camera, const Light& light,
                                const GoldenParams& params, const GoldenHooks& hooks) {
  return goldenStagesOf(runPipeline(scene, camera, {light}, params, hooks), params);
}

json writeGoldenSet(const std::string& dir, const GoldenStages& stages, const GoldenParams& params,
                    const std::string& scenePath, const Camera& camera, const Light& light) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw Error(dir + ": cannot create the folder (" + ec.message() + ")");
  const json manifest = goldenManifest(stages, params, scenePath, camera, light);
  for (const ContractStage& s : contractStages()) {
    const Image& img = stages.stage(s.id);
    writeExr((fs::path(dir) / s.file()).string(), img, storesAsHalf(img) ? PixelType::Half : PixelType::Float);
  }
  writeTextFileAtomic((fs::path(dir) / kGoldenManifestName).string(), jsonText(manifest, 2) + "\n");
  return manifest;
}

}  // namespace rsmref
