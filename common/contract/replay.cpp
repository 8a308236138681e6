#include "common/contract/replay.h"

#include "common/contract/buffers_io.h"
#include "common/contract/golden.h"

namespace rsmref {

namespace {
// The image with the header matrices of `host` (when given) in place of its own.
Image withMatricesOf(const Image& image, const Image* host) {
  Image copy = image;
  if (host)
    for (const auto& [name, m] : host->matrices) copy.matrices[name] = m;
  return copy;
}
}  // namespace

std::map<StageId, Image> replayStages(const ReplaySources& s, const Light& light, const GoldenParams& params,
                                      const std::set<StageId>& wanted) {
  std::map<StageId, Image> out;
  if (!s.gbuffer || wanted.empty()) return out;
  const GBuffer g = imageToGBuffer(withMatricesOf(*s.gbuffer, s.cameraView), s.gbufferFile);
  if (s.rsm && wanted.count(StageId::IndirectRaw))
    out[StageId::IndirectRaw] = indirectRawStage(imageToRsm(withMatricesOf(*s.rsm, s.lightView), s.rsmFile), g, params);
  if (s.indirectRaw && wanted.count(StageId::Indirect)) {
    const IndirectBuffer ind = imageToIndirectBuffer(*s.indirectRaw, g, s.indirectRawFile);
    out[StageId::Indirect] = indirectStage(ind, g, params);
  }
  if (s.indirect && wanted.count(StageId::Final))
    out[StageId::Final] = finalStage(imageToEstimateFrame(*s.indirect, g, s.indirectFile), g, light);
  return out;
}

Image replayIndirectRawWith(const ReplaySources& s, const GoldenParams& params,
                            const std::function<GoldenHooks(const Rsm&)>& hooksFor) {
  if (!s.gbuffer || !s.rsm) return {};
  const GBuffer g = imageToGBuffer(withMatricesOf(*s.gbuffer, s.cameraView), s.gbufferFile);
  const Rsm rsm = imageToRsm(withMatricesOf(*s.rsm, s.lightView), s.rsmFile);
  return indirectRawStage(rsm, g, params, hooksFor(rsm));
}

}  // namespace rsmref
