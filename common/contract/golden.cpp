#include "common/contract/golden.h"

#include <algorithm>

#include <glm/vec4.hpp>

#include "common/contract/buffers_io.h"
#include "common/contract/pipeline.h"
#include "common/core/channels.h"
#include "common/core/error.h"
#include "common/core/parallel.h"
#include "common/raster/direct.h"

namespace rsmref {

Image indirectRawImage(const IndirectBuffer& ind) {
  if (ind.irradianceNoVis.size() != ind.irradiance.size())
    throw Error(
        "indirect_raw: the indirect buffer holds no irradiance without visibility (it was estimated with "
        "withNoVis = false); the stage stores both signals");
  const auto e = channels::rgb(channels::kIndirect), en = channels::rgb(channels::kIndirectNoVis);
  Image img(ind.width, ind.height, {e[0], e[1], e[2], en[0], en[1], en[2], channels::kDepth, channels::kMask});
  for (int y = 0; y < ind.height; ++y)
    for (int x = 0; x < ind.width; ++x) {
      const size_t i = static_cast<size_t>(y) * ind.width + x;
      for (int c = 0; c < 3; ++c) {
        img.at(x, y, c) = ind.irradiance[i][c];
        img.at(x, y, 3 + c) = ind.irradianceNoVis[i][c];
      }
      img.at(x, y, 6) = ind.depth[i];
      img.at(x, y, 7) = ind.valid[i] ? 1.0f : 0.0f;
    }
  return img;
}

Image indirectImage(const GBuffer& g, const EstimateFrame& frame) {
  const auto e = channels::rgb(channels::kIndirect), en = channels::rgb(channels::kIndirectNoVis);
  Image img(g.width, g.height, {e[0], e[1], e[2], en[0], en[1], en[2], channels::kMask});
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) {
      const size_t i = g.index(x, y);
      for (int c = 0; c < 3; ++c) {
        img.at(x, y, c) = frame.indirect[i][c];
        img.at(x, y, 3 + c) = frame.indirectNoVis[i][c];
      }
      img.at(x, y, 6) = g.valid[i] ? 1.0f : 0.0f;
    }
  img.matrices[channels::kAttrCameraFromWorld] = g.cameraFromWorld;
  img.matrices[channels::kAttrClipFromCamera] = g.clipFromCamera;
  return img;
}

// final.exr keeps what a port's last pass writes: the composed radiance, its two parts, E_dir and the mask.
Image finalImage(const Image& composed) {
  std::vector<std::string> names;
  for (const std::string& base :
       {channels::kFinal, channels::kRadianceDirect, channels::kRadianceIndirect, channels::kDirect})
    for (const std::string& c : channels::rgb(base)) names.push_back(c);
  names.push_back(channels::kMask);
  Image img(composed.width, composed.height, names);
  for (size_t k = 0; k < names.size(); ++k) img.setPlane(names[k], composed.plane(names[k]));
  img.strings = composed.strings;
  img.matrices = composed.matrices;
  return img;
}

namespace {
std::vector<float> requiredPlane(const Image& image, const std::string& channel, const std::string& file) {
  if (!image.hasChannel(channel)) throw InputError(file, "has no channel '" + channel + "'");
  return image.plane(channel);
}
std::vector<glm::vec3> requiredRgb(const Image& image, const std::string& base, const std::string& file) {
  const auto names = channels::rgb(base);
  const std::vector<float> r = requiredPlane(image, names[0], file), g = requiredPlane(image, names[1], file),
                           b = requiredPlane(image, names[2], file);
  std::vector<glm::vec3> out(r.size());
  for (size_t i = 0; i < r.size(); ++i) out[i] = glm::vec3(r[i], g[i], b[i]);
  return out;
}
}  // namespace

IndirectBuffer imageToIndirectBuffer(const Image& image, const GBuffer& g, const std::string& file) {
  IndirectBuffer ind;
  ind.width = image.width;
  ind.height = image.height;
  if (ind.width < 1 || ind.height < 1 || ind.width > 4 * g.width || ind.height > 4 * g.height)
    throw InputError(file, "is " + std::to_string(ind.width) + "x" + std::to_string(ind.height) +
                               ", not an indirect buffer of the " + std::to_string(g.width) + "x" +
                               std::to_string(g.height) + " G-buffer");
  ind.irradiance = requiredRgb(image, channels::kIndirect, file);
  ind.irradianceNoVis = requiredRgb(image, channels::kIndirectNoVis, file);
  ind.depth = requiredPlane(image, channels::kDepth, file);
  const std::vector<float> mask = requiredPlane(image, channels::kMask, file);
  ind.valid.resize(mask.size());
  ind.gbufferIndex.resize(mask.size());
  for (int y = 0; y < ind.height; ++y)
    for (int x = 0; x < ind.width; ++x) {
      const size_t i = static_cast<size_t>(y) * ind.width + x;
      ind.valid[i] = mask[i] >= 0.5f ? 1 : 0;
      ind.gbufferIndex[i] = static_cast<int32_t>(
          g.index(gbufferCoordinate(x, g.width, ind.width), gbufferCoordinate(y, g.height, ind.height)));
    }
  return ind;
}

EstimateFrame imageToEstimateFrame(const Image& image, const GBuffer& g, const std::string& file) {
  if (image.width != g.width || image.height != g.height)
    throw InputError(file, "is " + std::to_string(image.width) + "x" + std::to_string(image.height) +
                               ", the G-buffer " + std::to_string(g.width) + "x" + std::to_string(g.height));
  EstimateFrame f;
  f.indirect = requiredRgb(image, channels::kIndirect, file);
  f.indirectNoVis = requiredRgb(image, channels::kIndirectNoVis, file);
  f.indirectRaw.assign(f.indirect.size(), glm::vec3(0.0f));
  return f;
}

IndirectBuffer estimateRsm(const Rsm& rsm, const GBuffer& g, const EstimateOptions& eo, const GoldenHooks& hooks) {
  const Estimator estimator(rsm, eo);
  return (hooks.slotMapping && eo.method == EstimateMethod::Mlb) ? estimator.estimate(g, hooks.slotMapping)
                                                                 : estimator.estimate(g);
}

Image indirectRawStage(const Rsm& rsm, const GBuffer& g, const GoldenParams& params, const GoldenHooks& hooks,
                       IndirectBuffer* buffer) {
  IndirectBuffer ind = estimateRsm(rsm, g, estimateOptionsOf(params), hooks);
  Image image = indirectRawImage(ind);
  if (buffer) *buffer = std::move(ind);
  return image;
}

Image indirectStage(const IndirectBuffer& ind, const GBuffer& g, const GoldenParams& params, EstimateFrame* frame) {
  EstimateFrame f = postProcess(ind, g, params.blur);
  Image image = indirectImage(g, f);
  if (frame) *frame = std::move(f);
  return image;
}

Image finalStage(const EstimateFrame& frame, const GBuffer& g, const Light& light) {
  // One light: its E_dir with the G-buffer's own shadow density, as runPipeline's first light.
  return finalImage(composeFinal(g, frame, {directIrradiance(g, light)}));
}

}  // namespace rsmref
