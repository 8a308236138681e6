#include "common/contract/golden_set.h"

#include <filesystem>

#include "common/contract/buffers_io.h"
#include "common/contract/golden.h"
#include "common/contract/manifest.h"
#include "common/core/channels.h"
#include "common/core/error.h"
#include "common/core/files.h"
#include "common/core/json_text.h"
#include "common/core/version.h"

namespace rsmref {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {
void stamp(Image& image, const std::string& paramsText) {
  image.strings[channels::kAttrVersion] = versionString();
  image.strings[channels::kAttrCommand] = "golden";
  image.strings[channels::kAttrParams] = paramsText;
}
}  // namespace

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
  GoldenStages out;
  RsmOptions ro;
  ro.size = params.rsmSize;
  ro.fp16 = params.fp16;
  Rsm rsm = renderRsm(scene, light, ro);
  if (hooks.editRsm) hooks.editRsm(rsm);

  GBufferOptions go;
  go.shadowKernel = params.shadowKernel;
  go.shadowBias = params.shadowBias;
  go.fp16 = params.fp16;
  out.shadowBias = resolveShadowBias(scene, go);
  go.shadowBias = out.shadowBias;
  GBuffer g = renderGBuffer(scene, camera, rsm, go);
  if (hooks.editGBuffer) hooks.editGBuffer(g);

  IndirectBuffer ind;
  EstimateFrame frame;
  out.rsm = rsmToImage(rsm);
  out.gbuffer = gbufferToImage(g);
  out.indirectRaw = indirectRawStage(rsm, g, params, hooks, &ind);
  out.indirect = indirectStage(ind, g, params, &frame);
  out.final = finalStage(frame, g, light);
  json pj = goldenParamsToJson(params);
  pj["shadowBias"] = out.shadowBias;
  const std::string paramsText = jsonText(pj);
  for (const ContractStage& s : contractStages()) stamp(out.stage(s.id), paramsText);
  return out;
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
