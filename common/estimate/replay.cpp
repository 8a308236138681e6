#include "common/estimate/replay.h"

#include "common/raster/buffers_io.h"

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

std::map<int, Image> replayStages(const ReplaySources& s, const Light& light, const GoldenParams& params,
                                  const std::set<int>& wanted) {
  std::map<int, Image> out;
  if (!s.gbuffer || wanted.empty()) return out;
  const GBuffer g = imageToGBuffer(withMatricesOf(*s.gbuffer, s.cameraView), s.gbufferFile);
  if (s.rsm && wanted.count(2))
    out[2] = indirectRawStage(imageToRsm(withMatricesOf(*s.rsm, s.lightView), s.rsmFile), g, params);
  if (s.indirectRaw && wanted.count(3)) {
    const IndirectBuffer ind = imageToIndirectBuffer(*s.indirectRaw, g, s.indirectRawFile);
    out[3] = indirectStage(ind, g, params);
  }
  if (s.indirect && wanted.count(4))
    out[4] = finalStage(imageToEstimateFrame(*s.indirect, g, s.indirectFile), g, light);
  return out;
}

}  // namespace rsmref
