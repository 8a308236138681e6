#include "common/estimate/indirect_buffer.h"

#include "common/core/image.h"

namespace rsmref {

IndirectBuffer makeIndirectBuffer(int width, int height, bool withNoVis) {
  IndirectBuffer out;
  out.width = width;
  out.height = height;
  const size_t n = static_cast<size_t>(width) * height;
  out.irradiance.assign(n, glm::vec3(0.0f));
  if (withNoVis) out.irradianceNoVis.assign(n, glm::vec3(0.0f));
  out.depth.assign(n, 0.0f);
  out.valid.assign(n, 0);
  out.gbufferIndex.assign(n, 0);
  return out;
}

void storeIndirectBufferAs(bool fp16, IndirectBuffer& buffer) {
  if (!fp16) return;
  for (size_t i = 0; i < buffer.irradiance.size(); ++i) {
    buffer.irradiance[i] = quantizeHalfIf(fp16, buffer.irradiance[i]);
    if (!buffer.irradianceNoVis.empty()) buffer.irradianceNoVis[i] = quantizeHalfIf(fp16, buffer.irradianceNoVis[i]);
    buffer.depth[i] = quantizeHalfIf(fp16, buffer.depth[i]);
  }
}

}  // namespace rsmref
