#include "common/estimate/replay.h"

#include "common/raster/buffers_io.h"

namespace rsmref {

std::map<int, Image> replayStages(const ReplaySources& s, const Light& light, const GoldenParams& params) {
  std::map<int, Image> out;
  if (!s.gbuffer) return out;
  const GBuffer g = imageToGBuffer(*s.gbuffer, s.gbufferFile);
  if (s.rsm) {
    Rsm rsm = imageToRsm(*s.rsm, s.rsmFile);
    if (s.lightView) {
      const LightView host = imageToRsm(*s.lightView, s.rsmFile).view;
      rsm.view.lightFromWorld = host.lightFromWorld;
      rsm.view.clipFromLight = host.clipFromLight;
    }
    out[2] = indirectRawStage(rsm, g, params);
  }
  if (s.indirectRaw) {
    const IndirectBuffer ind = imageToIndirectBuffer(*s.indirectRaw, g, s.indirectRawFile);
    out[3] = indirectStage(ind, g, params);
  }
  if (s.indirect) out[4] = finalStage(imageToEstimateFrame(*s.indirect, g, s.indirectFile), g, light);
  return out;
}

}  // namespace rsmref
